"""The IMU sample's per-sample maths as one numba kernel (plant/sensors.py's `SensorSuite.imu_sample`).

Only the arithmetic is compiled: the normal deviates still come from the suite's numpy Generator, in the same blocks
and the same order, and are handed in as that block (an array) and an index. Written as the pure-Python code it
replaces (commit 001dad4), expression for expression, so the samples are the same floats bit for bit
(tests/plant/test_sensors_kernel.py); see plant/dynamics/heli_kernel.py for why that holds under numba.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

# Layout of a suite's constants vector; SA..DG change with the sample interval (SensorSuite._set_dt).
(
    SA, SG, PA, DA, PG, DG,  # white-noise sigmas of accel and gyro, Gauss-Markov phi and sigma of their drifts
    AT0, AT1, AT2, GT0, GT1, GT2,  # turn-on biases
    QA, LA, QG, LG,  # quantization steps and ranges
    SM, FIELD_N, FIELD_E, FIELD_D,  # magnetometer
    HOME_ALT, P0, KH, EXP, INV_EXP, SIGMA_P, T0, LAPSE, SIGMA_T,  # barometer and thermometer
    N_CONSTANTS,
) = range(30)  # fmt: skip
R_AIR = 287.053  # J/(kg K), dry air: the pitot's density from the barometer's pressure and temperature


@njit(cache=True)
def _quantize(x: float, step: float, limit: float) -> float:
    if x > limit:
        x = limit
    elif x < -limit:
        x = -limit
    if step > 0.0:
        if x != x:
            raise ValueError("cannot convert float NaN to integer")  # what Python's round(nan) says
        # round() to even as Python's (exact below 2**53); + 0.0 because round's int 0 has no sign, rint's -0.0 has
        return (np.rint(x / step) + 0.0) * step
    return x


@njit(cache=True)
def _ned_to_body(qw: float, qx: float, qy: float, qz: float, vn: float, ve: float, vd: float):  # noqa: ANN202
    """R^T vec, written as plant.dynamics.heli.rotate_ned_to_body (a copy: numba's cache tracks one file)."""
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (
        (1.0 - 2.0 * (yy + zz)) * vn + 2.0 * (xy + wz) * ve + 2.0 * (xz - wy) * vd,
        2.0 * (xy - wz) * vn + (1.0 - 2.0 * (xx + zz)) * ve + 2.0 * (yz + wx) * vd,
        2.0 * (xz + wy) * vn + 2.0 * (yz - wx) * ve + (1.0 - 2.0 * (xx + yy)) * vd,
    )


_F = types.float64
_V3 = types.UniTuple(_F, 3)
_A = types.Array(_F, 1, "C")
_IMU_OUT = types.Tuple((_V3, _V3, _V3, _F, _F, _F, _F))


@njit(_IMU_OUT(_A, _A, _A, types.int64, _V3, _V3, types.UniTuple(_F, 4), _F, _V3, _V3), cache=True)
def imu(
    c: np.ndarray, drift: np.ndarray, n: np.ndarray, i: int, specific_force: tuple, rates: tuple, att: tuple,
    down_m: float, vel: tuple, wind: tuple,
) -> tuple:  # fmt: skip
    """One sample from the deviates n[i : i + 17]; advances drift (accel xyz, gyro xyz) in place.

    Returns accel, gyro, mag, abs pressure (hPa), diff pressure (hPa), pressure altitude, temperature.
    """
    sa, sg, pa, da, pg, dg = c[SA], c[SG], c[PA], c[DA], c[PG], c[DG]
    drift[0] = pa * drift[0] + da * n[i + 6]
    drift[1] = pa * drift[1] + da * n[i + 7]
    drift[2] = pa * drift[2] + da * n[i + 8]
    drift[3] = pg * drift[3] + dg * n[i + 9]
    drift[4] = pg * drift[4] + dg * n[i + 10]
    drift[5] = pg * drift[5] + dg * n[i + 11]
    fx, fy, fz = specific_force
    wx, wy, wz = rates
    qa, la, qg, lg = c[QA], c[LA], c[QG], c[LG]
    accel = (
        _quantize(fx + c[AT0] + drift[0] + sa * n[i], qa, la),
        _quantize(fy + c[AT1] + drift[1] + sa * n[i + 1], qa, la),
        _quantize(fz + c[AT2] + drift[2] + sa * n[i + 2], qa, la),
    )
    gyro = (
        _quantize(wx + c[GT0] + drift[3] + sg * n[i + 3], qg, lg),
        _quantize(wy + c[GT1] + drift[4] + sg * n[i + 4], qg, lg),
        _quantize(wz + c[GT2] + drift[5] + sg * n[i + 5], qg, lg),
    )

    qw, qx, qy, qz = att
    sm = c[SM]
    mx, my, mz = _ned_to_body(qw, qx, qy, qz, c[FIELD_N], c[FIELD_E], c[FIELD_D])
    mag = (mx + sm * n[i + 12], my + sm * n[i + 13], mz + sm * n[i + 14])

    alt_msl = c[HOME_ALT] - down_m
    base = 1.0 - c[KH] * alt_msl
    if base < 0.0:  # Python's ** made a complex number of it (and the sample failed a line later)
        raise ValueError("the ISA troposphere has no pressure at this altitude")
    pressure = c[P0] * base ** c[EXP] + c[SIGMA_P] * n[i + 15]
    clipped = 0.0 if pressure < 0.0 else pressure  # max(pressure, 0.0), NaN kept as Python's max keeps it
    pressure_alt = (1.0 - (clipped / c[P0]) ** c[INV_EXP]) / c[KH]
    temperature = c[T0] - c[LAPSE] * alt_msl + c[SIGMA_T] * n[i + 16]
    vn, ve, vd = vel
    u_air = _ned_to_body(qw, qx, qy, qz, vn - wind[0], ve - wind[1], vd - wind[2])[0]
    rho = pressure / (R_AIR * (temperature + 273.15))
    diff = 0.005 * rho * u_air * u_air if u_air > 0.0 else 0.0
    return accel, gyro, mag, pressure * 0.01, diff, pressure_alt, temperature
