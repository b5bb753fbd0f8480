"""The world: obstacles and movers over time, the range scan's geometry, ADS-B traffic, clearance and collisions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_bridge.contract import OBSTACLE_SECTORS, ObstacleScan, ScanFrame
from hil_bridge.geo import GeoPoint, LocalFrame
from plant.scenario import parse_scenario
from plant.world import OBSTACLE_ICAO_BASE, VEHICLE_ICAO_BASE, ClearanceMonitor, World

R_VEH = 0.775
FRAME = LocalFrame(GeoPoint(47.397742, 8.545594, 488.0))

HOME = """
[home]
lat_deg = 47.397742
lon_deg = 8.545594
alt_m = 488.0
"""


def vehicle(sysid: int) -> str:
    return f"""
[[vehicle]]
sysid = {sysid}
start_ne_m = [0.0, 0.0]
speed_m_s = 5.0
waypoints_ne_alt_m = [[10.0, 0.0, 10.0]]
"""


def static(n: float, e: float, r: float, extra: str = "") -> str:
    return f"\n[[obstacle]]\ncenter_ne_m = [{n}, {e}]\nradius_m = {r}\n{extra}\n"


def moving(path: str, speed: float, r: float, extra: str = "") -> str:
    return f"\n[[obstacle]]\npath_ne_m = {path}\nspeed_m_s = {speed}\nradius_m = {r}\n{extra}\n"


def world(*obstacles: str, vehicles: int = 1, world_table: str = "") -> World:
    text = HOME + world_table + "".join(vehicle(i) for i in range(1, vehicles + 1)) + "".join(obstacles)
    return World(parse_scenario(text, "test.toml"))


def scan(w: World, positions, yaw_deg: float = 0.0, own: int = 0, **kw) -> ObstacleScan:
    return w.range_scan(123, 0.0, own, np.array(positions, dtype=float), math.radians(yaw_deg), R_VEH, **kw)


# --- obstacles over time ---------------------------------------------------------------------------------------


def test_obstacle_set_has_every_obstacle_in_file_order() -> None:
    w = world(static(35.0, 0.0, 2.5), moving("[[0.0, -40.0], [0.0, 40.0]]", 4.0, 1.0, "transponder = true"))
    o = w.obstacles_at(0.0)
    assert len(o) == 2 and o.centers_ne_m.shape == (2, 2) and o.velocities_ne_m_s.shape == (2, 2)
    assert o.centers_ne_m.tolist() == [[35.0, 0.0], [0.0, -40.0]]
    assert o.radii_m.tolist() == [2.5, 1.0]
    assert o.known.tolist() == [True, False] and o.transponder.tolist() == [False, True]
    assert o.moving.tolist() == [False, True]
    with pytest.raises(ValueError):
        o.centers_ne_m[0, 0] = 1.0  # read-only


def test_moving_obstacle_ping_pongs_along_its_path_at_its_speed() -> None:
    w = world(moving("[[0.0, -40.0], [0.0, 40.0]]", 4.0, 1.0))
    expect = {0.0: (-40.0, 4.0), 10.0: (0.0, 4.0), 19.0: (36.0, 4.0), 25.0: (20.0, -4.0), 39.0: (-36.0, -4.0)}
    for t, (east, ve) in expect.items():
        o = w.obstacles_at(t)
        assert o.centers_ne_m[0].tolist() == pytest.approx([0.0, east]), t
        assert o.velocities_ne_m_s[0].tolist() == pytest.approx([0.0, ve]), t
    assert w.obstacles_at(40.0).centers_ne_m[0].tolist() == pytest.approx([0.0, -40.0])  # a full period: 2 x 80 m
    assert w.obstacles_at(60.0).centers_ne_m[0].tolist() == pytest.approx([0.0, 40.0])


def test_multi_segment_path_and_closed_loop() -> None:
    path = "[[0.0, 0.0], [30.0, 0.0], [30.0, 40.0]]"  # 30 m north, then 40 m east; closing leg 50 m
    w = world(moving(path, 5.0, 1.0), moving(path, 5.0, 1.0, "loop = true"))
    o = w.obstacles_at(8.0)  # 40 m along: 10 m into the east leg
    np.testing.assert_allclose(o.centers_ne_m, [[30.0, 10.0], [30.0, 10.0]])
    np.testing.assert_allclose(o.velocities_ne_m_s, [[0.0, 5.0], [0.0, 5.0]], atol=1e-12)
    o = w.obstacles_at(19.0)  # 95 m: ping-pong 25 m back from the end (on the east leg, going west); loop: closing
    assert o.centers_ne_m[0].tolist() == pytest.approx([30.0, 0.0 + 40.0 - 25.0])  # 25 m back along the east leg
    assert o.velocities_ne_m_s[0].tolist() == pytest.approx([0.0, -5.0])
    assert o.centers_ne_m[1].tolist() == pytest.approx([30.0 - 0.6 * 25.0, 40.0 - 0.8 * 25.0])  # on the closing leg
    assert o.velocities_ne_m_s[1].tolist() == pytest.approx([-3.0, -4.0])
    assert w.obstacles_at(24.0).centers_ne_m[1].tolist() == pytest.approx([0.0, 0.0])  # 120 m: back at the start


# --- range scan ------------------------------------------------------------------------------------------------


def test_scan_is_72_sectors_in_the_body_frame_with_the_declared_range() -> None:
    s = scan(world(static(20.0, 0.0, 2.0)), [[0.0, 0.0]])
    assert len(s.distances_m) == OBSTACLE_SECTORS and s.increment_deg == 5.0 and s.time_usec == 123
    assert s.frame is ScanFrame.BODY and s.to_message().frame == 12  # MAV_FRAME_BODY_FRD
    assert s.max_distance_m == 40.0
    assert ObstacleScan.from_message(s.to_message()).distances_m[0] == pytest.approx(18.0)


def test_obstacle_dead_ahead_shows_in_sector_0_and_nothing_behind() -> None:
    s = scan(world(static(20.0, 0.0, 2.0)), [[0.0, 0.0]])
    assert s.distances_m[0] == pytest.approx(18.0)
    assert s.distances_m[36] == math.inf
    assert all(math.isinf(d) for i, d in enumerate(s.distances_m) if 6 <= i <= 66)
    # the neighbouring rays (5 deg off) hit the circle further away, then miss
    assert 18.0 < s.distances_m[1] < 20.0 and s.distances_m[1] == pytest.approx(s.distances_m[71])


def test_obstacle_to_the_right_shows_in_sector_18_and_the_scan_rotates_with_yaw() -> None:
    w = world(static(0.0, 15.0, 1.0))  # east of the vehicle
    assert scan(w, [[0.0, 0.0]]).distances_m[18] == pytest.approx(14.0)  # nose north: 90 deg right
    assert scan(w, [[0.0, 0.0]], yaw_deg=90.0).distances_m[0] == pytest.approx(14.0)  # nose east: dead ahead
    assert scan(w, [[0.0, 0.0]], yaw_deg=180.0).distances_m[54] == pytest.approx(14.0)  # nose south: 270 deg
    assert scan(w, [[0.0, 0.0]], yaw_deg=45.0).distances_m[9] == pytest.approx(14.0)  # 45 deg right
    diag = scan(world(static(10.0, 10.0, 1.0)), [[0.0, 0.0]])
    assert diag.distances_m[9] == pytest.approx(math.hypot(10.0, 10.0) - 1.0)


def test_scan_range_limit_and_inside_an_obstacle() -> None:
    w = world(static(45.0, 0.0, 2.0), world_table="[world]\nrange_sensor_max_m = 40.0\n")
    assert scan(w, [[0.0, 0.0]]).distances_m[0] == math.inf  # 43 m > 40 m
    assert scan(w, [[5.0, 0.0]]).distances_m[0] == pytest.approx(38.0)
    assert set(scan(w, [[45.0, 1.0]]).distances_m) == {0.0}


def test_other_vehicles_are_circles_of_the_vehicle_radius_and_own_is_excluded() -> None:
    w = world(vehicles=2)
    s0 = scan(w, [[0.0, 0.0], [10.0, 0.0]], own=0)
    s1 = scan(w, [[0.0, 0.0], [10.0, 0.0]], own=1)
    assert s0.distances_m[0] == pytest.approx(10.0 - R_VEH) and s0.distances_m[36] == math.inf
    assert s1.distances_m[36] == pytest.approx(10.0 - R_VEH) and s1.distances_m[0] == math.inf


def test_scan_respects_heights_when_it_has_altitudes() -> None:
    w = world(static(20.0, 0.0, 2.0, "max_alt_m = 5.0"), vehicles=2)
    at_10m = [[0.0, 0.0, -10.0], [0.0, 10.0, -10.0]]
    s = scan(w, at_10m)
    assert s.distances_m[0] == math.inf and s.distances_m[18] == pytest.approx(10.0 - R_VEH)  # over the top
    s = scan(w, [[0.0, 0.0, -3.0], [0.0, 10.0, -10.0]])  # below the top; the other vehicle 7 m higher
    assert s.distances_m[0] == pytest.approx(18.0) and s.distances_m[18] == math.inf
    assert scan(w, [[0.0, 0.0], [0.0, 10.0]]).distances_m[0] == pytest.approx(18.0)  # 2D: everything is seen


def test_nearest_of_several_obstacles_wins_and_noise_needs_a_generator() -> None:
    w = world(static(30.0, 0.0, 1.0), static(12.0, 0.0, 1.0), world_table="[world]\nrange_sensor_noise_m = 0.05\n")
    assert scan(w, [[0.0, 0.0]]).distances_m[0] == pytest.approx(11.0)
    noisy = [scan(w, [[0.0, 0.0]], rng=np.random.default_rng(k)).distances_m[0] for k in range(200)]
    assert np.mean(noisy) == pytest.approx(11.0, abs=0.02) and np.std(noisy) == pytest.approx(0.05, rel=0.25)
    again = scan(w, [[0.0, 0.0]], rng=np.random.default_rng(3)).distances_m
    assert again == scan(w, [[0.0, 0.0]], rng=np.random.default_rng(3)).distances_m


def test_moving_obstacle_is_seen_where_it_is() -> None:
    w = world(moving("[[20.0, -10.0], [20.0, 10.0]]", 2.0, 1.0))
    assert w.range_scan(0, 5.0, 0, np.zeros((1, 2)), 0.0, R_VEH).distances_m[0] == pytest.approx(19.0)  # at (20, 0)
    assert w.range_scan(0, 0.0, 0, np.zeros((1, 2)), 0.0, R_VEH).distances_m[0] == math.inf  # at (20, -10)


# --- traffic ---------------------------------------------------------------------------------------------------


def test_traffic_reports_other_vehicles_and_transponder_movers_in_range() -> None:
    w = world(
        moving("[[100.0, 0.0], [100.0, 50.0]]", 5.0, 1.0, "transponder = true\nalt_m = 20.0"),
        moving("[[50.0, 0.0], [50.0, 50.0]]", 5.0, 1.0),  # no transponder
        moving("[[900.0, 0.0], [900.0, 50.0]]", 5.0, 1.0, "transponder = true"),  # beyond 500 m
        static(30.0, 0.0, 2.0),
        vehicles=3,
    )
    pos = np.array([[0.0, 0.0, -10.0], [20.0, 30.0, -12.0], [0.0, 600.0, -10.0]])
    vel = np.array([[5.0, 0.0, 0.0], [0.0, 5.0, -1.0], [0.0, 0.0, 0.0]])
    reports = w.traffic_for(0, 2.0, pos, vel, FRAME)
    assert [r.callsign for r in reports] == ["RUAV2", "OBST1"]
    r2, ob = reports
    assert r2.icao_address == VEHICLE_ICAO_BASE + 2 and ob.icao_address == OBSTACLE_ICAO_BASE + 1
    assert FRAME.to_ned(GeoPoint(r2.lat_deg, r2.lon_deg, r2.altitude_msl_m)) == pytest.approx((20.0, 30.0, -12.0))
    assert r2.course_rad == pytest.approx(math.pi / 2) and r2.ground_speed_m_s == pytest.approx(5.0)
    assert r2.climb_rate_m_s == pytest.approx(1.0)
    assert FRAME.to_ned(GeoPoint(ob.lat_deg, ob.lon_deg, ob.altitude_msl_m)) == pytest.approx((100.0, 10.0, -20.0))
    assert ob.velocity_ne_m_s == pytest.approx((0.0, 5.0))
    assert w.traffic_for(2, 2.0, pos, vel, FRAME) == []  # vehicle 3 is 570 m and more from everything
    with pytest.raises(ValueError):
        w.traffic_for(0, 0.0, pos[:2], vel[:2], FRAME)


def test_traffic_from_horizontal_positions_has_no_valid_altitude() -> None:
    w = world(moving("[[100.0, 0.0], [100.0, 50.0]]", 5.0, 1.0, "transponder = true"), vehicles=2)
    pos = np.array([[0.0, 0.0], [20.0, 30.0]])
    r2, ob = w.traffic_for(0, 0.0, pos, np.array([[0.0, 0.0], [0.0, 5.0]]), FRAME)
    assert r2.callsign == "RUAV2" and not r2.altitude_valid
    assert r2.coords_valid and r2.course_rad == pytest.approx(math.pi / 2)
    assert FRAME.to_ned(GeoPoint(r2.lat_deg, r2.lon_deg, r2.altitude_msl_m))[:2] == pytest.approx((20.0, 30.0))
    assert ob.altitude_valid  # a mover's altitude is known from the scenario


# --- clearance and collisions ----------------------------------------------------------------------------------


def test_clearance_to_an_obstacle_subtracts_both_radii() -> None:
    w = world(static(10.0, 0.0, 2.0))
    cm = ClearanceMonitor(w, R_VEH)
    for k in range(21):  # pass at 3 m to the side of the centre
        cm.update(k * 0.1, [[float(k), 3.0, -10.0]])
    v = cm.summary().vehicles[0]
    assert v.min_clearance_m == pytest.approx(3.0 - 2.0 - R_VEH) and v.min_clearance_t_s == pytest.approx(1.0)
    assert v.collisions == 0 and v.sysid == 1


def test_a_collision_is_counted_once_per_contact_not_per_step() -> None:
    w = world(static(10.0, 0.0, 2.0))
    cm = ClearanceMonitor(w, R_VEH)
    path = [*np.arange(0.0, 20.0, 0.1), *np.arange(20.0, 0.0, -0.1)]  # through it and back: two contacts
    for k, north in enumerate(path):
        cm.update(k * 0.01, [[north, 0.0, -10.0]])
    s = cm.summary()
    assert s.vehicles[0].collisions == 2 and s.collisions == 2
    assert s.vehicles[0].min_clearance_m == pytest.approx(-2.0 - R_VEH, abs=1e-9)


def test_vehicles_on_the_ground_and_above_obstacles_are_not_counted() -> None:
    w = world(static(10.0, 0.0, 2.0), static(30.0, 0.0, 2.0, "max_alt_m = 5.0"), vehicles=2)
    cm = ClearanceMonitor(w, R_VEH)
    cm.update(0.0, [[10.0, 0.0, 0.0], [10.0, 0.2, -0.3]])  # on the ground, inside the obstacle and each other
    s = cm.summary()
    assert s.collisions == 0 and all(v.min_clearance_m == math.inf for v in s.vehicles)
    assert s.to_dict()["vehicles"][0]["min_clearance_m"] is None and s.to_dict()["min_separation_m"] is None
    cm.update(1.0, [[30.0, 0.0, -10.0], [100.0, 0.0, -10.0]])  # over the top of the 5 m cylinder
    assert cm.summary().collisions == 0
    cm.update(2.0, [[30.0, 0.0, -4.0], [100.0, 0.0, -10.0]])  # below its top
    assert cm.summary().collisions == 1 and cm.summary().vehicles[0].collisions == 1


def test_vehicle_vehicle_contact_counts_once_for_the_run_and_once_for_each() -> None:
    w = world(vehicles=2)
    cm = ClearanceMonitor(w, R_VEH)
    for k in range(101):  # head on along the north axis, 2 m/s each, meeting at t = 5 s
        cm.update(k * 0.1, [[-10.0 + 0.2 * k, 0.0, -10.0], [10.0 - 0.2 * k, 0.0, -10.0]])
    s = cm.summary()
    assert s.collisions == 1 and [v.collisions for v in s.vehicles] == [1, 1]
    assert s.min_separation_m == pytest.approx(0.0, abs=1e-9) and s.min_separation_t_s == pytest.approx(5.0)
    assert s.vehicles[0].min_clearance_m == pytest.approx(-2 * R_VEH)
    cm2 = ClearanceMonitor(w, R_VEH)
    cm2.update(0.0, [[0.0, 0.0, -10.0], [0.0, 1.0, -15.0]])  # 5 m apart vertically: no contact
    assert cm2.summary().collisions == 0 and cm2.summary().min_separation_m == math.inf
    cm2.update(0.1, [[0.0, 0.0, -10.0], [0.0, 3.0, -10.2]])
    s2 = cm2.summary()
    assert s2.min_separation_m == pytest.approx(3.0) and s2.vehicles[1].min_clearance_m == pytest.approx(3 - 2 * R_VEH)


def test_moving_obstacle_clearance_follows_it() -> None:
    w = world(moving("[[0.0, -20.0], [0.0, 20.0]]", 4.0, 1.0))
    cm = ClearanceMonitor(w, R_VEH)
    for k in range(101):  # the vehicle hovers at (0, 0); the mover crosses it at t = 5 s
        cm.update(k * 0.1, [[0.0, 0.0, -10.0]])
    s = cm.summary()
    assert s.collisions == 1 and s.vehicles[0].min_clearance_t_s == pytest.approx(5.0)


def test_obstacle_band_above_the_vehicle_and_contact_ends_on_landing() -> None:
    w = world(static(10.0, 0.0, 2.0, "min_alt_m = 20.0\nmax_alt_m = 30.0"), static(50.0, 0.0, 2.0))
    cm = ClearanceMonitor(w, R_VEH)
    cm.update(0.0, [[10.0, 0.0, -10.0]])  # under the floating cylinder
    assert cm.summary().collisions == 0 and cm.summary().vehicles[0].min_clearance_m == pytest.approx(40 - 2 - R_VEH)
    cm.update(0.1, [[10.0, 0.0, -25.0]])  # in it
    cm.update(0.2, [[50.0, 0.0, -5.0]])  # in the other one
    cm.update(0.3, [[50.0, 0.0, 0.0]])  # landed inside: not counted, and the contact ends
    cm.update(0.4, [[50.0, 0.0, -5.0]])  # airborne again inside: a new contact
    s = cm.summary()
    assert s.collisions == 3 and s.vehicles[0].collisions == 3
    seen = scan(w, [[0.0, 0.0, -10.0]]).distances_m[0]  # the floating cylinder is above the sensor's plane
    assert seen == math.inf  # and the other one is 48 m away, beyond 40 m
    assert scan(w, [[0.0, 0.0, -25.0]]).distances_m[0] == pytest.approx(8.0)


# --- the per-step paths in plain floats (docs/scale.md) agree with the arrays -------------------------------------


def test_obstacle_centers_at_are_the_obstacle_sets_centres_bit_for_bit() -> None:
    w = world(static(35.0, 0.0, 2.5), moving("[[0.0, -40.0], [0.0, 40.0], [30.0, 40.0]]", 4.0, 1.0),
              moving("[[5.0, 5.0], [25.0, 5.0], [25.0, 5.0], [25.0, 35.0]]", 2.5, 1.5, "loop = true"))  # fmt: skip
    for t in [0.0, 0.004, 17.3, 20.0, 41.2, 999.996, *np.random.default_rng(2).uniform(0.0, 3000.0, 200).tolist()]:
        centers = w.obstacle_centers_at(t)
        assert np.array_equal(np.array(centers), w.obstacles_at(t).centers_ne_m), t
    assert w.obstacle_centers_at(41.2) is w.obstacle_centers_at(41.2)  # cached by time


def _clearances_reference(w: World, t: float, pos: np.ndarray) -> np.ndarray:
    """The monitor's definition with arrays: (V, N + V) clearances, inf where a pair does not count."""
    obs, v, h = w.obstacles_at(t), len(pos), w.vehicle_height_m
    alt = -pos[:, 2]
    air = alt >= 0.5
    d_obs = np.hypot(*(pos[:, None, :2] - obs.centers_ne_m[None]).transpose(2, 0, 1)) - obs.radii_m - R_VEH
    over = (alt[:, None] + 0.5 * h > obs.min_alt_m) & (alt[:, None] - 0.5 * h < obs.max_alt_m)
    d_veh = np.hypot(*(pos[:, None, :2] - pos[None, :, :2]).transpose(2, 0, 1)) - 2 * R_VEH
    pair = (np.abs(alt[:, None] - alt) < h) & ~np.eye(v, dtype=bool) & air[None, :]
    clear = np.concatenate((np.where(over, d_obs, np.inf), np.where(pair, d_veh, np.inf)), axis=1)
    clear[~air] = np.inf
    return clear


@pytest.mark.parametrize("pairs_max", [0, 10_000], ids=["arrays", "floats"])
def test_clearance_monitor_matches_an_array_reference_on_random_flights(monkeypatch, pairs_max: int) -> None:
    monkeypatch.setattr("plant.world.FLOAT_PAIRS_MAX", pairs_max)  # each of the monitor's two paths
    w = world(static(10.0, 0.0, 3.0), static(-8.0, 6.0, 2.0, "min_alt_m = 8.0\nmax_alt_m = 12.0"),
              moving("[[0.0, -15.0], [0.0, 15.0]]", 3.0, 1.0), vehicles=3)  # fmt: skip
    cm = ClearanceMonitor(w, R_VEH)
    assert cm._floats == (pairs_max > 0)
    rng = np.random.default_rng(7)
    best = np.full(3, np.inf)
    contact = np.zeros((3, 6), dtype=bool)
    events = np.zeros(3, dtype=int)
    sep = math.inf
    for k in range(400):  # three vehicles wandering through the obstacles, some on the ground, some in bands
        t = 0.05 * k
        pos = np.column_stack((rng.uniform(-15, 15, (3, 2)), -rng.choice([0.0, 5.0, 9.5, 10.0, 11.0], 3)))
        cm.update(t, pos if k % 2 else pos.tolist())  # arrays or lists of rows, as callers give them
        clear = _clearances_reference(w, t, pos)
        best = np.minimum(best, clear.min(axis=1))
        sep = min(sep, clear[:, 3:].min())
        now = clear < 0.0
        events += (now & ~contact).sum(axis=1)
        contact = now
    s = cm.summary()
    assert [v.collisions for v in s.vehicles] == events.tolist() and events.sum() > 0
    assert [v.min_clearance_m for v in s.vehicles] == pytest.approx(best.tolist(), abs=1e-12)
    assert s.min_separation_m == pytest.approx(sep + 2 * R_VEH, abs=1e-12)
