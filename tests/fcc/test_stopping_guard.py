"""The stopping guard (fcc/avoidance/stopping.py, docs/avoidance.md rule 12): the approach speed it leaves stops the
vehicle in the gap, only the approach is cut, and the steering behaviours pass every command through it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcc.avoidance.obstacles import KNOWN, ObstacleSet
from fcc.avoidance.steering import AvoidanceParams, SteeringAvoider
from fcc.avoidance.stopping import StoppingParams, limit_approach, reach_m, stopping_speed_m_s

P = StoppingParams(brake_accel_m_s2=1.5, reaction_s=0.7, clearance_m=1.0)
R_VEH = 0.77


def _toward(v: complex, d: complex) -> float:
    return (v * (d / abs(d)).conjugate()).real


@pytest.mark.parametrize("gap_m", [0.0, 0.5, 3.0, 12.0])
def test_the_stopping_speed_stops_within_the_gap(gap_m: float) -> None:
    v = stopping_speed_m_s(gap_m, P)
    assert v >= 0.0
    assert reach_m(v, P) == pytest.approx(gap_m, abs=1e-9)  # react, then brake: exactly the gap
    assert stopping_speed_m_s(-1.0, P) == 0.0


def test_a_far_obstacle_leaves_the_command_alone() -> None:
    d = np.array([40.0 + 0j])
    v = 5.0 + 0j
    assert limit_approach(v, d, np.array([2.0]), np.zeros(1, complex), R_VEH, P) == v


def test_only_the_approach_is_cut() -> None:
    d = np.array([6.0 + 0j])  # an obstacle 6 m north, radius 1: a gap of 6 - 1 - 0.77 - 1 m
    v = 4.0 + 3.0j  # 4 m/s toward it, 3 m/s east
    out = limit_approach(v, d, np.array([1.0]), np.zeros(1, complex), R_VEH, P)
    gap = 6.0 - 1.0 - R_VEH - P.clearance_m
    assert out.real == pytest.approx(stopping_speed_m_s(gap, P))
    assert out.imag == pytest.approx(3.0)  # the way around it is kept


def test_a_mover_is_judged_by_the_relative_velocity() -> None:
    d = np.array([8.0 + 0j])
    radii, vel = np.array([1.0]), np.array([-3.0 + 0j])  # coming at us at 3 m/s
    out = limit_approach(2.0 + 0j, d, radii, vel, R_VEH, P)
    allowed = stopping_speed_m_s(8.0 - 1.0 - R_VEH - P.clearance_m, P)
    assert _toward(out - vel[0], d[0]) == pytest.approx(allowed)
    assert out.real < 2.0  # slower than asked, perhaps backing away


def test_a_vehicle_already_too_fast_is_asked_to_brake_harder() -> None:
    d = np.array([7.0 + 0j])
    radii, vel = np.array([1.0]), np.zeros(1, complex)
    allowed = stopping_speed_m_s(7.0 - 1.0 - R_VEH - P.clearance_m, P)
    calm = limit_approach(5.0 + 0j, d, radii, vel, R_VEH, P, velocity_now=allowed + 0j)
    fast = limit_approach(5.0 + 0j, d, radii, vel, R_VEH, P, velocity_now=allowed + 2.0 + 0j)
    assert calm.real == pytest.approx(allowed)
    assert fast.real == pytest.approx(allowed - 2.0)


def _one(center: tuple[float, float], radius: float) -> ObstacleSet:
    return ObstacleSet.build(np.array([center]), np.array([radius]), np.zeros((1, 2)), KNOWN, np.zeros(1, np.int64),
                             np.array([1]), 0)  # fmt: skip


def test_the_steering_behaviours_guard_a_command_the_box_does_not_see() -> None:
    """Flying north at 5 m/s with the guidance asking east (a turn begun), an obstacle 6 m north is outside the box
    laid along the desired velocity: the guard still takes the approach down to a speed it can stop from."""
    obstacles = _one((6.0, 0.0), 1.0)
    p = AvoidanceParams()
    out = SteeringAvoider(p).update((0.0, 0.0), (5.0, 0.0), (0.0, 4.0), obstacles, 0)
    gap = 6.0 - 1.0 - p.vehicle_radius_m - p.stop_clearance_m
    allowed = stopping_speed_m_s(gap, p.stopping) - (5.0 - stopping_speed_m_s(gap, p.stopping))
    assert out.active
    assert out.velocity_ne_m_s[0] == pytest.approx(allowed)
    paper = SteeringAvoider(AvoidanceParams(paper=True)).update((0.0, 0.0), (5.0, 0.0), (0.0, 4.0), obstacles, 0)
    assert paper.velocity_ne_m_s[0] > allowed + 1.0  # the paper's variant has no guard
    assert math.isfinite(out.velocity_ne_m_s[1])
