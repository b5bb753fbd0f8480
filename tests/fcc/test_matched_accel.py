"""The accelerometer's acceleration over the GPS's delayed fix intervals (fcc.estimation.matched_accel)."""

from __future__ import annotations

import pytest

from fcc.estimation.matched_accel import MatchedAcceleration

IMU_DT_USEC = 4_000  # 250 Hz


def feed(m: MatchedAcceleration, start_usec: int, end_usec: int, accel: tuple[float, float, float]) -> None:
    for t in range(start_usec + IMU_DT_USEC, end_usec + 1, IMU_DT_USEC):
        m.add(t, accel, IMU_DT_USEC * 1e-6)


def test_the_mean_over_an_interval_is_what_was_measured_in_it_not_before_or_after() -> None:
    m = MatchedAcceleration()
    feed(m, 0, 200_000, (0.0, 0.0, 0.0))
    feed(m, 200_000, 300_000, (2.0, -1.0, 0.5))  # a turn begins at 0.2 s
    feed(m, 300_000, 500_000, (0.0, 0.0, 0.0))
    assert m.on_fix_interval(200_000, 300_000, 1.0, (9.0, 9.0, 9.0))  # alpha 1: the mean itself
    assert m.matched
    assert m.filtered_ned_m_s2 == pytest.approx((2.0, -1.0, 0.5))
    assert m.on_fix_interval(300_000, 400_000, 1.0, (9.0, 9.0, 9.0))
    assert m.filtered_ned_m_s2 == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    # between samples the integral is interpolated: half of the interval in the turn
    assert m.on_fix_interval(150_000, 250_000, 1.0, (9.0, 9.0, 9.0))
    assert m.filtered_ned_m_s2 == pytest.approx((1.0, -0.5, 0.25))


def test_the_low_pass_is_the_gps_accelerations_own() -> None:
    m = MatchedAcceleration()
    feed(m, 0, 400_000, (1.0, 0.0, 0.0))
    alpha = 0.1 / (0.3 + 0.1)
    expected = 0.0
    for k in range(3):
        assert m.on_fix_interval(k * 100_000, (k + 1) * 100_000, alpha, (0.0, 0.0, 0.0))
        expected += alpha * (1.0 - expected)
        assert m.filtered_ned_m_s2[0] == pytest.approx(expected)


def test_an_interval_the_history_does_not_cover_starts_both_sides_level() -> None:
    m = MatchedAcceleration(horizon_s=0.5)
    feed(m, 0, 2_000_000, (1.0, 2.0, 3.0))
    gps = (0.4, 0.5, 0.6)
    assert not m.on_fix_interval(100_000, 200_000, 0.25, gps), "older than the horizon"
    assert not m.matched and m.filtered_ned_m_s2 == gps
    assert not m.on_fix_interval(1_950_000, 2_050_000, 0.25, gps), "not yet measured"
    m.clear()
    assert not m.on_fix_interval(1_900_000, 1_950_000, 0.25, gps), "cleared (a gap, a reset)"
    assert m.filtered_ned_m_s2 == gps
    feed(m, 2_000_000, 2_200_000, (1.0, 2.0, 3.0))
    assert not m.on_fix_interval(2_100_000, 2_100_000, 0.25, gps), "an empty interval"
    assert m.on_fix_interval(2_100_000, 2_200_000, 1.0, gps) and m.filtered_ned_m_s2 == pytest.approx((1, 2, 3))
