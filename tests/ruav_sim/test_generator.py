"""The scenario generator (ruav_sim.generator): every family loads through plant.scenario, keeps its solvability
rules, has the sizes it promises, and is a pure function of (family, seed, index)."""

from __future__ import annotations

import pytest

from plant.scenario import parse_scenario
from ruav_sim.generator import CLEAR_M, FAMILIES, MOVER_POLE_GAP_M, check_solvable, generate


def _seg_dist(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    ab, ap = complex(b[0] - a[0], b[1] - a[1]), complex(p[0] - a[0], p[1] - a[1])
    t = min(max((ap * ab.conjugate()).real / max(abs(ab) ** 2, 1e-12), 0.0), 1.0)
    return abs(ap - t * ab)


SIZES = {"static-known": (1, 1), "static-sensed": (1, 1), "crossing": (2, 16), "movers": (1, 1), "mixed": (2, 4)}


@pytest.mark.parametrize("family", FAMILIES)
def test_every_case_loads_and_is_solvable(family: str) -> None:
    seen = set()
    for i in range(25):
        sc = parse_scenario(generate(family, 11, i), f"{family}.toml")
        assert check_solvable(sc) == [], (family, i)
        lo, hi = SIZES[family]
        assert lo <= len(sc.vehicles) <= hi
        seen.add(len(sc.vehicles))
        if family == "static-known":
            assert sc.static_obstacles and all(o.known for o in sc.static_obstacles) and not sc.moving_obstacles
        if family == "static-sensed":
            assert sc.static_obstacles and not any(o.known for o in sc.static_obstacles)
        if family == "movers":
            assert sc.moving_obstacles and not any(m.transponder for m in sc.moving_obstacles)
        for m in sc.moving_obstacles:  # a mover does not fly through a pole
            for o in sc.static_obstacles:
                assert _seg_dist(o.center_ne_m, *m.path_ne_m[:2]) - o.radius_m - m.radius_m >= MOVER_POLE_GAP_M > 0.0
    if family == "crossing":
        assert len(seen) > 5, "vehicle counts spread over 2-16"


def test_seeded_and_pure() -> None:
    assert generate("mixed", 3, 7) == generate("mixed", 3, 7)
    assert generate("mixed", 3, 7) != generate("mixed", 4, 7) != generate("mixed", 3, 8)


def test_the_solvability_check_catches_a_blocked_start() -> None:
    text = generate("static-known", 5, 0)
    sc = parse_scenario(text, "x.toml")
    n, e = sc.vehicles[0].start_ne_m
    bad = text + f"\n[[obstacle]]\ncenter_ne_m = [{n + CLEAR_M / 2}, {e}]\nradius_m = 1.0\n"
    problems = check_solvable(parse_scenario(bad, "x.toml"))
    assert problems and any("within" in p for p in problems)


def test_unknown_family_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown family 'forest'"):
        generate("forest", 0, 0)
