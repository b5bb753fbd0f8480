"""The compiled IMU sample (plant/sensors_kernel.py) against the pure-Python code it replaced, bit for bit.

`ReferenceSuite.imu_sample` is commit 001dad4's `SensorSuite.imu_sample` verbatim (with its helpers): the same
generator stream, drawn in the same blocks, must give the same floats.
"""

from __future__ import annotations

import math
import struct
from dataclasses import fields

import numpy as np
import pytest

from hil_bridge.contract import FIELDS_ALL, SensorSample
from hil_bridge.geo import GeoPoint, LocalFrame
from plant.dynamics.state import CALM, RotorcraftState, Vec3
from plant.dynamics.trim import quat_from_euler
from plant.sensors import _BLOCK_SAMPLES, _IMU_DRAWS, _TEMP_DRAWS, SensorParams, SensorSuite, ned_to_body

FRAME = LocalFrame(GeoPoint(47.397742, 8.545594, 488.0))
_R_AIR = 287.053


def _quantize(x: float, step: float, limit: float) -> float:
    if x > limit:
        x = limit
    elif x < -limit:
        x = -limit
    return round(x / step) * step if step > 0.0 else x


class ReferenceSuite(SensorSuite):
    """The suite with 001dad4's pure-Python imu_sample and its state (drift lists, coefficient tuple)."""

    def __init__(self, params: SensorParams, frame: LocalFrame, rng: np.random.Generator) -> None:
        self._coef = (0.0, 0.0, 1.0, 0.0, 1.0, 0.0)
        super().__init__(params, frame, rng)
        self._accel_drift = [0.0, 0.0, 0.0]
        self._gyro_drift = [0.0, 0.0, 0.0]
        self._buf: list[float] = []  # type: ignore[assignment]
        baro, mag = params.baro, params.mag
        self._home_alt_m = frame.home.alt_msl_m
        self._p0 = baro.sea_level_pressure_pa
        self._kh = baro.isa_coefficient_per_m
        self._exp = baro.isa_exponent
        self._inv_exp = 1.0 / baro.isa_exponent
        self._field = mag.field_ned_gauss

    def _set_dt(self, dt_usec: int) -> None:
        super()._set_dt(dt_usec)
        self._coef = tuple(self._c[0:6].tolist())  # the floats 001dad4 computed, in its order

    def imu_sample(
        self, time_usec: int, state: RotorcraftState, specific_force_frd_m_s2: Vec3, wind_ned_m_s: Vec3 = CALM
    ) -> SensorSample:
        last = self._last_imu_usec
        if last is not None and time_usec > last:
            dt_usec = time_usec - last
            if dt_usec != self._dt_usec:
                self._set_dt(dt_usec)
        self._last_imu_usec = time_usec

        i = self._i
        if i + _IMU_DRAWS + _TEMP_DRAWS > len(self._buf):
            self._buf = self._imu_rng.standard_normal(_BLOCK_SAMPLES * (_IMU_DRAWS + _TEMP_DRAWS)).tolist()
            i = 0
        n = self._buf[i : i + _IMU_DRAWS + _TEMP_DRAWS]
        self._i = i + _IMU_DRAWS + _TEMP_DRAWS

        sa, sg, pa, da, pg, dg = self._coef
        imu = self.params.imu
        ad, gd = self._accel_drift, self._gyro_drift
        ad[0] = pa * ad[0] + da * n[6]
        ad[1] = pa * ad[1] + da * n[7]
        ad[2] = pa * ad[2] + da * n[8]
        gd[0] = pg * gd[0] + dg * n[9]
        gd[1] = pg * gd[1] + dg * n[10]
        gd[2] = pg * gd[2] + dg * n[11]
        at, gt = self._accel_turn_on, self._gyro_turn_on
        fx, fy, fz = specific_force_frd_m_s2
        wx, wy, wz = state.body_rates_frd_rad_s
        qa, la = imu.accel_quantization_m_s2, imu.accel_range_m_s2
        qg, lg = imu.gyro_quantization_rad_s, imu.gyro_range_rad_s
        accel = (
            _quantize(fx + at[0] + ad[0] + sa * n[0], qa, la),
            _quantize(fy + at[1] + ad[1] + sa * n[1], qa, la),
            _quantize(fz + at[2] + ad[2] + sa * n[2], qa, la),
        )
        gyro = (
            _quantize(wx + gt[0] + gd[0] + sg * n[3], qg, lg),
            _quantize(wy + gt[1] + gd[1] + sg * n[4], qg, lg),
            _quantize(wz + gt[2] + gd[2] + sg * n[5], qg, lg),
        )

        sm = self.params.mag.noise_sigma_gauss
        mx, my, mz = ned_to_body(state.attitude_q, self._field)
        mag = (mx + sm * n[12], my + sm * n[13], mz + sm * n[14])

        baro = self.params.baro
        alt_msl = self._home_alt_m - state.position_ned_m[2]
        pressure = self._p0 * (1.0 - self._kh * alt_msl) ** self._exp + baro.pressure_noise_sigma_pa * n[15]
        pressure_alt = (1.0 - (max(pressure, 0.0) / self._p0) ** self._inv_exp) / self._kh
        temperature = (
            baro.sea_level_temperature_degc
            - baro.lapse_rate_k_per_m * alt_msl
            + baro.temperature_noise_sigma_degc * n[16]
        )
        vn, ve, vd = state.velocity_ned_m_s
        u_air = ned_to_body(state.attitude_q, (vn - wind_ned_m_s[0], ve - wind_ned_m_s[1], vd - wind_ned_m_s[2]))[0]
        rho = pressure / (_R_AIR * (temperature + 273.15))
        return SensorSample(
            time_usec=time_usec,
            accel_frd_m_s2=accel,
            gyro_frd_rad_s=gyro,
            mag_frd_gauss=mag,
            abs_pressure_hpa=pressure * 0.01,
            diff_pressure_hpa=0.005 * rho * u_air * u_air if u_air > 0.0 else 0.0,
            pressure_alt_m=pressure_alt,
            temperature_degc=temperature,
            fields_updated=FIELDS_ALL,
        )


def bits(value: object) -> object:
    if value is None or isinstance(value, (bool, int)):
        return value
    if isinstance(value, tuple):
        return tuple(bits(v) for v in value)
    if hasattr(value, "__dataclass_fields__"):
        return tuple(bits(getattr(value, f.name)) for f in fields(value))  # type: ignore[arg-type]
    return struct.pack("<d", value)  # type: ignore[arg-type]


def random_state(rng: np.random.Generator) -> RotorcraftState:
    roll, pitch, yaw = (float(v) for v in rng.uniform(-math.pi, math.pi, 3))
    return RotorcraftState(
        position_ned_m=(float(rng.normal(0, 100)), float(rng.normal(0, 100)), float(rng.uniform(-3000.0, 400.0))),
        velocity_ned_m_s=tuple(float(v) for v in rng.normal(0, 10, 3)),  # type: ignore[arg-type]
        attitude_q=quat_from_euler(roll, pitch, yaw),
        body_rates_frd_rad_s=tuple(float(v) for v in rng.normal(0, 3, 3)),  # type: ignore[arg-type]
        on_ground=False,
    )


@pytest.mark.parametrize("params", [SensorParams(), SensorParams.noiseless()], ids=["default", "noiseless"])
def test_imu_samples_are_bit_identical(params: SensorParams) -> None:
    new, ref = (
        SensorSuite(params, FRAME, np.random.default_rng(5)),
        ReferenceSuite(params, FRAME, np.random.default_rng(5)),
    )
    rng = np.random.default_rng(99)
    t_us = 0
    for k in range(3 * _BLOCK_SAMPLES + 17):  # past a few generator blocks
        t_us += 4000 if k % 50 else int(rng.choice([1000, 2500, 4000, 5000]))  # and a few sample-interval changes
        state = random_state(rng)
        sf = tuple(float(v) for v in rng.normal(0, 40, 3))  # beyond the +-8 g range now and then
        wind = CALM if k % 3 == 0 else tuple(float(v) for v in rng.normal(0, 5, 3))
        a = new.imu_sample(t_us, state, sf, wind)  # type: ignore[arg-type]
        b = ref.imu_sample(t_us, state, sf, wind)  # type: ignore[arg-type]
        assert bits(a) == bits(b), f"sample {k}:\n compiled  {a}\n reference {b}"
    assert new.accel_bias_frd_m_s2 == tuple(t + d for t, d in zip(ref._accel_turn_on, ref._accel_drift, strict=True))
    assert new.gyro_bias_frd_rad_s == tuple(t + d for t, d in zip(ref._gyro_turn_on, ref._gyro_drift, strict=True))
    # the GPS stream is untouched: the next fixes are the same too
    for _ in range(30):
        t_us += 4000
        state = random_state(rng)
        assert bits(new.gps_fix(t_us, state)) == bits(ref.gps_fix(t_us, state))


def test_quantization_rounds_half_to_even_and_keeps_zero_positive() -> None:
    """The kernel's rint is Python's round: halves to even, and -0.4 of a step gives +0.0 (round's int 0)."""
    from plant.sensors_kernel import _quantize as compiled

    step = 0.5
    for x in (-0.2, -0.25, 0.25, 0.75, 1.25, -1.25, 3.0, -3.0, 1e9, -math.inf, math.inf, 0.0, -0.0):
        assert struct.pack("<d", compiled(x, step, 100.0)) == struct.pack("<d", _quantize(x, step, 100.0)), x
    with pytest.raises(ValueError):
        compiled(math.nan, step, 100.0)
