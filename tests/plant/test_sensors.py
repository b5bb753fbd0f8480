"""The sensor models: IMU at rest, quantization and range, barometer (ISA), magnetometer rotation, GPS rate, latency
and error process, determinism by seed."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hil_bridge.contract import FIELDS_ALL, GpsFix, SensorSample
from hil_bridge.geo import GeoPoint, LocalFrame
from plant.dynamics.state import RotorcraftState
from plant.sensors import (
    STANDARD_GRAVITY_M_S2,
    BaroParams,
    GpsParams,
    ImuParams,
    SensorParams,
    SensorSuite,
    isa_altitude_m,
    isa_pressure_pa,
    ned_to_body,
)

G = STANDARD_GRAVITY_M_S2
DT_USEC = 4000  # 250 Hz
FRAME = LocalFrame(GeoPoint(47.397742, 8.545594, 488.0))
SEA_LEVEL = LocalFrame(GeoPoint(47.397742, 8.545594, 0.0))
AT_REST = (0.0, 0.0, -G)


def yaw_q(yaw_rad: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2))


def suite(seed: int = 1, params: SensorParams | None = None, frame: LocalFrame = FRAME) -> SensorSuite:
    return SensorSuite(params or SensorParams(), frame, np.random.default_rng(seed))


def imu_run(s: SensorSuite, state: RotorcraftState, n: int, force=AT_REST, t0_usec: int = 0) -> list[SensorSample]:
    return [s.imu_sample(t0_usec + k * DT_USEC, state, force) for k in range(1, n + 1)]


# --- IMU -------------------------------------------------------------------------------------------------------


def test_imu_at_rest_reads_minus_g_and_zero_rates_within_bias_and_noise() -> None:
    s = suite(7)
    n = 400
    samples = imu_run(s, RotorcraftState(), n)
    accel = np.array([x.accel_frd_m_s2 for x in samples])
    gyro = np.array([x.gyro_frd_rad_s for x in samples])
    imu = ImuParams()
    sigma_a = imu.accel_noise_density_m_s2_rthz * math.sqrt(250.0)
    sigma_g = imu.gyro_noise_density_rad_s_rthz * math.sqrt(250.0)
    bias_a = np.abs(s.accel_bias_frd_m_s2)
    bias_g = np.abs(s.gyro_bias_frd_rad_s)
    tol_a = bias_a + 3 * sigma_a / math.sqrt(n) + imu.accel_quantization_m_s2
    tol_g = bias_g + 3 * sigma_g / math.sqrt(n) + imu.gyro_quantization_rad_s
    assert np.all(np.abs(accel.mean(axis=0) - AT_REST) <= tol_a)
    assert np.all(np.abs(gyro.mean(axis=0)) <= tol_g)
    # the bias itself is what the mean shows, once the noise is averaged out
    assert np.all(np.abs(accel.mean(axis=0) - AT_REST - s.accel_bias_frd_m_s2) <= 4 * sigma_a / math.sqrt(n) + 0.01)
    # the white noise has its specified per-sample sigma at 250 Hz
    assert accel.std(axis=0) == pytest.approx([sigma_a] * 3, rel=0.2)
    assert gyro.std(axis=0) == pytest.approx([sigma_g] * 3, rel=0.2)


def test_noiseless_imu_is_the_truth_and_every_field_is_updated() -> None:
    s = suite(params=SensorParams.noiseless())
    state = RotorcraftState(body_rates_frd_rad_s=(0.1, -0.2, 0.3))
    x = s.imu_sample(DT_USEC, state, (0.5, -0.25, -9.0))
    assert x.accel_frd_m_s2 == (0.5, -0.25, -9.0)
    assert x.gyro_frd_rad_s == pytest.approx((0.1, -0.2, 0.3), abs=1e-15)
    assert x.fields_updated == FIELDS_ALL and not x.reset and x.time_usec == DT_USEC
    assert SensorSample.from_message(x.to_message()).accel_frd_m_s2 == pytest.approx(x.accel_frd_m_s2, abs=1e-5)


def test_imu_quantizes_and_saturates() -> None:
    noiseless = SensorParams.noiseless()
    imu = replace(noiseless.imu, accel_quantization_m_s2=0.0024, gyro_quantization_rad_s=0.00013)
    s = suite(params=replace(noiseless, imu=imu))
    x = s.imu_sample(DT_USEC, RotorcraftState(body_rates_frd_rad_s=(0.123456, 100.0, -100.0)), (0.00361, 0.0, -G))
    assert x.accel_frd_m_s2[0] == pytest.approx(0.0048)  # 0.00361 / 0.0024 = 1.5 -> 2 steps
    for value, step in ((x.accel_frd_m_s2[2], 0.0024), (x.gyro_frd_rad_s[0], 0.00013)):
        assert value / step == pytest.approx(round(value / step), abs=1e-9)
    limit = ImuParams().gyro_range_rad_s
    assert x.gyro_frd_rad_s[1] == pytest.approx(limit, abs=0.00013) and x.gyro_frd_rad_s[2] < -limit + 0.00013


def test_imu_bias_drifts_slowly() -> None:
    s = suite(3)
    b0 = np.array(s.gyro_bias_frd_rad_s)
    imu_run(s, RotorcraftState(), 2500)  # 10 s
    drift = np.array(s.gyro_bias_frd_rad_s) - b0
    # random walk density 3.9e-5 rad/s^2/sqrt(Hz): about 1.2e-4 rad/s in 10 s
    assert np.all(np.abs(drift) < 6e-4) and np.any(drift != 0.0)


# --- barometer -------------------------------------------------------------------------------------------------


def test_baro_isa_at_sea_level_and_its_gradient() -> None:
    s = suite(params=SensorParams.noiseless(), frame=SEA_LEVEL)
    x0 = s.imu_sample(DT_USEC, RotorcraftState(position_ned_m=(0.0, 0.0, 0.0)), AT_REST)
    x1 = s.imu_sample(2 * DT_USEC, RotorcraftState(position_ned_m=(0.0, 0.0, -1.0)), AT_REST)
    assert x0.abs_pressure_hpa == pytest.approx(1013.25, abs=1e-9)
    assert (x0.abs_pressure_hpa - x1.abs_pressure_hpa) * 100.0 == pytest.approx(12.0, abs=0.1)  # rho g = 12.01 Pa/m
    assert x0.pressure_alt_m == pytest.approx(0.0, abs=1e-6) and x1.pressure_alt_m == pytest.approx(1.0, abs=1e-6)
    assert x0.temperature_degc == pytest.approx(15.0)


def test_baro_uses_altitude_msl_from_home_and_down() -> None:
    s = suite(params=SensorParams.noiseless())
    x = s.imu_sample(DT_USEC, RotorcraftState(position_ned_m=(5.0, 5.0, -12.0)), AT_REST)
    assert x.pressure_alt_m == pytest.approx(500.0, abs=1e-6)
    assert x.abs_pressure_hpa * 100.0 == pytest.approx(isa_pressure_pa(500.0))
    assert x.temperature_degc == pytest.approx(15.0 - 6.5 * 0.5)


def test_isa_helpers_invert_each_other() -> None:
    for h in (-100.0, 0.0, 488.0, 3000.0):
        assert isa_altitude_m(isa_pressure_pa(h)) == pytest.approx(h, abs=1e-6)
    assert isa_pressure_pa(1000.0) == pytest.approx(89_874.6, abs=1.0)  # ISA table
    assert isa_pressure_pa(0.0, BaroParams(sea_level_pressure_pa=100_000.0)) == 100_000.0


def test_baro_noise_is_about_one_pascal() -> None:
    s = suite(5)
    p = np.array([x.abs_pressure_hpa for x in imu_run(s, RotorcraftState(), 1000)]) * 100.0
    assert p.std() == pytest.approx(BaroParams().pressure_noise_sigma_pa, rel=0.15)


# --- magnetometer ----------------------------------------------------------------------------------------------


def test_mag_level_north_reads_the_ned_field() -> None:
    s = suite(params=SensorParams.noiseless())
    x = s.imu_sample(DT_USEC, RotorcraftState(), AT_REST)
    assert x.mag_frd_gauss == pytest.approx((0.216, 0.017, 0.424))


def test_mag_rotates_with_yaw() -> None:
    s = suite(params=SensorParams.noiseless())
    # nose east (yaw 90 deg right): body x = east, body y = south; north shows on -y, east on +x
    east = s.imu_sample(DT_USEC, RotorcraftState(attitude_q=yaw_q(math.pi / 2)), AT_REST)
    assert east.mag_frd_gauss == pytest.approx((0.017, -0.216, 0.424))
    west = s.imu_sample(2 * DT_USEC, RotorcraftState(attitude_q=yaw_q(-math.pi / 2)), AT_REST)
    assert west.mag_frd_gauss == pytest.approx((-0.017, 0.216, 0.424))
    heading = math.atan2(-east.mag_frd_gauss[1], east.mag_frd_gauss[0])  # level compass: heading of the field
    assert math.degrees(heading) == pytest.approx(90.0 - math.degrees(math.atan2(0.017, 0.216)))


def test_ned_to_body_with_roll() -> None:
    half = math.radians(90.0) / 2
    roll_right = (math.cos(half), math.sin(half), 0.0, 0.0)  # right wing down: body y points down
    assert ned_to_body(roll_right, (0.0, 0.0, 1.0)) == pytest.approx((0.0, 1.0, 0.0), abs=1e-12)
    assert ned_to_body(roll_right, (0.0, 1.0, 0.0)) == pytest.approx((0.0, 0.0, -1.0), abs=1e-12)


# --- GPS -------------------------------------------------------------------------------------------------------


def gps_run(s: SensorSuite, state_at, duration_s: float) -> list[GpsFix]:
    fixes = []
    for k in range(round(duration_s * 1e6 / DT_USEC) + 1):
        t = k * DT_USEC
        fix = s.gps_fix(t, state_at(t * 1e-6))
        if fix is not None:
            fixes.append(fix)
    return fixes


def test_gps_runs_at_10_hz() -> None:
    fixes = gps_run(suite(), lambda t: RotorcraftState(), 2.0)
    times = [f.time_usec for f in fixes]
    assert len(fixes) == 21 and times[0] == 0
    assert set(np.diff(times).tolist()) == {100_000}
    f = fixes[-1]
    assert f.fix_type == 3 and f.satellites_visible == 12 and f.eph_m == GpsParams().reported_eph_m


def test_gps_shows_a_position_step_latency_later() -> None:
    s = suite(params=SensorParams.noiseless())

    def state_at(t: float) -> RotorcraftState:
        return RotorcraftState(position_ned_m=(0.0, 10.0 if t >= 0.52 else 0.0, -5.0))

    fixes = gps_run(s, state_at, 1.0)
    east = {f.time_usec: FRAME.to_ned(GeoPoint(f.lat_deg, f.lon_deg, f.alt_msl_m))[1] for f in fixes}
    # the fix at 0.6 s describes 0.5 s (before the step), the one at 0.7 s describes 0.6 s (after it)
    assert east[600_000] == pytest.approx(0.0, abs=1e-6)
    assert east[700_000] == pytest.approx(10.0, abs=1e-6)
    alt = FRAME.to_ned(GeoPoint(fixes[-1].lat_deg, fixes[-1].lon_deg, fixes[-1].alt_msl_m))[2]
    assert alt == pytest.approx(-5.0, abs=1e-6) and fixes[-1].alt_msl_m == pytest.approx(493.0)


def test_gps_latency_on_a_ramp_is_exact() -> None:
    s = suite(params=SensorParams.noiseless())
    v = 5.0
    fixes = gps_run(s, lambda t: RotorcraftState(position_ned_m=(v * t, 0.0, 0.0), velocity_ned_m_s=(v, 0, 0)), 1.0)
    for f in fixes[2:]:
        north = FRAME.to_ned(GeoPoint(f.lat_deg, f.lon_deg, f.alt_msl_m))[0]
        assert north == pytest.approx(v * (f.time_usec * 1e-6 - 0.1), abs=1e-6)
        assert f.velocity_ned_m_s == pytest.approx((v, 0.0, 0.0))


def test_gps_error_is_slowly_varying_with_its_sigma() -> None:
    s = suite(11)
    fixes = gps_run(s, lambda t: RotorcraftState(), 300.0)
    ne = np.array([FRAME.to_ned(GeoPoint(f.lat_deg, f.lon_deg, f.alt_msl_m))[:2] for f in fixes])
    step = np.diff(ne, axis=0)
    # consecutive fixes differ by far less than the error's sigma: the error wanders, it does not jump
    assert np.abs(step).std() < 0.15 * GpsParams().horizontal_sigma_m
    assert 0.05 < np.abs(ne).max() < 5 * GpsParams().horizontal_sigma_m


# --- determinism -----------------------------------------------------------------------------------------------


def record(seed: int) -> tuple[list[SensorSample], list[GpsFix]]:
    s = suite(seed)
    state = RotorcraftState(position_ned_m=(1.0, 2.0, -10.0), body_rates_frd_rad_s=(0.1, 0.0, 0.0))
    imu, gps = [], []
    for k in range(1, 300):
        imu.append(s.imu_sample(k * DT_USEC, state, AT_REST))
        fix = s.gps_fix(k * DT_USEC, state)
        if fix is not None:
            gps.append(fix)
    return imu, gps


def test_same_seed_same_samples_different_seed_different_samples() -> None:
    a, b, c = record(42), record(42), record(43)
    assert a == b
    assert a[0] != c[0] and a[1] != c[1]


def test_randomness_only_from_the_generator_passed_in() -> None:
    np.random.seed(0)
    before = np.random.get_state()[1].copy()
    record(1)
    assert np.array_equal(np.random.get_state()[1], before)
