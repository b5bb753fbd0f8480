"""Rule 14, the movers' guard (fcc/avoidance/crowd.py): a command is checked against every mover's collision cone
at once, and replaced by the nearest one that no cone holds within the horizon."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from fcc.avoidance import RIGHT, TRAFFIC, AvoidanceParams, ObstacleSet, SteeringAvoider
from fcc.avoidance.crowd import CrowdParams, clear_of_movers, first_conflict_s, guard_command, in_conflict
from fcc.fcc_params import avoider_params, make_registry

P = CrowdParams()
E = 3.15  # E_br of a RUAV seen by a RUAV: 0.775 + 0.775 + 1.6


def _conflict(v: complex, d: complex, vo: complex, e: float = E) -> float:
    return float(first_conflict_s(np.array([v]), np.array([d]), np.array([vo]), np.array([e]))[0])


def test_the_first_conflict_is_when_the_relative_motion_enters_e_br() -> None:
    assert _conflict(4 + 0j, 30 + 0j, -4 + 0j) == pytest.approx((30.0 - E) / 8.0)  # head-on
    assert _conflict(4 + 0j, 30 + 0j, 4 + 0j) == math.inf  # the same velocity: never closer
    assert _conflict(-4 + 0j, 30 + 0j, -4 + 0j) == math.inf  # going the same way, apart
    assert _conflict(4 + 0j, 30 + 4j, -4 + 0j) == math.inf  # passing 4 m to the side, outside E_br
    assert _conflict(4 + 0j, 30 + 3j, -4 + 0j) < math.inf  # 3 m: inside it
    assert _conflict(1 + 0j, 2 + 0j, 0j) == 0.0  # already inside and closing
    assert _conflict(-1 + 0j, 2 + 0j, 0j) == math.inf  # inside and leaving: no conflict


def test_a_command_no_cone_holds_passes_unchanged() -> None:
    d, vo, e = np.array([30 + 10j]), np.array([-4 + 0j]), np.array([E])
    assert clear_of_movers(4 + 0j, d, vo, e, P) == 4 + 0j


def test_a_head_on_mover_inside_the_horizon_is_given_way_to_on_the_right() -> None:
    d, vo, e = np.array([20 + 0j]), np.array([-4 + 0j]), np.array([E])  # dead ahead, meets us in 2.1 s
    v = clear_of_movers(4 + 0j, d, vo, e, P)
    assert _conflict(v, d[0], vo[0]) >= P.horizon_s
    assert v.imag > 0.0  # turned right (east of north), as every RUAV gives way
    assert abs(v) == pytest.approx(4.0)  # a turn is enough here: no need to slow down
    # a little left of the line, the smaller turn (right again) is taken; a little right of it, the smaller turn
    # is left: both vehicles see each other on the same side, so their two turns still add up
    assert clear_of_movers(4 + 0j, np.array([20 - 0.5j]), vo, e, P).imag > 0.0
    assert clear_of_movers(4 + 0j, np.array([20 + 1.5j]), vo, e, P).imag < 0.0


def test_boxed_in_the_latest_conflict_is_flown() -> None:
    # movers closing from every side at once: no candidate is free; the one whose conflict comes last is taken
    ring = 6.0 * np.exp(1j * np.radians(np.arange(0, 360, 30)))
    v = clear_of_movers(3 + 0j, ring, -ring / 6.0, np.full(ring.shape, E), P)
    cand_t = _conflict_all(v, ring)
    assert cand_t < P.horizon_s
    assert cand_t >= _conflict_all(3 + 0j, ring)


def _conflict_all(v: complex, ring: np.ndarray) -> float:
    return float(first_conflict_s(np.array([v]), ring, -ring / 6.0, np.full(ring.shape, E))[0])


# --- in the steering behaviours ---------------------------------------------------------------------------------

STEERING = AvoidanceParams()


def _corner() -> ObstacleSet:
    # a RUAV head-on 25 m ahead (the box's threat, passed right) and a second one crossing from the right front,
    # which the tangent around the first runs into
    return ObstacleSet.build([(25.0, 0.0), (8.0, 9.0)], [0.775] * 2, [(-4.0, 0.0), (-2.0, -2.0)], TRAFFIC, 0,
                             [2, 3], 0)  # fmt: skip


def test_the_guard_turns_a_command_that_would_enter_a_movers_e_br_soon() -> None:
    # the OAA's force on the tangent turns the command into the second (rule 17 off: rule 17 would leave it out)
    forced = replace(STEERING, force_check=False)
    args = ((0.0, 0.0), (4.0, 0.0), (4.0, 0.0), _corner(), 0)
    with_guard = SteeringAvoider(forced).update(*args, max_speed_m_s=4.0)
    without = SteeringAvoider(replace(forced, crowd_horizon_s=0.0)).update(*args, max_speed_m_s=4.0)
    assert without.obstacle_index == 0 and without.side == with_guard.side == RIGHT  # the box: around the first
    d, vo = _corner().z, _corner().vz
    v0, v1 = complex(*without.velocity_ne_m_s), complex(*with_guard.velocity_ne_m_s)
    assert _conflict(v0, d[1], vo[1]) < STEERING.crowd_horizon_s  # the tangent: into the second within 1.3 s
    assert with_guard.active
    assert min(_conflict(v1, d[k], vo[k]) for k in (0, 1)) >= STEERING.crowd_horizon_s  # clear of both


def test_the_guard_leaves_the_paper_variant_and_static_obstacles_alone() -> None:
    paper = replace(STEERING, paper=True)
    args = ((0.0, 0.0), (4.0, 0.0), (4.0, 0.0), _corner(), 0)
    off = replace(paper, crowd_horizon_s=0.0)
    assert SteeringAvoider(paper).update(*args).velocity_ne_m_s == SteeringAvoider(off).update(*args).velocity_ne_m_s
    pole = ObstacleSet.build([(8.0, 4.0)], [0.775])  # the same circle, standing still: rule 12's, not this one's
    a = SteeringAvoider(STEERING).update((0.0, 0.0), (4.0, 0.0), (4.0, 0.0), pole, 0)
    b = SteeringAvoider(replace(STEERING, crowd_horizon_s=0.0)).update((0.0, 0.0), (4.0, 0.0), (4.0, 0.0), pole, 0)
    assert a.velocity_ne_m_s == b.velocity_ne_m_s


def test_oa_crowd_t_s_sets_the_horizon_and_zero_turns_it_off() -> None:
    r = make_registry()
    assert avoider_params(r).crowd_horizon_s == CrowdParams().horizon_s
    r.set("OA_CROWD_T_S", 0.0)
    got = avoider_params(r)
    assert isinstance(got, AvoidanceParams) and got.crowd_horizon_s == 0.0


def test_the_one_command_check_agrees_with_the_candidates_check() -> None:
    rng = np.random.default_rng(7)
    agree = 0
    for _ in range(2000):
        n = int(rng.integers(1, 6))
        d = rng.uniform(-20, 20, n) + 1j * rng.uniform(-20, 20, n)
        vo = rng.uniform(-4, 4, n) + 1j * rng.uniform(-4, 4, n)
        e = rng.uniform(1.0, 5.0, n)
        v = complex(rng.uniform(-5, 5), rng.uniform(-5, 5))
        v0 = None if rng.random() < 0.3 else complex(rng.uniform(-5, 5), rng.uniform(-5, 5))
        slow = float(first_conflict_s(np.array([v]), d, vo, e, v0, P)[0]) < P.horizon_s
        assert in_conflict(v, d, vo, e, v0, P) == slow, (v, v0, d, vo, e)
        agree += slow
    assert 200 < agree < 1800  # both outcomes well represented


# --- rule 15: the path flown from the velocity now ---------------------------------------------------------------


def _flown(v0: complex, v: complex, t: float, a: float) -> complex:
    """The vehicle's position at t: the velocity changing toward v at a, integrated finely."""
    dt, p, vel = 1e-3, 0j, v0
    for _ in range(round(t / dt)):
        dv = v - vel
        step = a * dt
        vel = v if abs(dv) <= step else vel + dv * (step / abs(dv))
        p += vel * dt
    return p


def test_the_pieces_follow_the_turn_flown_from_the_velocity_now() -> None:
    from fcc.avoidance.crowd import _pieces

    for v0, v in ((5 + 0j, 5j), (5 + 0j, -5 + 0j), (2 - 1j, 4 + 3j), (4 + 0j, 4 + 0j)):
        pieces = _pieces(v.real, v.imag, v0.real, v0.imag, P.horizon_s, P.accel_m_s2)
        assert pieces[1][0] == pieces[0][5] and pieces[2][0] == pieces[1][0] + pieces[1][5]  # end to end
        for t in np.arange(0.0, P.horizon_s + 1e-9, 0.25):  # where the pieces put the vehicle at t
            t0, pn, pe, un, ue, _ = next(pc for pc in reversed(pieces) if pc[0] <= t + 1e-12)
            at = complex(pn + un * (t - t0), pe + ue * (t - t0))
            # the chords of the parabola: within |dv|^2 / (32 a) of it (0.52 m for a 90 deg turn at 5 m/s)
            assert abs(at - _flown(v0, v, t, P.accel_m_s2)) <= abs(v - v0) ** 2 / (32 * P.accel_m_s2) + 0.01


def test_a_turn_the_vehicle_cannot_make_at_once_is_checked_along_its_path() -> None:
    # flying north at 5 m/s, commanded east: the vehicle carries on north for most of two seconds, through a
    # RUAV hovering 4.8 m ahead and a little right that the straight eastward cone never meets
    d, vo, e = np.array([4.6 + 1.2j]), np.array([0.1 + 0j]), np.array([E])
    assert not in_conflict(5j, d, vo, e, None, P)  # at once: clear
    assert in_conflict(5j, d, vo, e, 5 + 0j, P)  # along the turn from north: into it
    instant = replace(P, accel_m_s2=math.inf)
    assert not in_conflict(5j, d, vo, e, 5 + 0j, instant)  # OA_TURN_ACC infinite: the straight velocity obstacle
    t_east = float(first_conflict_s(np.array([5j]), d, vo, e, 5 + 0j, P)[0])
    v = clear_of_movers(5j, d, vo, e, P, 5 + 0j)
    assert v != 5j and float(first_conflict_s(np.array([v]), d, vo, e, 5 + 0j, P)[0]) > t_east  # a later one


def test_the_kernels_give_their_python_functions_floats() -> None:
    from fcc.avoidance.crowd import _clear, _escape, _first_conflict, _guard, _min_gap

    rng = np.random.default_rng(11)
    for _ in range(300):
        n = int(rng.integers(1, 8))
        d = rng.uniform(-15, 15, n) + 1j * rng.uniform(-15, 15, n)
        vo = rng.uniform(-4, 4, n) + 1j * rng.uniform(-4, 4, n)
        e = rng.uniform(1.0, 5.0, n)
        v, v0 = rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2) if rng.random() < 0.8 else (math.nan, math.nan)
        for stop in (-math.inf, P.horizon_s):
            args = (v[0], v[1], v0[0], v0[1], d, vo, e, P.horizon_s, P.accel_m_s2, stop)
            assert _first_conflict(*args) == _first_conflict.py_func(*args)
        args = (v[0], v[1], v0[0], v0[1], d, vo, e, P.horizon_s, P.accel_m_s2, P.turn_step_deg, P.max_turn_deg,
                P.left_penalty_m_s)  # fmt: skip
        assert _clear(*args) == _clear.py_func(*args)
        zs, es = rng.uniform(-15, 15, 3) + 1j * rng.uniform(-15, 15, 3), rng.uniform(1.0, 4.0, 3)
        if rng.random() < 0.3:
            v = np.zeros(2)  # stopped: the escape (rule 18)
        args = (v[0], v[1], v0[0], v0[1], d, vo, e, np.abs(vo), zs, es, 0.1, 0.5, -0.5, P.horizon_s, P.accel_m_s2,
                P.turn_step_deg, P.max_turn_deg, P.left_penalty_m_s, P.escape_speed_m_s,
                P.follow_cone_deg if rng.random() < 0.7 else 0.0, P.follow_closing_m_s)  # fmt: skip
        assert _guard(*args) == _guard.py_func(*args)
        args = (v0[0], v0[1], d, vo, e, P.horizon_s, P.accel_m_s2, P.turn_step_deg, P.escape_speed_m_s)
        assert _escape(*args) == _escape.py_func(*args)
        args = (v[0], v[1], v0[0], v0[1], d, vo, e, P.horizon_s, P.accel_m_s2)
        assert _min_gap(*args) == _min_gap.py_func(*args)


def test_a_stopped_vehicle_leaves_a_movers_way() -> None:
    """Rule 18 (mixed-s100-00004): braked between a pole and a mover, both ways round the pole blocked, the vehicle
    stopped and the 1.7 m mover ran into it. A zero command in a mover's way is replaced by the nearest escape
    clear of the movers and the poles within reach; with OA_ESCAPE_M_S 0 it stays."""
    movers = (np.array([-3.6 - 0.8j]), np.array([1.0 + 1.5j]), np.array([4.1]), np.array([abs(1.0 + 1.5j)]))
    statics = (np.array([5.0 + 3.5j]), np.array([3.9]))  # the pole beside it, north-east
    escape = guard_command(0j, 0.5 + 0.5j, movers, statics, 0.0, 0j, P)
    assert escape != 0j and abs(escape) <= P.escape_speed_m_s + 1e-9
    from fcc.avoidance.crowd import _min_gap

    d, vo, e = movers[0], movers[1], movers[2]

    def gap(v: complex, d: np.ndarray, vo: np.ndarray, e: np.ndarray) -> float:
        return float(_min_gap(v.real, v.imag, 0.5, 0.5, d, vo, e, P.horizon_s, P.accel_m_s2))

    assert in_conflict(0j, d, vo, e, 0.5 + 0.5j, P), "stopped, it is hit"
    assert gap(0j, d, vo, e) < -1.5 and gap(escape, d, vo, e) > -0.5, "the escape keeps (nearly) out of the mover"
    assert gap(escape, statics[0], np.zeros(1, complex), statics[1]) >= 0.0, "and out of the pole"
    assert guard_command(0j, 0.5 + 0.5j, movers, statics, 0.0, 0j, replace(P, escape_speed_m_s=0.0)) == 0j


def test_a_mover_followed_is_kept_clear_of_as_if_it_turned_back() -> None:
    """Rule 22 (mixed-s100-00139): a patrol 12 m ahead going the vehicle's way turned back at the end of its beat;
    its track took 0.6 s to follow and the vehicle, closing at 7.5 m/s then, hit it. The command is also checked
    against the mover's reversed cone: straight on at 5 m/s behind a 3 m/s mover it is in conflict, and the guard
    turns it aside. A mover crossing the course, going the other way, or flying on ahead at the vehicle's own speed
    (a RUAV in the stream) is not followed; OA_FOLLOW_DEG 0 is off."""
    ahead = (np.array([12.0 + 0j]), np.array([3.0 + 0j]), np.array([3.4]), np.array([3.0]))
    none = (np.zeros(0, complex), np.zeros(0))
    v = 5.0 + 0j
    assert not in_conflict(v, ahead[0], ahead[1], ahead[2], v, P), "moving on, it is not caught up within 3 s"
    turned = guard_command(v, v, ahead, none, 0.0, 0j, P)
    assert turned != v and not in_conflict(turned, ahead[0], -ahead[1], ahead[2], v, P)
    assert guard_command(v, v, ahead, none, 0.0, 0j, replace(P, follow_cone_deg=0.0)) == v
    crossing = (ahead[0], np.array([3.0j]), ahead[2], ahead[3])  # going east across the course, ahead
    assert guard_command(v, v, crossing, none, 0.0, 0j, P) == guard_command(
        v, v, crossing, none, 0.0, 0j, replace(P, follow_cone_deg=0.0))
    behind = (np.array([-12.0 + 0j]), ahead[1], ahead[2], ahead[3])  # following us, not followed
    assert guard_command(v, v, behind, none, 0.0, 0j, P) == v
    stream = (ahead[0], np.array([4.8 + 0j]), ahead[2], np.array([4.8]))  # a RUAV ahead flying on at our speed
    assert guard_command(v, v, stream, none, 0.0, 0j, P) == v
