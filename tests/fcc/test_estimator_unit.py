"""Estimator checks on constructed samples: initial attitude, rejection of garbage, the sensor failsafe."""

from __future__ import annotations

import math

import pytest

from fcc.estimation import Estimator
from fcc.estimation.attitude import quat_from_accel_mag, quat_rotate_inverse
from fcc.nav_state import euler_from_quat
from hil_bridge.contract import GpsFix, SensorSample
from hil_bridge.geo import GeoPoint, LocalFrame

G = 9.80665
FIELD_NED_GAUSS = (0.216, 0.017, 0.424)
DECL = math.atan2(FIELD_NED_GAUSS[1], FIELD_NED_GAUSS[0])


def quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def still_sample(t_us: int, q, pressure_alt_m: float = 0.0) -> SensorSample:
    f = quat_rotate_inverse(q, (0.0, 0.0, -G))
    m = quat_rotate_inverse(q, FIELD_NED_GAUSS)
    return SensorSample(t_us, f, (0.0, 0.0, 0.0), m, 1013.25, pressure_alt_m, 15.0)


@pytest.mark.parametrize("angles_deg", [(0, 0, 0), (10, -5, 90), (-20, 15, -135), (3, 4, 179)])
def test_initial_attitude_from_gravity_and_field(angles_deg: tuple[float, float, float]) -> None:
    roll, pitch, yaw = (math.radians(a) for a in angles_deg)
    q = quat(roll, pitch, yaw)
    s = still_sample(0, q)
    est = euler_from_quat(quat_from_accel_mag(s.accel_frd_m_s2, s.mag_frd_gauss, DECL))
    assert est == pytest.approx((roll, pitch, yaw), abs=1e-9)


def test_still_vehicle_converges_and_holds_position() -> None:
    est = Estimator()
    q = quat(0.0, 0.0, math.radians(30))
    frame = LocalFrame(GeoPoint(47.4, 8.5, 500.0))
    for k in range(1, 1501):  # 6 s at 250 Hz, GPS at 10 Hz
        t = k * 4000
        nav = est.on_sensor(still_sample(t, q, pressure_alt_m=12.0))
        if k % 25 == 0:
            here = frame.to_geodetic(0.0, 0.0, 0.0)
            est.on_gps(GpsFix(t, here.lat_deg, here.lon_deg, here.alt_msl_m, (0.0, 0.0, 0.0)))
    assert nav is not None and est.converged
    assert nav.position_ned_m == pytest.approx((0.0, 0.0, 0.0), abs=1e-3)
    assert nav.yaw_rad == pytest.approx(math.radians(30), abs=1e-3) and nav.on_ground


def test_garbage_samples_are_rejected_and_trip_the_failsafe() -> None:
    est = Estimator()
    q = quat(0, 0, 0)
    for k in range(1, 100):
        est.on_sensor(still_sample(k * 4000, q))
    good_q = est.attitude.q
    bad = [
        SensorSample(400_000 + i * 4000, (math.nan, 0, -G), (0, 0, 0), (0.2, 0, 0.4), 1013.0, 0.0, 15.0)
        for i in range(10)
    ] + [
        SensorSample(500_000 + i * 4000, (0, 0, -G), (1e6, 0, 0), (0.2, 0, 0.4), 1013.0, 0.0, 15.0)
        for i in range(10)
    ] + [
        SensorSample(600_000 + i * 4000, (0, 0, -G), (0, 0, 0), (0.2, 0, 0.4), 5.0, 0.0, 15.0)  # 5 hPa: absurd
        for i in range(10)
    ]
    for s in bad:
        assert est.on_sensor(s) is None
    assert est.counters.imu_rejected == 30 and est.imu_failed
    assert est.attitude.q == good_q, "nothing of the garbage reached the filter"


def test_time_going_backwards_is_refused() -> None:
    est = Estimator()
    q = quat(0, 0, 0)
    assert est.on_sensor(still_sample(8000, q)) is not None
    assert est.on_sensor(still_sample(4000, q)) is None and est.counters.time_rejected == 1


def test_bad_gps_fixes_are_refused() -> None:
    est = Estimator()
    est.on_sensor(still_sample(4000, quat(0, 0, 0)))
    assert not est.on_gps(GpsFix(4000, math.nan, 8.5, 500.0, (0, 0, 0)))
    assert not est.on_gps(GpsFix(4000, 47.4, 8.5, 500.0, (0, 0, 0), fix_type=1))
    assert not est.on_gps(GpsFix(4000, 95.0, 8.5, 500.0, (0, 0, 0)))
    assert est.on_gps(GpsFix(8000, 47.4, 8.5, 500.0, (0, 0, 0)))
    assert not est.on_gps(GpsFix(12000, 47.5, 8.5, 500.0, (0, 0, 0))), "an 11 km jump is gated out"
    assert est.counters.gps_rejected == 4
