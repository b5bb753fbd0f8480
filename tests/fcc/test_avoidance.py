"""Obstacle detection and avoidance (fcc.avoidance): geometry, forces, side choice, the picture, and kinematic flights.

The flights are a point mass (5 m/s, 3 m/s^2, 50 Hz) flying the FCC's own leg guidance, with the Avoider between
the guidance and the velocity command, as the commander uses it.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from fcc.avoidance import (
    KNOWN,
    LEFT,
    RIGHT,
    SENSED,
    TRAFFIC,
    AvoidanceParams,
    Avoider,
    ObstacleSet,
    ScanParams,
    ScanTracker,
    TrafficTable,
    avoidance_velocity,
    avoidance_waypoint,
    choose_side,
    cluster_scan,
    detect,
    engage,
    fuse,
    merge,
    obstacles_from_fence,
    passed,
    path_clear,
)
from fcc.avoidance.steering import RESIDE_FLIPS_PER_LEG
from fcc.avoidance.stopping import stopping_speed_m_s
from fcc.guidance import GuidanceParams, leg_guidance
from fcc.mission.items import FENCE, MissionItem
from hil_bridge.contract import ObstacleScan, TrafficReport
from hil_bridge.geo import GeoPoint, LocalFrame

P = AvoidanceParams()
R_VEH = P.vehicle_radius_m
MARGIN = P.safety_margin_m
NORTH_5 = (5.0, 0.0)
ORIGIN = (0.0, 0.0)
FRAME = LocalFrame(GeoPoint(47.397742, 8.545594, 488.0))


def static(*circles: tuple[float, float, float]) -> ObstacleSet:
    """Static KNOWN obstacles from (north, east, radius)."""
    a = np.array(circles, dtype=float).reshape(-1, 3)
    return ObstacleSet.build(a[:, :2], a[:, 2])


def mover(center: tuple[float, float], velocity: tuple[float, float], radius: float = R_VEH, ident: int = 1,
          time_usec: int = 0) -> ObstacleSet:  # fmt: skip
    return ObstacleSet.build([center], [radius], [velocity], TRAFFIC, time_usec, [ident], time_usec)


# --- ODA: detection geometry ------------------------------------------------------------------------------------


def test_obstacle_ahead_in_the_box_is_detected_in_the_local_frame() -> None:
    det = detect(ORIGIN, NORTH_5, static((15.0, 0.5, 1.0)), P)
    assert det is not None and det.index == 0 and det.in_box
    assert det.c_x_m == pytest.approx(15.0) and det.c_y_m == pytest.approx(0.5), "y to the right (east)"
    assert det.e_br_m == pytest.approx(1.0 + R_VEH + MARGIN)
    assert det.l_d_m == pytest.approx(P.l_dmin_m + 5.0 * P.look_ahead_s)  # eq. 22
    assert det.x_ip_m == pytest.approx(15.0 - math.sqrt(det.e_br_m**2 - 0.25))
    assert det.direction_ne == pytest.approx((1.0, 0.0))


def test_behind_and_beside_are_dropped() -> None:
    assert detect(ORIGIN, NORTH_5, static((-5.0, 0.0, 1.0)), P) is None, "behind (x < 0)"
    e_br = 1.0 + R_VEH + MARGIN
    assert detect(ORIGIN, NORTH_5, static((10.0, e_br + 0.05, 1.0)), P) is None, "beside, outside E_br"
    assert detect(ORIGIN, NORTH_5, static((10.0, -(e_br + 0.05), 1.0)), P) is None
    assert detect(ORIGIN, NORTH_5, static((10.0, e_br - 0.05, 1.0)), P) is not None, "just inside E_br"


def test_box_length_scales_with_speed() -> None:
    far = static((30.0, 0.0, 1.0))  # l_d + r = 26 m at 5 m/s, 32 m at 7 m/s
    assert detect(ORIGIN, NORTH_5, far, P) is None
    det = detect(ORIGIN, (7.0, 0.0), far, P)
    assert det is not None and det.l_d_m == pytest.approx(10.0 + 7.0 * 3.0)


def test_the_closest_intersection_wins_not_the_closest_center() -> None:
    obs = static((20.0, 0.0, 1.0), (12.0, 1.0, 1.0), (15.0, -0.5, 3.0))
    det = detect(ORIGIN, NORTH_5, obs, P)
    assert det is not None and det.index == 1  # x_ip 9.4 m, against 10.3 m and 17.2 m
    big = merge(obs, static((14.0, 0.0, 4.0)))  # its center is farther, but its circle starts at 8.2 m
    det = detect(ORIGIN, NORTH_5, big, P)
    assert det is not None and det.index == 3 and det.x_ip_m == pytest.approx(14.0 - (4.0 + R_VEH + MARGIN))


def test_inside_the_expanded_circle_the_far_intersection_is_taken() -> None:
    det = detect(ORIGIN, NORTH_5, static((1.0, 0.0, 2.0)), P)  # E_br 4.375: the vehicle is inside it
    assert det is not None and det.x_ip_m == pytest.approx(1.0 + 2.0 + R_VEH + MARGIN)


def test_hovering_the_box_looks_toward_the_target() -> None:
    east = static((0.0, 8.0, 1.0))
    assert detect(ORIGIN, (0.0, 0.0), east, P) is None, "at rest, without a direction: nothing comes closer"
    det = detect(ORIGIN, (0.0, 0.0), east, P, desired_direction_ne=(0.0, 2.0))
    assert det is not None and det.direction_ne == pytest.approx((0.0, 1.0)) and det.c_x_m == pytest.approx(8.0)


def test_sources_mask_and_disable() -> None:
    obs = mover((15.0, 0.0), (0.0, 0.0))
    assert detect(ORIGIN, NORTH_5, obs, P) is not None
    assert detect(ORIGIN, NORTH_5, obs, AvoidanceParams(sources=KNOWN | SENSED)) is None
    assert detect(ORIGIN, NORTH_5, obs, AvoidanceParams(enabled=False)) is None
    assert detect(ORIGIN, NORTH_5, ObstacleSet.empty(), P) is None


# --- ODA: movers in the relative frame ------------------------------------------------------------------------


def test_crossing_mover_found_in_the_relative_frame_that_the_static_test_misses() -> None:
    # north at 5 m/s; a mover 15 m north, 15 m west, going east at 5 m/s: both reach (15, 0) in 3 s
    crossing = mover((15.0, -15.0), (0.0, 5.0))
    frozen = mover((15.0, -15.0), (0.0, 0.0))
    assert detect(ORIGIN, NORTH_5, frozen, P) is None, "where it is now, it is outside the box"
    det = detect(ORIGIN, NORTH_5, crossing, P)
    assert det is not None and det.moving
    assert det.c_y_m == pytest.approx(0.0, abs=1e-9), "on a collision course: zero miss distance"
    assert det.t_ca_s == pytest.approx(3.0)
    assert det.center_at_tca_ne_m == pytest.approx((15.0, 0.0))
    assert det.l_d_m == pytest.approx(10.0 + math.hypot(5.0, 5.0) * 3.0), "box length from the relative speed"


def test_mover_going_away_is_not_a_threat() -> None:
    ahead_faster = mover((15.0, 0.0), (8.0, 0.0))
    assert detect(ORIGIN, NORTH_5, mover((15.0, 0.0), (0.0, 0.0)), P) is not None, "static there: a threat"
    assert detect(ORIGIN, NORTH_5, ahead_faster, P) is None, "it pulls away: behind in the relative frame"


def test_mover_coming_at_a_hovering_vehicle_is_seen() -> None:
    det = detect(ORIGIN, (0.0, 0.0), mover((0.0, -20.0), (0.0, 4.0)), P)
    assert det is not None and det.direction_ne == pytest.approx((0.0, -1.0))


def test_movers_are_extrapolated_from_the_sets_time() -> None:
    obs = mover((15.0, -25.0), (0.0, 5.0), time_usec=0)  # at t = 2 s it is at (15, -15)
    det = detect(ORIGIN, NORTH_5, obs, P, at_usec=2_000_000)
    assert det is not None and det.center_ne_m == pytest.approx((15.0, -15.0))
    assert obs.at(2_000_000).centers_ne_m[0] == pytest.approx((15.0, -15.0))


# --- OAA: forces ----------------------------------------------------------------------------------------------

BIG = AvoidanceParams(max_avoid_speed_m_s=100.0)  # no saturation: the forces as written


def test_lateral_force_pushes_away_from_the_obstacle() -> None:
    right = detect(ORIGIN, NORTH_5, static((15.0, 1.0, 1.0)), BIG)
    left = detect(ORIGIN, NORTH_5, static((15.0, -1.0, 1.0)), BIG)
    ahead = detect(ORIGIN, NORTH_5, static((15.0, 0.0, 1.0)), BIG)
    assert right is not None and left is not None and ahead is not None
    assert right.side == LEFT and avoidance_velocity(right, BIG)[1] < 0.0, "obstacle right: push left (west)"
    assert left.side == RIGHT and avoidance_velocity(left, BIG)[1] > 0.0, "obstacle left: push right (east)"
    assert ahead.side == RIGHT and avoidance_velocity(ahead, BIG)[1] > 0.0, "dead ahead: pass right"
    # L_f = -sign(C_y) (E_br - |C_y|) M_x, M_x = 1 + (l_d - C_x) / l_d, times the gain
    m_x = 1.0 + (25.0 - 15.0) / 25.0
    assert avoidance_velocity(right, BIG)[1] == pytest.approx(-BIG.lateral_gain_1_s * (right.e_br_m - 1.0) * m_x)


def test_lateral_force_grows_as_the_obstacle_nears() -> None:
    far = detect(ORIGIN, NORTH_5, static((20.0, 1.0, 1.0)), BIG)
    near = detect(ORIGIN, NORTH_5, static((5.0, 1.0, 1.0)), BIG)
    assert far is not None and near is not None
    assert abs(avoidance_velocity(near, BIG)[1]) > abs(avoidance_velocity(far, BIG)[1])


def test_braking_is_strongest_at_contact_and_zero_at_the_box_end() -> None:
    bw = BIG.braking_weight_m_s
    at_end = engage(ORIGIN, NORTH_5, static((25.0, 0.0, 1.0)), 0, BIG)  # C_x = l_d
    at_contact = engage(ORIGIN, NORTH_5, static((0.0, 0.5, 1.0)), 0, BIG)  # C_x = 0
    middle = engage(ORIGIN, NORTH_5, static((12.5, 0.0, 1.0)), 0, BIG)
    assert at_end.in_box and at_contact.in_box and middle.in_box
    assert avoidance_velocity(at_end, BIG)[0] == pytest.approx(0.0, abs=1e-12)
    assert avoidance_velocity(at_contact, BIG)[0] == pytest.approx(-bw)
    assert avoidance_velocity(middle, BIG)[0] == pytest.approx(-bw / 2)


def test_force_is_limited_and_zero_outside_the_box() -> None:
    det = detect(ORIGIN, NORTH_5, static((1.0, 0.2, 3.0)), P)
    assert det is not None and math.hypot(*avoidance_velocity(det, P)) == pytest.approx(P.max_avoid_speed_m_s)
    outside = engage(ORIGIN, NORTH_5, static((10.0, 8.0, 1.0)), 0, P)
    assert not outside.in_box and avoidance_velocity(outside, P) == (0.0, 0.0)


def test_the_force_is_left_out_where_it_would_turn_the_command_into_another_obstacle() -> None:
    """Rule 17 (static-known-s100-00390): the tangent round a pole 17 m ahead is clear of a second, smaller pole
    nearer and to the side; the OAA's lateral force on top turned the command 22 deg, straight at the second."""
    obs = static((-16.1, -6.95, 2.1), (-6.06, -10.03, 1.22))
    a = math.radians(-151.0)
    args = (ORIGIN, (0.0, 0.0), (5.0 * math.cos(a), 5.0 * math.sin(a)), obs, 0, 5.0, (-57.0, -45.0))
    full = replace(P, static_force=1.0)  # the paper's whole lateral force (rule 19 leaves it out for a pole)
    checked = Avoider(full).update(*args)
    forced = Avoider(replace(full, force_check=False)).update(*args)
    assert checked.obstacle_index == forced.obstacle_index == 0 and checked.side == forced.side
    tangent = complex(*checked.target_ne_m)
    v_checked, v_forced = complex(*checked.velocity_ne_m_s), complex(*forced.velocity_ne_m_s)

    def off_tangent_deg(v: complex) -> float:
        return abs(math.degrees(math.remainder(math.atan2(v.imag, v.real) - math.atan2(tangent.imag, tangent.real),
                                               math.tau)))  # fmt: skip

    assert off_tangent_deg(v_checked) < 3.0 and off_tangent_deg(v_forced) > 15.0
    ahead = 4.0  # metres along each command
    assert path_clear(ORIGIN, (ahead * v_checked.real, ahead * v_checked.imag), 5.0, obs, P, exclude=0)
    assert not path_clear(ORIGIN, (ahead * v_forced.real, ahead * v_forced.imag), 5.0, obs, P, exclude=0)


def test_a_static_obstacle_is_passed_along_the_tangent_without_the_lateral_force() -> None:
    """Rule 19 (static-known-s100-00000): a pole 17.7 m ahead, 2.6 m off the line; the tangent clears it already,
    and the paper's lateral force on top turned the command twice as far off the bearing. A mover keeps it."""
    pole = static((17.7, 2.6, 2.5))
    args = (ORIGIN, NORTH_5, NORTH_5, pole, 0, 5.0, (80.0, 0.0))
    tangent_only = Avoider(P).update(*args)
    forced = Avoider(replace(P, static_force=1.0)).update(*args)
    assert tangent_only.side == forced.side == LEFT

    def off_bearing_deg(out: object) -> float:
        v = complex(*out.velocity_ne_m_s)  # type: ignore[attr-defined]
        return abs(math.degrees(math.remainder(math.atan2(v.imag, v.real) - math.atan2(2.6, 17.7), math.tau)))

    radius = tangent_only.detection.e_br_m + P.waypoint_margin_m
    tangent_deg = math.degrees(math.asin(radius / math.hypot(17.7, 2.6)))
    assert abs(off_bearing_deg(tangent_only) - tangent_deg) < 1.0
    assert off_bearing_deg(forced) > tangent_deg + 5.0
    moving = (ORIGIN, NORTH_5, NORTH_5, mover((17.7, 2.6), (-2.0, 0.0)), 0, 5.0, (80.0, 0.0))
    with_force = Avoider(replace(P, static_force=1.0)).update(*moving)
    assert Avoider(P).update(*moving).velocity_ne_m_s == with_force.velocity_ne_m_s and with_force.active


# --- OAA: waypoint, side choice, passing ------------------------------------------------------------------------


def test_avoidance_waypoint_is_the_tangent_point_on_the_chosen_side() -> None:
    det = detect(ORIGIN, NORTH_5, static((20.0, 0.0, 2.5)), P)
    assert det is not None and det.side == RIGHT
    wp = avoidance_waypoint(ORIGIN, det, params=P)
    assert wp is not None
    radius = det.e_br_m + P.waypoint_margin_m
    assert math.hypot(wp[0] - 20.0, wp[1]) == pytest.approx(radius), "on the pushed-out circle"
    # tangent: the radius to it is perpendicular to the line from the vehicle
    assert (wp[0] - 20.0) * wp[0] + wp[1] * wp[1] == pytest.approx(0.0, abs=1e-9)
    assert wp[1] > 0.0, "right of a northbound vehicle: east"
    left = avoidance_waypoint(ORIGIN, det, params=P, side=LEFT)
    assert left is not None and left[1] == pytest.approx(-wp[1]) and left[0] == pytest.approx(wp[0])


def test_side_by_side_obstacles_the_avoidance_does_not_steer_into_the_second() -> None:
    # A slightly left of the path (its natural side: pass right), B to the right; the gap is too narrow to fly
    pair = static((20.0, -1.0, 1.5), (20.0, 4.0, 1.5))
    det = detect(ORIGIN, NORTH_5, pair, P)
    assert det is not None and det.index == 0 and det.side == RIGHT
    right = avoidance_waypoint(ORIGIN, det, params=P, side=RIGHT)
    assert right is not None and not path_clear(ORIGIN, right, 5.0, pair, P, exclude=0), "right leads into B"
    assert choose_side(ORIGIN, det, pair, P) == LEFT
    out = Avoider(P).update(ORIGIN, NORTH_5, NORTH_5, pair, 0)
    assert out.active and out.side == LEFT and out.velocity_ne_m_s[1] < 0.0, "steers left, away from B"
    assert path_clear(ORIGIN, out.target_ne_m, 5.0, pair, P, exclude=0)  # type: ignore[arg-type]


def test_both_sides_blocked_brakes() -> None:
    wall = static(*((20.0, e, 1.2) for e in np.arange(-10.0, 10.5, 2.0)))
    out = Avoider(P).update(ORIGIN, NORTH_5, NORTH_5, wall, 0)
    assert out.active and out.braking and out.velocity_ne_m_s == (0.0, 0.0)


def test_passed_once_behind_or_clear_of_the_path() -> None:
    o = static((20.0, 0.0, 2.5)).get(0)
    assert not passed((10.0, 0.0), NORTH_5, o, P), "ahead on the path"
    assert passed((21.0, 4.0), NORTH_5, o, P), "its center is behind"
    release = 2.5 + R_VEH + MARGIN + P.release_margin_m
    assert passed((10.0, release + 0.4), NORTH_5, o, P), "the straight path clears E_br + the release margin"
    assert not passed((10.0, release - 0.27), NORTH_5, o, P), "inside the release margin"


def test_avoider_holds_its_side_while_avoiding() -> None:
    av = Avoider(P)
    obs = static((20.0, 0.0, 2.5))
    first = av.update(ORIGIN, NORTH_5, NORTH_5, obs, 0)
    assert first.active and first.side == RIGHT
    # a little later the obstacle appears slightly right of the velocity: naturally a LEFT; the side is held
    det = detect((2.0, -0.3), NORTH_5, obs, P)
    assert det is not None and det.side == LEFT
    later = av.update((2.0, -0.3), NORTH_5, NORTH_5, obs, 4000)
    assert later.active and later.side == RIGHT and later.velocity_ne_m_s[1] > 0.0
    assert av.holding == (KNOWN, 0)


def test_a_held_static_obstacle_well_across_the_way_to_the_goal_is_passed_on_that_side() -> None:
    """Rule 20: engaged dead ahead (RIGHT), then the way to the goal swings so the pole lies 3.5 m to its right
    (more than half its E_br): the short way round is LEFT now, and it is taken; with the rule off, with the pole
    only 1.5 m across (inside the band about the line), or with no goal given, the side is held."""
    obs = static((20.0, 0.0, 2.5))
    e_br = 2.5 + P.half_width_m

    def side_after(params: AvoidanceParams, c_y_m: float, goal: bool = True) -> int:
        av = Avoider(params)
        assert av.update(ORIGIN, NORTH_5, NORTH_5, obs, 0, goal_ne_m=(60.0, 0.0)).side == RIGHT
        a = -math.asin(c_y_m / 18.0)  # the course from (2, 0) with the pole c_y_m to its right
        desired = (5.0 * math.cos(a), 5.0 * math.sin(a))
        det = detect((2.0, 0.0), desired, obs, P)
        assert det is not None and det.side == LEFT and det.c_y_m == pytest.approx(c_y_m, abs=0.05)
        to = (2.0 + 12.0 * desired[0], 12.0 * desired[1]) if goal else None  # 60 m on along that course
        out = av.update((2.0, 0.0), NORTH_5, desired, obs, 4000, goal_ne_m=to)
        assert out.active and av.holding == (KNOWN, 0)
        return out.side

    assert 3.5 >= P.reside_fraction * e_br > 1.5
    assert side_after(P, 3.5) == LEFT
    assert side_after(replace(P, reside_fraction=0.0), 3.5) == RIGHT
    assert side_after(P, 1.5) == RIGHT
    assert side_after(P, 3.5, goal=False) == RIGHT


def test_rule_20_hands_an_obstacle_over_at_most_twice_a_leg() -> None:
    """The budget against a livelock (RESIDE_FLIPS_PER_LEG): the vehicle moving from one side of the way to a fixed
    goal to the other and back, so the held pole lies 3.5 m across it one way and then the other, hands the side
    over twice on the leg, not a third time; a new leg (another goal) has its own budget."""
    obs = static((20.0, 0.0, 2.5))
    av = Avoider(P)
    assert av.update(ORIGIN, NORTH_5, NORTH_5, obs, 0, goal_ne_m=(60.0, 0.0)).side == RIGHT

    def side(east_m: float, t_usec: int, goal: tuple[float, float] = (60.0, 0.0)) -> int:
        pos = (2.0, east_m)
        way = (goal[0] - pos[0], goal[1] - pos[1])
        desired = (5.0 * way[0] / math.hypot(*way), 5.0 * way[1] / math.hypot(*way))
        out = av.update(pos, NORTH_5, desired, obs, t_usec, goal_ne_m=goal)
        assert out.active and av.holding == (KNOWN, 0)
        return out.side

    assert RESIDE_FLIPS_PER_LEG == 2
    # from 5.1 m west of the line the pole lies 3.5 m right of the way to the goal (pass it LEFT), from 5.1 m east
    # 3.5 m left of it (RIGHT)
    assert [side(-5.1, 4000), side(5.1, 8000), side(-5.1, 12000)] == [LEFT, RIGHT, RIGHT]
    assert side(-5.1, 16000, goal=(59.0, 0.0)) == LEFT


def test_rule_20_keeps_the_side_when_the_turn_onto_the_other_would_cross_e_br() -> None:
    """Rule 20's turn check: 10 m from the held pole, with the pole 3.5 m right of the way to the goal, a vehicle
    flying north turns onto the LEFT tangent in time and takes it; one already heading past the pole's right flank
    (north-east at 5 m/s) would swing through E_br on that turn, so it keeps the side it holds, and slows to
    reside_wait_fraction of the speed so that the turn fits a few cycles on."""
    obs = static((20.0, 0.0, 2.5))
    pos = (10.0, 0.0)
    a = -math.asin(3.5 / 10.0)
    desired = (5.0 * math.cos(a), 5.0 * math.sin(a))
    goal = (pos[0] + 12.0 * desired[0], pos[1] + 12.0 * desired[1])

    def flown(velocity: tuple[float, float], params: AvoidanceParams = P) -> tuple[int, float]:
        av = Avoider(params)
        assert av.update((2.0, 0.0), NORTH_5, NORTH_5, obs, 0, goal_ne_m=(60.0, 0.0)).side == RIGHT
        out = av.update(pos, velocity, desired, obs, 4000, goal_ne_m=goal)
        assert out.active and av.holding == (KNOWN, 0)
        return out.side, math.hypot(*out.velocity_ne_m_s)

    assert flown(NORTH_5)[0] == LEFT
    side, speed = flown((4.0, 3.0))
    assert side == RIGHT and speed <= P.reside_wait_fraction * P.max_speed_m_s + 1e-9
    side, speed = flown((4.0, 3.0), replace(P, reside_wait_fraction=1.0))
    assert side == RIGHT and speed > P.reside_wait_fraction * P.max_speed_m_s + 1.0


def test_rule_21_the_stopping_guard_limits_the_approach_to_a_mover_the_box_did_not_pick() -> None:
    """Rule 21: a pole ahead is passed RIGHT (east) while a mover abeam to the east, 4.5 m off, comes west at 2 m/s.
    The box picks the pole; the command's approach to the mover (relative to it) is cut to what a stop short of
    the guard's clearance allows. Another RUAV (ADS-B traffic) applies the same guard, so against it half the cut
    is taken (stop_traffic_share). Without the rule (and with the movers' cone check off, so the guard is alone)
    the command flies at the mover at 4 m/s."""
    params = replace(P, crowd_horizon_s=0.0)
    pole = static((12.0, 0.0, 2.0))
    gap_m = 4.5 - 2.0 * R_VEH - params.stop_clearance_m
    allowed = stopping_speed_m_s(gap_m, params.stopping)

    def approach(source: int, stop_for_movers: bool = True) -> float:
        other = ObstacleSet.build([(0.0, 4.5)], [R_VEH], [(0.0, -2.0)], source, 0, [2], 0)
        av = Avoider(replace(params, stop_for_movers=stop_for_movers))
        out = av.update(ORIGIN, NORTH_5, NORTH_5, merge(pole, other), 0, goal_ne_m=(60.0, 0.0))
        assert out.active and out.obstacle_index == 0 and out.side == RIGHT, "the box avoids the pole"
        return out.velocity_ne_m_s[1] - (-2.0)  # eastward, relative to the mover

    unguarded = approach(SENSED, stop_for_movers=False)
    assert unguarded > 2.0 * allowed
    sensed = approach(SENSED)
    assert sensed <= allowed + 1e-9
    assert unguarded - approach(TRAFFIC) == pytest.approx(params.stop_traffic_share * (unguarded - sensed))


def test_avoider_passes_the_desired_velocity_through_when_clear() -> None:
    av = Avoider(P)
    assert av.update(ORIGIN, NORTH_5, (4.0, 1.0), ObstacleSet.empty(), 0).velocity_ne_m_s == (4.0, 1.0)
    out = av.update(ORIGIN, NORTH_5, (4.0, 1.0), static((0.0, 30.0, 1.0)), 0)
    assert not out.active and out.velocity_ne_m_s == (4.0, 1.0) and out.target_ne_m is None
    off = Avoider(AvoidanceParams(enabled=False)).update(ORIGIN, NORTH_5, NORTH_5, static((10.0, 0.0, 2.0)), 0)
    assert not off.active and off.velocity_ne_m_s == NORTH_5


# --- head-on: rules of the air ------------------------------------------------------------------------------------


@pytest.mark.parametrize("offset_m", [0.0, 0.3, -0.3])
def test_head_on_both_vehicles_turn_to_their_right(offset_m: float) -> None:
    a_pos, a_vel = (0.0, 0.0), (5.0, 0.0)  # northbound
    b_pos, b_vel = (40.0, offset_m), (-5.0, 0.0)  # southbound, mirrored
    out_a = Avoider(P).update(a_pos, a_vel, a_vel, mover(b_pos, b_vel, ident=2), 0)
    out_b = Avoider(P).update(b_pos, b_vel, b_vel, mover(a_pos, a_vel, ident=1), 0)
    assert out_a.active and out_b.active and out_a.side == RIGHT and out_b.side == RIGHT
    assert out_a.velocity_ne_m_s[1] > 0.3, "A's right is east"
    assert out_b.velocity_ne_m_s[1] < -0.3, "B's right is west"


# --- kinematic flights ------------------------------------------------------------------------------------------

DT_S = 0.02
V_MAX = 5.0
A_MAX = 3.0


class PointMass:
    """A vehicle with a velocity limit and an acceleration limit, flying the FCC's leg guidance."""

    def __init__(self, start: tuple[float, float], end: tuple[float, float], avoid: bool) -> None:
        self.start, self.end = start, end
        self.p, self.v = start, (0.0, 0.0)
        self.yaw = math.atan2(end[1] - start[1], end[0] - start[0])
        self.avoider = Avoider(P) if avoid else None
        self.sides: set[int] = set()

    def step(self, obstacles: ObstacleSet, now_usec: int) -> None:
        g = leg_guidance(self.start, self.end, self.p, self.v, self.yaw, V_MAX, V_MAX, GuidanceParams())
        self.yaw = g.yaw_rad  # the nose follows the way
        cmd = g.velocity_ne_m_s
        if self.avoider is not None:
            out = self.avoider.update(self.p, self.v, cmd, obstacles, now_usec)
            cmd = out.velocity_ne_m_s
            if out.active and out.detection is not None:  # the box method's (not the stopping guard's alone)
                self.sides.add(out.side)
        dvn, dve = cmd[0] - self.v[0], cmd[1] - self.v[1]
        k = min(1.0, A_MAX * DT_S / max(math.hypot(dvn, dve), 1e-12))
        vn, ve = self.v[0] + k * dvn, self.v[1] + k * dve
        s = math.hypot(vn, ve)
        if s > V_MAX:
            vn, ve = vn * V_MAX / s, ve * V_MAX / s
        self.v = (vn, ve)
        self.p = (self.p[0] + vn * DT_S, self.p[1] + ve * DT_S)

    @property
    def arrived(self) -> bool:
        return math.hypot(self.p[0] - self.end[0], self.p[1] - self.end[1]) < 1.0 and math.hypot(*self.v) < 0.3


def fly_past(circles: list[tuple[float, float, float]], avoid: bool, start=(0.0, 0.0), end=(80.0, 0.0),
             seconds: float = 40.0) -> tuple[float, PointMass]:  # fmt: skip
    """Minimum clearance (center distance - radii) to the circles over the flight, and the vehicle."""
    obs = static(*circles)
    c = np.array(circles, dtype=float)
    veh = PointMass(start, end, avoid)
    clearance = math.inf
    for i in range(int(seconds / DT_S)):
        veh.step(obs, i * 20_000)
        d = np.hypot(c[:, 0] - veh.p[0], c[:, 1] - veh.p[1]) - c[:, 2] - R_VEH
        clearance = min(clearance, float(d.min()))
        if veh.arrived:
            break
    return clearance, veh


@pytest.mark.parametrize("offset_m", [0.0, 0.5, -1.5, 3.0])
def test_kinematic_flight_past_a_static_circle_keeps_the_margin_and_resumes_the_leg(offset_m: float) -> None:
    clearance, veh = fly_past([(40.0, offset_m, 2.5)], avoid=True)
    assert clearance >= MARGIN, f"clearance {clearance:.2f} m below the safety margin"
    assert veh.arrived, f"did not reach the leg's end: at {veh.p}"
    assert abs(veh.p[1]) < 0.5, "back on the leg"


def test_kinematic_flight_without_avoidance_collides() -> None:
    clearance, veh = fly_past([(40.0, 0.0, 2.5)], avoid=False)
    assert clearance < 0.0 and veh.arrived  # it flew through the obstacle: the test above is not vacuous


def test_kinematic_flight_through_a_field_and_past_a_side_by_side_pair() -> None:
    clearance, veh = fly_past([(20.0, -1.0, 2.0), (35.0, 3.0, 2.5), (50.0, -2.0, 3.0), (62.0, 1.0, 1.5)], True)
    assert clearance >= MARGIN and veh.arrived
    clearance, veh = fly_past([(30.0, -1.0, 1.5), (30.0, 4.0, 1.5)], True)
    assert clearance >= MARGIN and veh.arrived and veh.sides == {LEFT}


def fly_head_on(avoid: bool, offset_m: float = 0.0, seconds: float = 30.0) -> tuple[float, PointMass, PointMass]:
    """Two RUAVs on reciprocal legs, each seeing the other as ADS-B traffic; minimum clearance (radii off)."""
    a = PointMass((0.0, 0.0), (60.0, 0.0), avoid)
    b = PointMass((60.0, offset_m), (0.0, offset_m), avoid)
    clearance = math.inf
    for i in range(int(seconds / DT_S)):
        us = i * 20_000
        seen_by_a = mover(b.p, b.v, R_VEH, 2, us)
        seen_by_b = mover(a.p, a.v, R_VEH, 1, us)
        a.step(seen_by_a, us)
        b.step(seen_by_b, us)
        clearance = min(clearance, math.hypot(a.p[0] - b.p[0], a.p[1] - b.p[1]) - 2 * R_VEH)
    return clearance, a, b


@pytest.mark.parametrize("offset_m", [0.0, 0.3, 2.0])
def test_two_point_masses_head_on_both_pass_with_the_margin(offset_m: float) -> None:
    clearance, a, b = fly_head_on(True, offset_m)
    assert clearance >= MARGIN, f"clearance {clearance:.2f} m"
    assert a.arrived and b.arrived
    assert a.sides == b.sides and len(a.sides) == 1, "both pass on the same hand (their own right, or both left)"
    if abs(offset_m) < 1.0:
        assert a.sides == {RIGHT}


def test_two_point_masses_head_on_without_avoidance_collide() -> None:
    clearance, _, _ = fly_head_on(False)
    assert clearance < 0.0


def test_kinematic_flight_past_a_crossing_mover() -> None:
    veh = PointMass((0.0, 0.0), (80.0, 0.0), True)
    blind = PointMass((0.0, 0.0), (80.0, 0.0), False)
    c0, vel, r = (40.0, -26.5), (0.0, 3.0), 1.0  # it crosses the leg where the vehicle gets there
    clear = {id(veh): math.inf, id(blind): math.inf}
    for i in range(int(30.0 / DT_S)):
        us, t = i * 20_000, i * DT_S
        c = (c0[0] + vel[0] * t, c0[1] + vel[1] * t)
        for v in (veh, blind):
            v.step(mover(c, vel, r, 7, us), us)
            clear[id(v)] = min(clear[id(v)], math.hypot(v.p[0] - c[0] - vel[0] * DT_S,
                                                        v.p[1] - c[1] - vel[1] * DT_S) - r - R_VEH)  # fmt: skip
    assert clear[id(blind)] < 0.0
    assert clear[id(veh)] >= MARGIN and veh.arrived


# --- the picture: scan clustering and tracking --------------------------------------------------------------------


def cast_scan(time_usec: int, position: tuple[float, float], yaw_rad: float,
              circles: list[tuple[float, float, float]], max_m: float = 40.0) -> ObstacleScan:  # fmt: skip
    """A 72-sector body-frame scan of circles (north, east, radius), ranges from the vehicle's center."""
    ang = yaw_rad + np.radians(np.arange(72) * 5.0)
    rays = np.column_stack((np.cos(ang), np.sin(ang)))
    c = np.array(circles, dtype=float).reshape(-1, 3)
    d = c[:, :2] - np.asarray(position)
    tca = rays @ d.T
    disc = c[:, 2] ** 2 - (d * d).sum(1) + tca**2
    t = np.where((disc >= 0) & (tca > 0), tca - np.sqrt(np.maximum(disc, 0.0)), np.inf).min(axis=1, initial=np.inf)
    t[t > max_m] = np.inf
    return ObstacleScan(time_usec, tuple(t.tolist()), max_distance_m=max_m)


@pytest.mark.parametrize("bearing_deg", [0.0, 1.3, 2.5, 3.7])
def test_scan_cluster_recovers_a_circle(bearing_deg: float) -> None:
    pos, yaw = (5.0, -2.0), math.radians(30.0)
    b = math.radians(bearing_deg) + yaw
    center = (pos[0] + 12.0 * math.cos(b), pos[1] + 12.0 * math.sin(b))
    clusters = cluster_scan(cast_scan(0, pos, yaw, [(*center, 2.5)]), pos, yaw)
    assert len(clusters) == 1
    cl = clusters[0]
    assert math.hypot(cl.center_ne_m[0] - center[0], cl.center_ne_m[1] - center[1]) < 0.5
    assert cl.radius_m == pytest.approx(2.5, abs=0.5)
    assert cl.range_m == pytest.approx(12.0 - 2.5, abs=0.2), "the near surface"


def test_hits_on_known_obstacles_form_no_cluster_and_still_hide() -> None:
    """Two known poles nearly in line at 20-30 m run together in the scan (a 5 deg sector spans 2 m there) into one
    cluster between them, a body that is not there; with the fence's circles given, their hits form none. An
    unknown pole beside them is still found, and marked hidden where a known pole's hits are in front of it."""
    near, far = (19.0, 1.5, 1.1), (27.0, 0.8, 3.0)
    scan = cast_scan(0, ORIGIN, 0.0, [near, far])
    merged = cluster_scan(scan, ORIGIN, 0.0)
    assert len(merged) == 1 and merged[0].radius_m > 3.0, "run together without the fence"
    known = ObstacleSet.build(np.array([near[:2], far[:2]]), [near[2], far[2]], source=KNOWN)
    assert cluster_scan(scan, ORIGIN, 0.0, known=known) == []
    tracker = ScanTracker()
    tracker.update(scan, ORIGIN, 0.0, 0, known=known)
    assert len(tracker) == 0, "the tracker is given the fence too"
    unknown = (33.0, -4.5, 2.5)  # beside the far pole and behind it: the sector next to it sees the pole
    clusters = cluster_scan(cast_scan(0, ORIGIN, 0.0, [near, far, unknown]), ORIGIN, 0.0, known=known)
    assert len(clusters) == 1 and clusters[0].occluded
    assert math.hypot(clusters[0].center_ne_m[0] - 33.0, clusters[0].center_ne_m[1] + 4.5) < 3.0
    lone = cluster_scan(cast_scan(0, ORIGIN, 0.0, [unknown]), ORIGIN, 0.0, known=known)
    assert len(lone) == 1 and not lone[0].occluded


def test_scan_clusters_separate_obstacles_and_far_small_ones() -> None:
    circles = [(10.0, 0.0, 1.0), (0.0, -15.0, 3.0), (-20.0, 5.0, 2.0), (25.0, 25.0, 1.5)]
    clusters = cluster_scan(cast_scan(0, ORIGIN, 0.0, circles), ORIGIN, 0.0)
    assert len(clusters) == 4
    for n, e, r in circles:
        best = min(clusters, key=lambda c: math.hypot(c.center_ne_m[0] - n, c.center_ne_m[1] - e))
        assert math.hypot(best.center_ne_m[0] - n, best.center_ne_m[1] - e) < 1.5
        assert best.radius_m >= 0.5 * r
    assert cluster_scan(ObstacleScan(0, (math.inf,) * 72), ORIGIN, 0.0) == []
    assert cluster_scan(ObstacleScan(0, (math.nan,) * 72), ORIGIN, 0.0) == []


def test_scan_tracker_tracks_a_mover_and_keeps_a_static_one_still() -> None:
    tracker = ScanTracker()
    for i in range(41):  # 4 s at 10 Hz; the vehicle flies north at 2 m/s and yaws
        t = 0.1 * i
        us = int(t * 1e6)
        own = (2.0 * t, 0.0)
        yaw = 0.2 * t
        circles = [(15.0, -10.0 + 2.0 * t, 1.5), (20.0, 8.0, 2.5)]
        tracker.update(cast_scan(us, own, yaw, circles), own, yaw, us)
    obs = tracker.obstacles(us)
    assert len(obs) == 2 and set(obs.source.tolist()) == {SENSED}
    i_mov = int(np.argmin(np.hypot(*(obs.centers_ne_m - (15.0, -2.0)).T)))
    i_st = 1 - i_mov
    assert obs.centers_ne_m[i_mov] == pytest.approx((15.0, -2.0), abs=0.5)
    assert obs.velocities_ne_m_s[i_mov] == pytest.approx((0.0, 2.0), abs=0.3)
    assert obs.centers_ne_m[i_st] == pytest.approx((20.0, 8.0), abs=0.5)
    assert tuple(obs.velocities_ne_m_s[i_st]) == (0.0, 0.0)
    assert obs.radii_m[i_st] == pytest.approx(2.5, abs=0.5)
    # extrapolated between scans; the mover dropped when unseen for a second, the anchored static one after 3 s
    assert tracker.obstacles(us + 500_000).centers_ne_m[i_mov] == pytest.approx((15.0, -1.0), abs=0.5)
    later = tracker.obstacles(us + 1_100_000)
    assert len(later) == 1 and later.centers_ne_m[0] == pytest.approx((20.0, 8.0), abs=0.5)
    tracker.update(cast_scan(us + 1_200_000, ORIGIN, 0.0, []), ORIGIN, 0.0)
    assert len(tracker) == 1
    assert len(tracker.obstacles(us + 3_100_000)) == 0
    tracker.update(cast_scan(us + 3_200_000, ORIGIN, 0.0, []), ORIGIN, 0.0)
    assert len(tracker) == 0


def test_scan_cluster_marks_a_body_partly_hidden_behind_a_nearer_one() -> None:
    pole, front = (20.0, 0.0, 3.0), (8.0, 1.6, 0.8)  # the front one covers the pole's eastern half
    clusters = cluster_scan(cast_scan(0, ORIGIN, 0.0, [pole, front]), ORIGIN, 0.0)
    assert len(clusters) == 2
    far, near = sorted(clusters, key=lambda c: -c.range_m)
    assert far.occluded and not near.occluded
    assert not any(c.occluded for c in cluster_scan(cast_scan(0, ORIGIN, 0.0, [pole]), ORIGIN, 0.0))
    # a scan of 180 deg: a body at its first sector may go on beyond it
    half = cast_scan(0, ORIGIN, 0.0, [(12.0, 0.5, 2.0), (12.0, 12.0, 1.0)])
    half = ObstacleScan(0, half.distances_m[:36], max_distance_m=half.max_distance_m)
    (edge, inside) = sorted(cluster_scan(half, ORIGIN, 0.0), key=lambda c: c.first_sector)
    assert edge.first_sector == 0 and edge.occluded and not inside.occluded


def test_scan_tracker_keeps_a_pole_still_while_a_mover_crosses_in_front() -> None:
    """A hidden cluster's center moves with what shows of it; the pole's track must not take that as motion."""
    tracker, pole = ScanTracker(), (20.0, 0.0, 2.8)
    for i in range(81):  # the vehicle hovers; from 3 s a 0.8 m body crosses 8 m in front at 4 m/s
        t = 0.1 * i
        us = int(t * 1e6)
        circles = [pole] + ([(9.0, -10.0 + 4.0 * (t - 3.0), 0.8)] if t >= 3.0 else [])
        tracker.update(cast_scan(us, ORIGIN, 0.0, circles), ORIGIN, 0.0, us)
        obs = tracker.obstacles(us)
        at_pole = np.hypot(*(obs.centers_ne_m - pole[:2]).T) < 1.5
        assert np.count_nonzero(at_pole) == 1, f"the pole as one track at {t:.1f} s"
        assert not np.any(obs.velocities_ne_m_s[at_pole]), f"the pole still at {t:.1f} s"
        if i == 29:
            pole_id = int(obs.ids[at_pole][0])
    assert int(obs.ids[at_pole][0]) == pole_id, "the same track throughout"
    mover = ~at_pole
    assert np.count_nonzero(mover) == 1 and obs.velocities_ne_m_s[mover][0] == pytest.approx((0.0, 4.0), abs=0.5)


def test_scan_tracker_reports_a_far_pole_still_through_a_heading_error_that_swings() -> None:
    """The estimate's heading swings by degrees in a turn (docs/avoidance.md, "Far tracks"): 3 deg over a second
    moves a pole 30 m away at 1.6 m/s, a speed the tracker would report. Far off, it is reported static; a mover
    as fast as that, near, is a mover."""
    def run(pole: tuple[float, float, float], swing_deg: float, mover_m_s: float = 0.0) -> list[np.ndarray]:
        tracker, reported = ScanTracker(), []
        for i in range(31):
            t = 0.1 * i
            us = int(t * 1e6)
            believed_yaw = math.radians(swing_deg * min(max(t - 0.5, 0.0), 1.0))  # before it is anchored (1 s)
            scan = cast_scan(us, ORIGIN, 0.0, [(pole[0], pole[1] + mover_m_s * t, pole[2])])
            tracker.update(scan, ORIGIN, believed_yaw, us)
            reported.append(tracker.obstacles(us).velocities_ne_m_s)
        return reported

    assert not any(np.any(v) for v in run((30.0, 0.0, 1.5), 3.0)), "the far pole stays still"
    near_mover = run((8.0, 0.0, 1.0), 0.0, 1.2)[-1]
    assert len(near_mover) == 1 and near_mover[0] == pytest.approx((0.0, 1.2), abs=0.4), "a near mover moves"


def test_scan_tracker_takes_a_jump_of_the_center_as_no_motion() -> None:
    """Two poles in line run together in the scan, then part: the center of the near one's track jumps by metres
    and back. A jump is not motion: no velocity. A mover at 3 m/s (0.3 m a scan) still gets its velocity."""
    tracker, near, far = ScanTracker(ScanParams(anchor_hits=1000)), (12.0, 0.0, 1.0), (16.5, 1.0, 2.5)
    for i in range(30):
        us = int(0.1 * i * 1e6)
        circles = [near, far] if 10 <= i < 13 else [near]  # the far one shows for three scans, run together
        tracker.update(cast_scan(us, ORIGIN, 0.0, circles), ORIGIN, 0.0, us)
        obs = tracker.obstacles(us)
        assert len(obs) == 1 and not np.any(obs.velocities_ne_m_s), f"the near pole still at scan {i}"
    tracker = ScanTracker()
    for i in range(30):
        us = int(0.1 * i * 1e6)
        tracker.update(cast_scan(us, ORIGIN, 0.0, [(10.0, -4.0 + 0.3 * i, 1.0)]), ORIGIN, 0.0, us)
    assert tracker.obstacles(us).velocities_ne_m_s[0] == pytest.approx((0.0, 3.0), abs=0.5)


def test_scan_tracker_keeps_an_anchored_pole_through_a_mover_run_together_with_it() -> None:
    """A mover brushing past a pole runs into one cluster with it; the pole's track must not leave with the mover."""
    tracker, pole = ScanTracker(), (15.0, 0.0, 2.0)
    for i in range(81):  # from 2 s a 1.5 m body passes 0.5 m beside the pole, north to south, at 3 m/s
        t = 0.1 * i
        us = int(t * 1e6)
        circles = [pole] + ([(15.0 + 12.0 - 3.0 * (t - 2.0), 4.0, 1.5)] if t >= 2.0 else [])
        tracker.update(cast_scan(us, ORIGIN, 0.0, circles), ORIGIN, 0.0, us)
        obs = tracker.obstacles(us)
        near = np.hypot(*(obs.centers_ne_m - pole[:2]).T) < 1.0
        assert np.count_nonzero(near & ~np.any(obs.velocities_ne_m_s, axis=1)) >= 1, f"the pole kept at {t:.1f} s"
        if i == 19:
            pole_id = int(obs.ids[near][0])
    assert pole_id in obs.ids.tolist(), "the pole's track kept throughout"


def test_scan_tracker_releases_an_anchored_track_that_walks_away() -> None:
    """A slow mover can be anchored while its velocity is still settling (mixed-s100-00184: a 1.16 m/s mover first
    seen 25 m off, anchored after a second, then reported still for 8 s until it hit the vehicle). A fixed body
    does not walk away: once the anchored center leaves its gate at 0.4 m/s or more, the track moves again. Here
    the body stands for 1.5 s (anchored), then walks east at 1.2 m/s, 8 m off."""
    tracker, moving = ScanTracker(), []
    for i in range(61):
        t = 0.1 * i
        us = int(t * 1e6)
        east = 1.2 * max(t - 1.5, 0.0)
        tracker.update(cast_scan(us, ORIGIN, 0.0, [(8.0, east, 1.2)]), ORIGIN, 0.0, us)
        if i == 14:
            assert tracker.anchored_ids().size == 1, "standing still, it is anchored"
        obs = tracker.obstacles(us)
        assert len(obs) == 1, "one track throughout"
        if i > 45:
            moving.append(obs.velocities_ne_m_s[0])
    assert tracker.anchored_ids().size == 0 and obs.centers_ne_m[0] == pytest.approx((8.0, 5.4), abs=0.8)
    assert sum(v[1] > 0.5 for v in moving) >= 12, "reported moving east again"
    assert np.mean(moving, axis=0) == pytest.approx((0.0, 1.2), abs=0.3)


# --- the picture: traffic, fence, fusion ------------------------------------------------------------------------


def report(icao: int, north: float, east: float, course_deg: float, speed: float) -> TrafficReport:
    g = FRAME.to_geodetic(north, east, -10.0)
    return TrafficReport(icao, g.lat_deg, g.lon_deg, g.alt_msl_m, math.radians(course_deg), speed)


def test_traffic_table_positions_velocities_staleness_and_own_ship() -> None:
    table = TrafficTable(own_icao=0x100001)
    table.update(report(0x100001, 5.0, 5.0, 0.0, 5.0), FRAME, 0)  # ourselves
    table.update(report(0x100002, 30.0, -10.0, 90.0, 4.0), FRAME, 0)  # going east
    obs = table.obstacles(0)
    assert len(obs) == 1 and int(obs.ids[0]) == 0x100002 and int(obs.source[0]) == TRAFFIC
    assert obs.centers_ne_m[0] == pytest.approx((30.0, -10.0), abs=0.05)
    assert obs.velocities_ne_m_s[0] == pytest.approx((0.0, 4.0), abs=1e-6)
    assert obs.radii_m[0] == pytest.approx(R_VEH)
    assert table.obstacles(1_000_000).centers_ne_m[0] == pytest.approx((30.0, -6.0), abs=0.05), "extrapolated"
    assert len(table.obstacles(2_900_000)) == 1
    assert len(table.obstacles(3_100_000)) == 0, "stale after 3 s"
    table.update(report(0x100003, 0.0, 0.0, 0.0, 0.0), FRAME, 3_200_000)
    assert len(table) == 1, "the stale one is pruned"


def test_fence_circle_exclusions_become_known_obstacles() -> None:
    g = FRAME.to_geodetic(35.0, 0.0, 0.0)
    circle = MissionItem(0, mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, param1=2.5,
                         x=round(g.lat_deg * 1e7), y=round(g.lon_deg * 1e7), mission_type=FENCE)  # fmt: skip
    corners = [FRAME.to_geodetic(n, e, 0.0) for n, e in ((-10, -10), (-10, -6), (-6, -6), (-6, -10))]
    square = [MissionItem(1 + i, mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                          param1=4, x=round(v.lat_deg * 1e7), y=round(v.lon_deg * 1e7), mission_type=FENCE)
              for i, v in enumerate(corners)]  # fmt: skip
    inclusion = MissionItem(5, mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, param1=500,
                            x=circle.x, y=circle.y, mission_type=FENCE)  # fmt: skip
    obs = obstacles_from_fence([circle, *square, inclusion], FRAME)
    assert len(obs) == 2 and set(obs.source.tolist()) == {KNOWN}
    assert obs.centers_ne_m[0] == pytest.approx((35.0, 0.0), abs=0.02) and obs.radii_m[0] == 2.5
    assert obs.centers_ne_m[1] == pytest.approx((-8.0, -8.0), abs=0.02)
    assert obs.radii_m[1] == pytest.approx(2.0 * math.sqrt(2.0), abs=0.02), "the polygon's circumscribed circle"
    assert len(obstacles_from_fence(square, FRAME, polygons=False)) == 0


def test_the_fence_is_avoided_wider_by_its_gps_margin() -> None:
    """OA_FENCE_M: the fence's circles enter the avoider's picture grown by 0.25 m (they are placed through the GPS
    fix, whose error a scanned obstacle's relative position does not carry); the tracker's filter of the fence's
    own hits keeps them as they are. 0 turns it off."""
    from fcc.core import FlightComputer

    fc = FlightComputer()
    fc.known = static((35.0, 0.0, 2.5))
    fc.apply_params()
    assert fc.commander.picture is not None and fc.commander.picture.radii_m.tolist() == [2.75]
    assert fc.known.radii_m.tolist() == [2.5], "the fence itself is unchanged"
    fc.params.set("OA_FENCE_M", 0.0)
    fc.apply_params()
    assert fc.commander.picture.radii_m.tolist() == [2.5]
    assert static((1.0, 2.0, 1.0)).grown(0.25).radii_m.tolist() == [1.25]


def test_fuse_drops_scan_clusters_that_duplicate_fence_or_traffic() -> None:
    known = static((35.0, 0.0, 2.5))
    traffic = mover((10.0, 10.0), (0.0, 3.0), R_VEH, 0x100002)
    sensed = ObstacleSet.build([(34.6, 0.3), (10.2, 9.9), (-20.0, 0.0)], [2.3, 1.0, 1.5], None, SENSED, 0, [1, 2, 3])
    pic = fuse(known, sensed, traffic, margin_m=1.0)
    assert len(pic) == 3
    assert sorted(pic.source.tolist()) == [KNOWN, SENSED, TRAFFIC]
    i_t = int(np.flatnonzero(pic.source == TRAFFIC)[0])
    assert pic.radii_m[i_t] == pytest.approx(1.0), "the traffic target takes the scan's larger size"
    assert pic.velocities_ne_m_s[i_t] == pytest.approx((0.0, 3.0)), "and keeps its ADS-B velocity"
    assert pic.centers_ne_m[int(np.flatnonzero(pic.source == SENSED)[0])] == pytest.approx((-20.0, 0.0))
    assert len(fuse(None, None, None)) == 0
    assert len(merge()) == 0 and len(merge(ObstacleSet.empty(), known)) == 1


def test_obstacle_set_validation_and_lookup() -> None:
    with pytest.raises(ValueError):
        ObstacleSet(np.zeros((2, 2)), np.zeros(3), np.zeros((2, 2)), np.zeros(2, dtype=np.int64),
                    np.zeros(2, dtype=np.int64), np.zeros(2, dtype=np.int64))  # fmt: skip
    obs = ObstacleSet.build([(1.0, 2.0), (3.0, 4.0)], [1.0, 2.0], None, [KNOWN, TRAFFIC], 0, [7, 7])
    assert obs.index_of(TRAFFIC, 7) == 1 and obs.index_of(KNOWN, 7) == 0 and obs.index_of(SENSED, 7) == -1
    assert obs.get(1).center_ne_m == (3.0, 4.0) and not obs.moving
    assert obs.centers_ne_m.flags.writeable is False


def test_fuse_takes_a_cluster_overlapping_a_traffic_target_for_that_target() -> None:
    # a transponder-carrying mover of radius 1.2 m: the scan fits its center 2.3 m from where ADS-B (extrapolated)
    # puts it, farther than ADS-B's assumed radius + margin (1.775 m), but the two circles overlap: one body
    traffic = mover((10.0, 10.0), (0.0, 3.0), R_VEH, 0x100002)
    sensed = ObstacleSet.build([(10.0, 12.3), (10.0, 15.5)], [1.2, 1.2], None, SENSED, 0, [1, 2])
    pic = fuse(None, sensed, traffic, margin_m=1.0)
    assert len(pic) == 2, "the overlapping cluster is the target; the one 5.5 m away is another body"
    i_t = int(np.flatnonzero(pic.source == TRAFFIC)[0])
    assert pic.radii_m[i_t] == pytest.approx(R_VEH), "a cluster off its center does not give it its size"
    assert pic.centers_ne_m[int(np.flatnonzero(pic.source == SENSED)[0])] == pytest.approx((10.0, 15.5))


def test_fuse_keeps_an_anchored_scan_track_beside_a_moving_target() -> None:
    # a pole (scan track 3, anchored) 2.4 m from a passing transponder-carrying mover: the circles overlap
    traffic = mover((10.0, 10.0), (0.0, 3.0), R_VEH, 0x100002)
    sensed = ObstacleSet.build([(10.0, 12.4)], [1.1], None, SENSED, 0, [3])
    assert len(fuse(None, sensed, traffic)) == 1, "without history the overlap makes them one body"
    pic = fuse(None, sensed, traffic, anchored_ids=np.array([3]))
    assert sorted(pic.source.tolist()) == [SENSED, TRAFFIC], "a fixed body is not the mover passing it"
    hovering = mover((10.0, 10.0), (0.0, 0.0), R_VEH, 0x100002)
    assert len(fuse(None, sensed, hovering, anchored_ids=np.array([3]))) == 1, "a target standing still may be it"
