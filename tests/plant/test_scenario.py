"""Scenario files: the shipped ones load and are what docs/paper.md says; every error is one line naming the
file and the key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from plant.scenario import (
    MovingObstacle,
    Scenario,
    ScenarioError,
    StaticObstacle,
    default_scenario,
    load_scenario,
    parse_scenario,
)

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"

BASE = """
[home]
lat_deg = 47.397742
lon_deg = 8.545594
alt_m = 488.0

[[vehicle]]
sysid = 1
start_ne_m = [-30.0, -50.0]
speed_m_s = 5.0
waypoints_ne_alt_m = [[-30.0, 30.0, 10.0], [40.0, 30.0, 10.0]]
"""

STATIC = """
[[obstacle]]
center_ne_m = [35.0, 0.0]
radius_m = 2.5
known = true
"""

MOVING = """
[[obstacle]]
path_ne_m = [[0.0, -40.0], [0.0, 40.0]]
speed_m_s = 3.0
radius_m = 1.0
transponder = true
"""


def error_of(text: str, name: str = "case.toml") -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, name)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{name}: ")
    return msg


# --- the shipped scenarios -------------------------------------------------------------------------------------


def distance_to_polyline(p: tuple[float, float], pts: list[tuple[float, float]]) -> float:
    best = math.inf
    for (an, ae), (bn, be) in zip(pts, pts[1:], strict=False):
        dn, de = bn - an, be - ae
        u = max(0.0, min(1.0, ((p[0] - an) * dn + (p[1] - ae) * de) / (dn * dn + de * de)))
        best = min(best, math.hypot(p[0] - an - u * dn, p[1] - ae - u * de))
    return best


def signed_area(pts: list[tuple[float, float]]) -> float:
    """Shoelace in (east, north) axes: > 0 anticlockwise seen from above."""
    return 0.5 * sum(e0 * n1 - e1 * n0 for (n0, e0), (n1, e1) in zip(pts, pts[1:] + pts[:1], strict=True))


def loop_of(v) -> list[tuple[float, float]]:
    return [v.start_ne_m] + [(n, e) for n, e, _ in v.waypoints_ne_alt_m]


@pytest.mark.parametrize("case", [1, 2, 3])
def test_shipped_scenarios_load_and_fly_loops_back_to_their_start(case: int) -> None:
    s = load_scenario(SCENARIOS / f"paper_case{case}.toml")
    assert s.name == f"paper_case{case}" and s.home.alt_msl_m == 488.0
    assert (s.home.lat_deg, s.home.lon_deg) == (47.397742, 8.545594)
    for v in s.vehicles:
        assert v.waypoints_ne_alt_m[-1][:2] == v.start_ne_m
        assert all(alt == 10.0 for _, _, alt in v.waypoints_ne_alt_m)
        sides = [math.dist(a, b) for a, b in zip(loop_of(v), loop_of(v)[1:], strict=False)]
        assert all(70.0 <= side <= 120.0 for side in sides)
    for o in s.obstacles:  # every obstacle sits on a leg of some vehicle's loop
        assert isinstance(o, StaticObstacle) and o.known
        assert min(distance_to_polyline(o.center_ne_m, loop_of(v)) for v in s.vehicles) < 1e-9


def test_paper_case_obstacles_are_the_papers_with_x_east_y_north() -> None:
    def obstacles(case: int) -> set[tuple[tuple[float, float], float]]:
        return {(o.center_ne_m, o.radius_m) for o in load_scenario(SCENARIOS / f"paper_case{case}.toml").obstacles}

    assert obstacles(1) == {((35.0, 0.0), 2.5)}  # (x, y) = (0, 35)
    assert obstacles(2) == {((10.0, 30.0), 4.0), ((-30.0, 0.0), 3.5), ((40.0, 0.0), 6.0)}
    c1, c2 = (load_scenario(SCENARIOS / f"paper_case{c}.toml") for c in (1, 2))
    assert signed_area(loop_of(c1.vehicles[0])) > 0 and signed_area(loop_of(c2.vehicles[0])) > 0  # anticlockwise


def test_paper_case3_two_vehicles_in_opposite_directions_on_one_loop() -> None:
    s = load_scenario(SCENARIOS / "paper_case3.toml")
    r1, r2 = s.vehicles
    assert (r1.sysid, r2.sysid) == (1, 2) and len(s.obstacles) >= 3
    assert signed_area(loop_of(r1)) < 0 < signed_area(loop_of(r2))  # RUAV1 clockwise, RUAV2 anticlockwise
    assert {p[:2] for p in r1.waypoints_ne_alt_m} == {p[:2] for p in r2.waypoints_ne_alt_m}  # one loop
    assert r1.planned_length_m == pytest.approx(400.0) and r1.speed_m_s == r2.speed_m_s


# --- parsing ---------------------------------------------------------------------------------------------------


def test_minimal_scenario_and_defaults() -> None:
    s = parse_scenario(BASE + STATIC + MOVING, "x.toml")
    assert isinstance(s, Scenario) and s.name == "x" and s.source == "x.toml"
    v = s.vehicles[0]
    assert v.start_heading_deg == 0.0 and v.waypoints_ne_alt_m[0] == (-30.0, 30.0, 10.0)
    assert v.planned_length_m == pytest.approx(80.0 + 70.0)
    static, moving = s.obstacles
    assert isinstance(static, StaticObstacle) and static.max_alt_m == math.inf and static.min_alt_m == 0.0
    assert isinstance(moving, MovingObstacle) and moving.transponder and not moving.loop
    assert s.static_obstacles == (static,) and s.moving_obstacles == (moving,)
    assert s.world.range_sensor_max_m == 40.0 and s.world.adsb_range_m == 500.0 and s.seed == 0
    assert s.vehicle_index(1) == 0


def test_world_table_and_optional_keys() -> None:
    text = (
        BASE.replace("speed_m_s = 5.0", "speed_m_s = 5\nstart_heading_deg = 90")
        + "\n[world]\nseed = 7\nrange_sensor_max_m = 30.0\nadsb_range_m = 1000\n"
        + MOVING.replace("transponder = true", "loop = true\nmax_alt_m = 20.0\nalt_m = 12.0")
    )
    s = parse_scenario(text)
    assert s.seed == s.world.seed == 7 and s.world.range_sensor_max_m == 30.0 and s.world.adsb_range_m == 1000.0
    assert s.vehicles[0].speed_m_s == 5.0 and s.vehicles[0].start_heading_deg == 90.0
    m = s.obstacles[0]
    assert isinstance(m, MovingObstacle) and m.loop and not m.transponder and m.max_alt_m == 20.0 and m.alt_m == 12.0


# --- errors ----------------------------------------------------------------------------------------------------


def test_missing_key_names_file_and_key() -> None:
    msg = error_of(BASE + STATIC.replace("radius_m = 2.5\n", ""))
    assert "obstacle[1].radius_m" in msg and "missing" in msg
    assert "home.alt_m: missing" in error_of(BASE.replace("alt_m = 488.0\n", ""))
    assert "vehicle: missing" in error_of(BASE.split("[[vehicle]]")[0])


def test_mistyped_key_suggests_the_close_match() -> None:
    msg = error_of(BASE + STATIC.replace("radius_m", "raduis_m"))
    assert "obstacle[1].raduis_m" in msg and "unknown key" in msg and "did you mean 'radius_m'" in msg
    assert "did you mean 'speed_m_s'" in error_of(BASE.replace("speed_m_s", "speed"))
    assert "did you mean 'vehicle'" in error_of(BASE.replace("[[vehicle]]", "[[vehicles]]"))
    assert "world.sead" in error_of(BASE + "[world]\nsead = 1\n")


def test_wrong_type_names_file_and_key() -> None:
    msg = error_of(BASE.replace("speed_m_s = 5.0", 'speed_m_s = "fast"'))
    assert "vehicle[1].speed_m_s" in msg and "expected a number" in msg and "string" in msg
    assert "expected a number" in error_of(BASE.replace("speed_m_s = 5.0", "speed_m_s = true"))
    assert "expected an integer" in error_of(BASE.replace("sysid = 1", "sysid = 1.5"))
    assert "known: expected true or false" in error_of(BASE + STATIC.replace("known = true", "known = 1"))
    assert "home: expected a table" in error_of('home = "x"\n' + BASE.split("alt_m = 488.0")[1])


def test_wrong_length_and_bad_points() -> None:
    assert "start_ne_m: expected 2 numbers, got 3" in error_of(BASE.replace("[-30.0, -50.0]", "[-30.0, -50.0, 1.0]"))
    msg = error_of(BASE.replace("[40.0, 30.0, 10.0]", "[40.0, 30.0]"))
    assert "vehicle[1].waypoints_ne_alt_m[2]: expected 3 numbers, got 2" in msg
    assert "path_ne_m" in error_of(BASE + MOVING.replace("[[0.0, -40.0], [0.0, 40.0]]", "[[0.0, -40.0]]"))
    assert "path of some length" in error_of(BASE + MOVING.replace("[0.0, 40.0]]", "[0.0, -40.0]]"))


def test_value_errors() -> None:
    second = BASE.split("[[vehicle]]")[1]
    assert "vehicle[2].sysid: duplicate sysid 1" in error_of(BASE + "[[vehicle]]" + second)
    assert "obstacle[1].radius_m: must be > 0" in error_of(BASE + STATIC.replace("2.5", "0.0"))
    assert "must be > 0" in error_of(BASE + MOVING.replace("radius_m = 1.0", "radius_m = -1.0"))
    msg = error_of(BASE.replace("[[-30.0, 30.0, 10.0], [40.0, 30.0, 10.0]]", "[]"))
    assert "vehicle[1].waypoints_ne_alt_m: is empty" in msg
    assert "speed_m_s: must be > 0" in error_of(BASE.replace("speed_m_s = 5.0", "speed_m_s = 0.0"))
    assert "home.lat_deg: must be <= 90" in error_of(BASE.replace("47.397742", "97.0"))
    assert "sysid: must be in [1, 255]" in error_of(BASE.replace("sysid = 1", "sysid = 300"))
    assert "max_alt_m: must be above min_alt_m" in error_of(BASE + STATIC + "min_alt_m = 5.0\nmax_alt_m = 2.0\n")
    assert "finite" in error_of(BASE.replace("speed_m_s = 5.0", "speed_m_s = nan"))


def test_obstacle_kind_errors() -> None:
    assert "both center_ne_m" in error_of(BASE + STATIC + "path_ne_m = [[0.0, 0.0], [1.0, 1.0]]\n")
    assert "needs center_ne_m" in error_of(BASE + "[[obstacle]]\nradius_m = 1.0\n")
    assert "did you mean 'center_ne_m'" in error_of(BASE + STATIC.replace("center_ne_m", "centre_ne_m"))
    msg = error_of(BASE + MOVING.replace("transponder", "known"))
    assert "obstacle[1].known" in msg and "static obstacles" in msg


def test_missing_file_and_syntax_error(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError, match=r"nope\.toml: no such scenario file"):
        load_scenario(missing)
    bad = tmp_path / "bad.toml"
    bad.write_text("[home]\nlat_deg = \n")
    with pytest.raises(ScenarioError, match=r"bad\.toml: TOML syntax error: .*line 2"):
        load_scenario(bad)
    good = tmp_path / "good.toml"
    good.write_text(BASE)
    assert load_scenario(good).name == "good"
    bad.write_text(BASE.replace("speed_m_s", "sped_m_s"))
    with pytest.raises(ScenarioError, match=r"^.*bad\.toml: vehicle\[1\]\.sped_m_s: unknown key"):
        load_scenario(bad)


def test_default_scenario_without_a_file() -> None:
    s = default_scenario(3)
    assert [v.sysid for v in s.vehicles] == [1, 2, 3] and s.obstacles == () and s.seed == 0
    assert len({v.start_ne_m for v in s.vehicles}) == 3  # apart on the ground
    assert all(v.waypoints_ne_alt_m == ((*v.start_ne_m, 10.0),) for v in s.vehicles)
    assert default_scenario().vehicles[0].start_ne_m == (0.0, 0.0)
    with pytest.raises(ScenarioError, match="vehicles"):
        default_scenario(0)


def test_the_sixteen_swap_crosses_through_one_centre() -> None:
    s = load_scenario(SCENARIOS / "sixteen_swap.toml")
    assert len(s.vehicles) == 16 and len({v.sysid for v in s.vehicles}) == 16
    for v in s.vehicles:
        (n, e, alt), = v.waypoints_ne_alt_m
        assert (n, e) == pytest.approx((-v.start_ne_m[0], -v.start_ne_m[1]), abs=1e-9), "its antipode"
        assert math.hypot(*v.start_ne_m) == pytest.approx(60.0, abs=1e-3) and alt == 10.0
    starts = [v.start_ne_m for v in s.vehicles]
    assert min(math.dist(a, b) for i, a in enumerate(starts) for b in starts[i + 1:]) > 20.0  # 2 r sin(pi/16)
