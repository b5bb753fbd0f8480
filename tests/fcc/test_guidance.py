from __future__ import annotations

import math

import pytest

from fcc.guidance import GuidanceParams, future_position, leg_guidance, wrap_pi

FREE = GuidanceParams(stop_at_end=False)


def test_future_position_eq12() -> None:
    assert future_position((1.0, 2.0), (3.0, -4.0), 0.5) == (2.5, 0.0)


def test_inside_the_tube_flies_at_the_leg_end() -> None:
    out = leg_guidance((0.0, 0.0), (100.0, 0.0), (20.0, 1.0), (5.0, 0.0), 0.0, 5.0, 5.0, FREE)
    assert out.target_ne_m == (100.0, 0.0) and out.cross_track_m == pytest.approx(1.0)
    assert out.along_track_m == pytest.approx(20.0)
    assert out.velocity_ne_m_s[0] == pytest.approx(5.0, abs=0.01)


def test_outside_the_tube_returns_to_the_leg_ahead() -> None:
    # 10 m right (east) of a northbound leg, flying north at 5 m/s: W_p is on the leg T*|V| ahead of the projection
    out = leg_guidance((0.0, 0.0), (100.0, 0.0), (20.0, 10.0), (5.0, 0.0), 0.0, 5.0, 5.0, FREE)
    assert out.cross_track_m == pytest.approx(10.0)
    assert out.target_ne_m == pytest.approx((20.0 + 7.5, 0.0))
    assert out.velocity_ne_m_s[1] < 0.0, "the command steers back west, onto the leg"
    assert out.yaw_rad == pytest.approx(math.atan2(-10.0, 7.5))


def test_desired_speeds_eq16_17_in_the_body_frame() -> None:
    # heading east while the target is north: all the speed is sideways (v_d = v_max sin(-90 deg) = left)
    out = leg_guidance((0.0, 0.0), (100.0, 0.0), (0.0, 0.0), (0.0, 0.0), math.pi / 2, 5.0, 2.0, FREE)
    vn, ve = out.velocity_ne_m_s
    assert vn == pytest.approx(2.0) and ve == pytest.approx(0.0, abs=1e-9), "v_max, not u_max, sideways"


def test_past_the_end_heads_for_w_t_and_slows_to_stop() -> None:
    stop = GuidanceParams(decel_m_s2=1.0, brake_lag_s=0.0)
    out = leg_guidance((0.0, 0.0), (100.0, 0.0), (98.0, 5.0), (5.0, 0.0), 0.0, 5.0, 5.0, stop)
    assert out.target_ne_m == (100.0, 0.0)
    assert math.hypot(*out.velocity_ne_m_s) == pytest.approx(math.sqrt(2 * 1.0 * math.hypot(2, 5)), rel=1e-6)


@pytest.mark.parametrize("speed_m_s", [0.0, 2.0, 4.0])
def test_the_braking_takes_the_velocity_loops_lag_off_the_distance_left(speed_m_s: float) -> None:
    """sqrt(v_end^2 + 2 a (d - lag v)): the velocity loop follows a braking command about 0.7 s late, so the
    distance flown meanwhile is taken off (without it the vehicle crossed a landing point at 2 m/s)."""
    stop = GuidanceParams(decel_m_s2=1.0, brake_lag_s=0.7, end_speed_m_s=0.5)
    out = leg_guidance((0.0, 0.0), (100.0, 0.0), (92.0, 0.0), (speed_m_s, 0.0), 0.0, 5.0, 5.0, stop)
    assert out.velocity_ne_m_s[0] == pytest.approx(math.sqrt(0.25 + 2.0 * (8.0 - 0.7 * speed_m_s)), rel=1e-9)
    near = leg_guidance((0.0, 0.0), (100.0, 0.0), (99.0, 0.0), (4.0, 0.0), 0.0, 5.0, 5.0, stop)
    assert near.velocity_ne_m_s[0] == pytest.approx(0.5), "within the lag: the end speed, never below it"


def test_zero_length_leg_and_wrap() -> None:
    out = leg_guidance((5.0, 5.0), (5.0, 5.0), (0.0, 0.0), (0.0, 0.0), 0.0, 3.0, 3.0, FREE)
    assert out.target_ne_m == (5.0, 5.0) and out.yaw_rad == pytest.approx(math.pi / 4)
    assert wrap_pi(3 * math.pi) == pytest.approx(-math.pi) and wrap_pi(0.5) == 0.5
