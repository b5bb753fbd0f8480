"""The steering behaviours beyond the paper (docs/avoidance.md, "What the steering behaviours add"), against the
`paper` variant: selection by OA_ALGO, the right-of-way rule, and a dense swap flown by tools/bench_swap.py."""

from __future__ import annotations

import importlib.util
import math
import sys
from dataclasses import replace
from pathlib import Path

from fcc.avoidance import (
    ALGORITHMS,
    LEFT,
    RIGHT,
    TRAFFIC,
    AvoidanceParams,
    ObstacleSet,
    SteeringAvoider,
    detect,
    make_avoider,
    path_clear,
)
from fcc.fcc_params import avoider_params, make_registry

ROOT = Path(__file__).resolve().parents[2]
STEERING = AvoidanceParams()
PAPER = replace(STEERING, paper=True)


def bench_swap():  # noqa: ANN201 - the tools/ script as a module
    spec = importlib.util.spec_from_file_location("bench_swap", ROOT / "tools" / "bench_swap.py")
    mod = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules.setdefault("bench_swap", mod)  # dataclasses look their module up there
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def test_oa_algo_paper_selects_the_steering_behaviours_without_the_deviations() -> None:
    r = make_registry()
    assert avoider_params(r).paper is False  # the default, `steering` (docs/sweep.md: it beat `paper` on the sweep)
    r.set("OA_ALGO", ALGORITHMS["steering"])
    assert avoider_params(r).paper is False
    r.set("OA_ALGO", ALGORITHMS["paper"])
    got = avoider_params(r)
    assert isinstance(got, AvoidanceParams) and got.paper is True
    assert isinstance(make_avoider(got), SteeringAvoider)


def test_a_crossing_mover_nearly_ahead_is_passed_right_by_the_rule_of_the_road() -> None:
    # a RUAV crossing from the right at 90 deg, its relative path passing a little right of us (C_y > 0): the
    # paper's natural side is LEFT (head-on only gets the rule); the right-of-way rule passes it RIGHT
    other = ObstacleSet.build([(20.0, 20.6)], [0.775], [(0.0, -5.0)], TRAFFIC, 0, [2], 0)
    paper = detect((0.0, 0.0), (5.0, 0.0), other, PAPER)
    steering = detect((0.0, 0.0), (5.0, 0.0), other, STEERING)
    assert paper is not None and steering is not None
    assert 0.0 < paper.c_y_m < STEERING.right_of_way_fraction * paper.e_br_m
    assert paper.side == LEFT and steering.side == RIGHT


def test_eight_ruav_swap_all_home_with_the_margin_and_shorter_paths_than_the_paper() -> None:
    swap = bench_swap().swap
    steering = swap(8, 40.0, "steering")
    paper = swap(8, 40.0, "paper")
    assert steering.home == 8 and steering.min_clearance_m >= 1.0, steering
    assert steering.path_ratio_mean <= 1.2 and steering.path_ratio_worst <= 1.5, steering
    assert steering.path_ratio_mean < paper.path_ratio_mean - 0.1, (steering, paper)
    assert not math.isnan(steering.last_home_s)


# --- the boxes along the desired velocity, out to the goal, and the turn predicted (rules 8-10) -----------------

def _static(*circles: tuple[float, float, float]) -> ObstacleSet:
    return ObstacleSet.build([c[:2] for c in circles], [c[2] for c in circles])


def test_an_obstacle_ahead_of_a_turning_vehicle_but_off_its_desired_course_is_not_avoided() -> None:
    # flying north at 5 m/s, the guidance now wants east (a corner): a circle 25 m north is in the paper's box
    # (along the velocity), not on the way the vehicle is turning to, and too far for the turn to carry it there
    field = _static((25.0, 0.0, 2.0))
    paper = SteeringAvoider(PAPER).update((0.0, 0.0), (5.0, 0.0), (0.0, 5.0), field, 0)
    steering = SteeringAvoider(STEERING).update((0.0, 0.0), (5.0, 0.0), (0.0, 5.0), field, 0)
    assert paper.active and not steering.active
    assert steering.velocity_ne_m_s == (0.0, 5.0)  # the guidance's command, unchanged


def test_an_obstacle_beyond_the_goal_is_no_threat_to_the_leg() -> None:
    field = _static((20.0, 0.0, 2.0))  # on the line, 20 m ahead; the waypoint 12 m ahead (x_ip at 15.6 m)
    near_goal = SteeringAvoider(STEERING).update((0.0, 0.0), (5.0, 0.0), (5.0, 0.0), field, 0, goal_ne_m=(12.0, 0.0))
    far_goal = SteeringAvoider(STEERING).update((0.0, 0.0), (5.0, 0.0), (5.0, 0.0), field, 0, goal_ne_m=(40.0, 0.0))
    paper = SteeringAvoider(PAPER).update((0.0, 0.0), (5.0, 0.0), (5.0, 0.0), field, 0, goal_ne_m=(12.0, 0.0))
    assert not near_goal.active
    assert far_goal.active and paper.active


def test_the_turn_onto_the_desired_velocity_is_checked_for_what_the_momentum_runs_into() -> None:
    # 5 m/s north, the guidance reverses to south: at 3 m/s^2 the vehicle runs on about 4 m north first; a circle
    # whose E_br reaches 3 m ahead is hit by that, not by the desired course (behind it), and must be avoided
    field = _static((5.5, 0.0, 1.0))  # E_br 4.375: from 1.1 m ahead
    out = SteeringAvoider(STEERING).update((0.0, 0.0), (5.0, 0.0), (-5.0, 0.0), field, 0)
    assert out.active and out.obstacle_index == 0
    slow = SteeringAvoider(STEERING).update((0.0, 0.0), (0.5, 0.0), (-5.0, 0.0), field, 0)
    assert not slow.active  # slowly: the turn stays short of it


def test_a_side_held_through_a_pair_of_static_obstacles_does_not_flip() -> None:
    # passing left of the lower of two circles whose gap is narrower than the box: the desired course (back to
    # the leg) then points at the upper one; its left way is blocked by the first, so the held side goes around
    # both (the group), where the paper's side check flipped to the right of the upper one
    pair = _static((30.0, -1.0, 1.5), (30.0, 4.0, 1.5))
    a = SteeringAvoider(STEERING)
    first = a.update((3.6, 0.0), (4.6, 0.0), (5.0, 0.0), pair, 1_540_000, goal_ne_m=(80.0, 0.0))
    assert first.active and first.side == LEFT
    later = a.update((8.1, -1.6), (4.25, -2.64), (4.89, 1.04), pair, 2_580_000, goal_ne_m=(80.0, 0.0))
    assert later.active and later.side == LEFT
    assert later.velocity_ne_m_s[1] < 0.0  # still heading out to the left


# --- rule 13: the other RUAVs do not take the right of way away ---------------------------------------------------

def _four_way() -> ObstacleSet:
    # scenarios/four_swap.toml as RUAV 2 saw it 9 m into its leg (flying west at 4.4 m/s, 21 m from the crossing):
    # one RUAV comes head-on from 41 m, two cross from either side, all four reach the crossing together
    return ObstacleSet.build([(-21.08, -29.73), (21.47, -30.19), (0.56, -50.80)], [0.775] * 3,
                             [(4.357, 0.066), (-4.424, 0.074), (-0.044, 4.435)], TRAFFIC, 0, [1, 3, 4], 0)  # fmt: skip


def test_a_four_way_meeting_keeps_the_right_of_way_instead_of_turning_left() -> None:
    # the way around the first threat on the right meets a third RUAV: the side check against all obstacles
    # (as for a static one) flips to the LEFT, against the rule the others follow; the others turn right too, so
    # only static obstacles may take the right of way away
    out = SteeringAvoider(STEERING).update((0.19, -9.36), (0.05, -4.39), (0.01, -4.0), _four_way(), 52_000,
                                           max_speed_m_s=4.0, goal_ne_m=(0.38, -60.07))  # fmt: skip
    assert out.active and not out.braking and out.side == RIGHT
    vn, ve = out.velocity_ne_m_s
    assert vn > 0.0 > ve  # veering right (north of west), not stopping
    assert abs(math.degrees(math.atan2(vn, -ve))) < 60.0  # and not turning away from the crossing
    # and slower, so the others' turns (and this helicopter's) have the time to take effect
    assert math.hypot(vn, ve) <= STEERING.crowd_speed_fraction * 4.0 + 1e-9
    first_only = _four_way().select([True, False, False])
    alone = SteeringAvoider(STEERING).update((0.19, -9.36), (0.05, -4.39), (0.01, -4.0), first_only, 52_000,
                                             max_speed_m_s=4.0, goal_ne_m=(0.38, -60.07))  # fmt: skip
    assert alone.active and alone.side == RIGHT and math.hypot(*alone.velocity_ne_m_s) > 3.0  # one RUAV: no slowing


def test_a_static_obstacle_on_the_right_way_is_still_gone_around() -> None:
    # a head-on RUAV with a pole just right of the way around it: the other RUAVs may not take the right of way
    # away, but the pole does not move aside, so the way flown goes around both (the group, rule 2), clear of it
    pole = ObstacleSet.build([(-3.5, 15.0)], [1.0], None, 1, 0, [7], 0)
    both = ObstacleSet.build([(0.0, 30.0), (-3.5, 15.0)], [0.775, 1.0], [(0.0, -4.0), (0.0, 0.0)],
                             [TRAFFIC, 1], 0, [2, 7], 0)  # fmt: skip
    out = SteeringAvoider(STEERING).update((0.0, 0.0), (0.0, 4.0), (0.0, 4.0), both, 0, goal_ne_m=(0.0, 60.0))
    assert out.active and out.obstacle_index == 0 and out.side == RIGHT and out.target_ne_m is not None
    assert path_clear((0.0, 0.0), out.target_ne_m, 4.0, pole, STEERING)
