"""The scenario generator (ruav_sim.generator): every family loads through plant.scenario, keeps its solvability
rules, has the sizes it promises, and is a pure function of (family, seed, index)."""

from __future__ import annotations

import pytest

from plant.scenario import parse_scenario
from ruav_sim.generator import CLEAR_M, FAMILIES, check_solvable, generate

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
