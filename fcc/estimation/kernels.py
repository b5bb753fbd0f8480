"""The estimator's per-sample maths, compiled with numba (docs/fcc.md, "Compiled kernels").

Each kernel is the plain-Python arithmetic of ``AttitudeFilter.update``, ``InertialNav.predict`` and the tilt check,
over floats and tuples of floats, in the same order of operations: numba compiles it without fast-math (no
reassociation, no fused multiply-add), and sqrt, atan2 and acos are the C library's, as in CPython, so a kernel's
results equal its ``py_func``'s bit for bit (tests/fcc/test_kernels.py, on random inputs and on chained samples).
``min``/``max`` are written as the comparisons CPython's builtins make (``_lo``/``_hi``), so even a NaN takes the
same branch in both. ``math.hypot`` and ``math.degrees`` stay outside: CPython computes them its own way.

``cache=True``: the compiled code is kept beside this file (``__pycache__``), so an FCC process compiles once per
installation, not once per start; numba's cache tolerates processes compiling the same kernel at once.
"""

from __future__ import annotations

import math

from numba import njit

GRAVITY_M_S2 = 9.80665

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@njit(cache=True)
def _hi(a: float, b: float) -> float:
    """``max(a, b)`` as CPython's builtin takes it: ``b`` only when it is strictly greater."""
    return b if b > a else a


@njit(cache=True)
def _lo(a: float, b: float) -> float:
    """``min(a, b)`` as CPython's builtin takes it: ``b`` only when it is strictly smaller."""
    return b if b < a else a


@njit(cache=True)
def rotate(q: Quat, vx: float, vy: float, vz: float) -> Vec3:
    """Body vector (vx, vy, vz) in NED (``attitude.quat_rotate``)."""
    w, x, y, z = q
    return (
        (1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y - w * z) * vy + 2.0 * (x * z + w * y) * vz,
        2.0 * (x * y + w * z) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy + 2.0 * (y * z - w * x) * vz,
        2.0 * (x * z - w * y) * vx + 2.0 * (y * z + w * x) * vy + (1.0 - 2.0 * (x * x + y * y)) * vz,
    )


@njit(cache=True)
def rotate_inverse(q: Quat, vx: float, vy: float, vz: float) -> Vec3:
    """NED vector (vx, vy, vz) in body axes (``attitude.quat_rotate_inverse``)."""
    w, x, y, z = q
    return (
        (1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y + w * z) * vy + 2.0 * (x * z - w * y) * vz,
        2.0 * (x * y - w * z) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy + 2.0 * (y * z + w * x) * vz,
        2.0 * (x * z + w * y) * vx + 2.0 * (y * z - w * x) * vy + (1.0 - 2.0 * (x * x + y * y)) * vz,
    )


@njit(cache=True)
def attitude_step(
    q: Quat, bias: Vec3, gyro: Vec3, accel: Vec3, mag: Vec3, has_mag: bool, dt_s: float, accel_ned: Vec3,
    manoeuvre_m_s2: float, accel_weight: float, boost: float, gains: tuple[float, float, float, float, float, float],
    declination_rad: float, lag_ned: Vec3, matched: bool,
) -> tuple[Quat, Vec3, Vec3]:  # fmt: skip
    """One Mahony step (``AttitudeFilter.update``): the new quaternion, gyro bias and corrected rates.

    ``gains`` = (accel_kp, mag_kp, bias_ki, max_bias, accel_trust_band, manoeuvre_band); ``boost`` the start-up
    gain factor (1.0 once the boost is over).

    ``matched``: the specific force predicted is the measured one plus ``lag_ned`` (the GPS acceleration less the
    accelerometer's, in NED, both over the same delayed interval and through the same low-pass: what the attitude
    gets wrong, with no lag between the two), and only ``manoeuvre_m_s2`` weighs the accelerometer down. Otherwise
    it is ``accel_ned`` less gravity, and the vehicle's own acceleration weighs it down too (the GPS's is late)."""
    accel_kp, mag_kp, bias_ki, lim, trust_band, manoeuvre_band = gains
    ex = 0.0
    ey = 0.0
    ez = 0.0
    # Accelerometer: measured specific force against the predicted one, both normalized, in body axes.
    ax, ay, az = accel
    a_norm = math.sqrt(ax * ax + ay * ay + az * az)
    if a_norm > 1e-3:
        an, ae, ad = accel_ned
        if matched:
            lx, ly, lz = rotate_inverse(q, lag_ned[0], lag_ned[1], lag_ned[2])
            px, py, pz = ax + lx, ay + ly, az + lz
            a_own = manoeuvre_m_s2
        else:
            px, py, pz = rotate_inverse(q, an, ae, ad - GRAVITY_M_S2)
            # Trust the accelerometer less the harder the vehicle manoeuvres: the acceleration it is told about
            # comes from GPS, late and smoothed, so in a hard turn the difference is mostly that lag.
            a_own = _hi(math.sqrt(an * an + ae * ae + ad * ad), manoeuvre_m_s2)
        p_norm = math.sqrt(px * px + py * py + pz * pz)
        trust = _hi(0.0, 1.0 - abs(a_norm - p_norm) / trust_band)
        trust *= _hi(0.0, 1.0 - a_own / manoeuvre_band)
        if p_norm > 1e-3 and trust > 0.0:
            mx_, my_, mz_ = ax / a_norm, ay / a_norm, az / a_norm
            px, py, pz = px / p_norm, py / p_norm, pz / p_norm
            k = accel_kp * trust * boost * accel_weight
            # measured x predicted: the rotation that brings the prediction onto the measurement
            ex += k * (my_ * pz - mz_ * py)
            ey += k * (mz_ * px - mx_ * pz)
            ez += k * (mx_ * py - my_ * px)
    # Magnetometer: heading error in the level frame, applied about the NED down axis only.
    if has_mag:
        mn, me, _ = rotate(q, mag[0], mag[1], mag[2])
        if mn * mn + me * me > 1e-8:
            heading_err = -math.atan2(me, mn) + declination_rad  # the field should point to magnetic north
            dn = mag_kp * boost * heading_err
            bx, by, bz = rotate_inverse(q, 0.0, 0.0, dn)
            ex += bx
            ey += by
            ez += bz
    # Bias integrates the correction (limited), rates are corrected.
    bx, by, bz = bias
    ki = bias_ki * boost  # ex..ez already carry one boost: the integral gets boost squared
    bx = _lo(_hi(bx - ki * ex * dt_s, -lim), lim)
    by = _lo(_hi(by - ki * ey * dt_s, -lim), lim)
    bz = _lo(_hi(bz - ki * ez * dt_s, -lim), lim)
    wx = gyro[0] - bx
    wy = gyro[1] - by
    wz = gyro[2] - bz
    rates = (wx, wy, wz)
    wx += ex
    wy += ey
    wz += ez
    # q_dot = 0.5 q (x) (0, w)
    w0, x0, y0, z0 = q
    h = 0.5 * dt_s
    w1 = w0 + h * (-x0 * wx - y0 * wy - z0 * wz)
    x1 = x0 + h * (w0 * wx + y0 * wz - z0 * wy)
    y1 = y0 + h * (w0 * wy - x0 * wz + z0 * wx)
    z1 = z0 + h * (w0 * wz + x0 * wy - y0 * wx)
    n = 1.0 / math.sqrt(w1 * w1 + x1 * x1 + y1 * y1 + z1 * z1)
    if w1 < 0.0:
        n = -n  # keep the scalar part positive: one sign for one attitude
    return (w1 * n, x1 * n, y1 * n, z1 * n), (bx, by, bz), rates


@njit(cache=True)
def nav_predict(specific_force_ned: Vec3, p: Vec3, v: Vec3, b: Vec3, dt_s: float) -> tuple[Vec3, Vec3, Vec3]:
    """One IMU integration step (``InertialNav.predict``): the acceleration used, the new position and velocity."""
    a0 = specific_force_ned[0] + b[0]
    a1 = specific_force_ned[1] + b[1]
    a2 = specific_force_ned[2] + GRAVITY_M_S2 + b[2]
    return (
        (a0, a1, a2),
        (p[0] + (v[0] + 0.5 * a0 * dt_s) * dt_s, p[1] + (v[1] + 0.5 * a1 * dt_s) * dt_s,
         p[2] + (v[2] + 0.5 * a2 * dt_s) * dt_s),
        (v[0] + a0 * dt_s, v[1] + a1 * dt_s, v[2] + a2 * dt_s),
    )  # fmt: skip


@njit(cache=True)
def angle_between(a: Vec3, b: Vec3) -> float:
    """The angle between two vectors (``innovation.angle_between_rad``), 0 when either is (nearly) zero."""
    na = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    nb = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
    if na < 1e-6 or nb < 1e-6:
        return 0.0
    c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (na * nb)
    return math.acos(_hi(-1.0, _lo(1.0, c)))


@njit(cache=True)
def imu_step(
    q: Quat, bias: Vec3, gyro: Vec3, accel: Vec3, mag: Vec3, has_mag: bool, dt_s: float, gps_accel: Vec3,
    gps_ok: bool, manoeuvre_m_s2: float, accel_weight: float, boost: float,
    gains: tuple[float, float, float, float, float, float], declination_rad: float, p: Vec3, v: Vec3, b: Vec3,
    lag_ned: Vec3, matched: bool,
) -> tuple[Quat, Vec3, Vec3, Vec3, Vec3, Vec3, float]:  # fmt: skip
    """One estimator sample in one call: the attitude step (told the GPS acceleration only while GPS is had), the
    specific force rotated by the new attitude and integrated, and the tilt check's angle between the measured
    specific force and the one the GPS acceleration predicts through the new attitude (radians). ``lag_ned`` and
    ``matched`` are ``attitude_step``'s (matched only while GPS is had).

    Returns (q, gyro bias, rates, acceleration used, position, velocity, tilt angle)."""
    accel_ned = gps_accel if gps_ok else (0.0, 0.0, 0.0)
    matched = matched and gps_ok
    q1, bias1, rates = attitude_step(q, bias, gyro, accel, mag, has_mag, dt_s, accel_ned, manoeuvre_m_s2,
                                     accel_weight, boost, gains, declination_rad, lag_ned, matched)  # fmt: skip
    sf = rotate(q1, accel[0], accel[1], accel[2])
    a, p1, v1 = nav_predict(sf, p, v, b, dt_s)
    if matched:  # the attitude's own error, without the GPS's lag
        lx, ly, lz = rotate_inverse(q1, lag_ned[0], lag_ned[1], lag_ned[2])
        predicted = (accel[0] + lx, accel[1] + ly, accel[2] + lz)
    else:
        predicted = rotate_inverse(q1, gps_accel[0], gps_accel[1], gps_accel[2] - GRAVITY_M_S2)
    return q1, bias1, rates, a, p1, v1, angle_between(accel, predicted)
