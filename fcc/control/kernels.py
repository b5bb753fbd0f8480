"""``HeliController.update``'s maths, compiled with numba (docs/fcc.md, "Compiled kernels").

``control_step`` is the loops of ``fcc.control.loops`` chained as ``HeliController.update_reference`` chains them,
over plain floats, in the same order of operations (numba without fast-math: no reassociation, no fused
multiply-add; atan2, asin, sin, cos and sqrt are the C library's, as in CPython). ``math.remainder`` is CPython's
own C code, not the C library's, so ``remainder`` here is that code written out (exact: fmod, written ``%`` of
two non-negative floats, and comparisons). tests/fcc/test_kernels.py checks the kernel against its ``py_func`` and
the controller against ``update_reference`` bit for bit.

Absent setpoint fields are NaN here (a non-finite field counts as absent in the controller anyway); the held
targets come in and go out as a flag and a value.
"""

from __future__ import annotations

import math

from numba import njit

from fcc.control.gains import HeliGains

MAX_DT_S = 0.1  # a longer gap is a pause, not a step: integrate at most this much
MAX_TILT_FACTOR = 2.0  # 1 / cos(60 deg): beyond, tilt compensation would only add to the upset
_MIN_COS_TILT = 1.0 / MAX_TILT_FACTOR
_TAU = 2.0 * math.pi

# control_step's status
INVALID_INPUT = 0  # a non-finite or degenerate NavState: nothing changed, answer the last good output
INVALID_OUTPUT = 1  # a non-finite result: the held targets were taken, the integrators were not
OK = 2

GAINS_LEN = 33


def flat_gains(g: HeliGains) -> tuple[float, ...]:
    """The gains in ``control_step``'s order, as floats."""
    t, a, s, p, h, v = g.trim, g.attitude, g.speed, g.position, g.heading, g.vertical
    out = tuple(float(x) for x in (
        t.lateral_cyclic, t.longitudinal_cyclic, t.tail_pitch, t.collective, t.roll_rad, t.pitch_rad,
        t.tail_per_collective, t.collective_per_weight,
        a.roll_p_per_rad, a.roll_rate_d_per_rad_s, a.pitch_p_per_rad, a.pitch_rate_d_per_rad_s, a.max_tilt_rad,
        s.forward_p_rad_per_m_s, s.forward_i_rad_per_m, s.side_p_rad_per_m_s, s.side_i_rad_per_m,
        s.integrator_limit_rad, s.max_speed_m_s,
        p.p_per_s, p.max_speed_m_s,
        h.heading_p_per_s, h.rate_p_per_rad_s, h.rate_i_per_rad, h.integrator_limit, h.max_yaw_rate_rad_s,
        v.altitude_p_per_s, v.climb_p_per_m_s, v.climb_i_per_m, v.integrator_limit, v.max_climb_m_s,
        v.max_descent_m_s,
        # the trim attitude's tilt factor (HeliController._trim_tilt_factor)
        1.0 / (math.cos(t.roll_rad) * math.cos(t.pitch_rad)),
    ))  # fmt: skip
    assert len(out) == GAINS_LEN
    return out


@njit(cache=True)
def clamp(x: float, lo: float, hi: float) -> float:
    """``loops.clamp``."""
    return lo if x < lo else hi if x > hi else x


@njit(cache=True)
def remainder(x: float, y: float) -> float:
    """``math.remainder`` as CPython computes it (Modules/mathmodule.c, m_remainder)."""
    if math.isfinite(x) and math.isfinite(y):
        if y == 0.0:
            return math.nan
        absx = abs(x)
        absy = abs(y)
        m = absx % absy  # fmod: both are >= 0 (numba has no math.fmod)
        c = absy - m
        if m < c:
            r = m
        elif m > c:
            r = -c
        else:  # half-way: the even multiple
            r = m - 2.0 * ((0.5 * (absx - m)) % absy)
        return math.copysign(1.0, x) * r
    if math.isnan(x):
        return x
    if math.isnan(y):
        return y
    if math.isinf(x):
        return math.nan
    return x


@njit(cache=True)
def limit_norm(x: float, y: float, limit: float) -> tuple[float, float]:
    """``loops.limit_norm``."""
    x = clamp(x, -limit, limit)
    y = clamp(y, -limit, limit)
    n2 = x * x + y * y
    if n2 > limit * limit:
        s = limit / math.sqrt(n2)
        return x * s, y * s
    return x, y


@njit(cache=True)
def control_step(
    g: tuple[float, ...], quat: tuple[float, float, float, float], pos: tuple[float, float, float],
    vel: tuple[float, float, float], rates: tuple[float, float, float], dt_s: float, hold: bool, sp_pn: float,
    sp_pe: float, sp_vn: float, sp_ve: float, sp_down: float, sp_climb: float, sp_yaw: float, sp_yaw_rate: float,
    integ_n: float, integ_e: float, integ_yaw: float, integ_col: float, hold_ne_set: bool, hold_n: float, hold_e: float,
    hold_down_set: bool, hold_down: float, hold_yaw_set: bool, hold_yaw: float,
) -> tuple:  # fmt: skip
    """One control cycle (``HeliController.update_reference``). Returns (status, lat, lon, tail, collective,
    integ_n, integ_e, integ_collective, integ_yaw, roll_cmd, pitch_cmd, yaw_rate_cmd, down_rate_cmd, vn_cmd, ve_cmd,
    yaw, hold_ne_set, hold_n, hold_e, hold_down_set, hold_down, hold_yaw_set, hold_yaw)."""
    (trim_lat, trim_lon, trim_tail, trim_col, trim_roll, trim_pitch, tail_per_col, col_per_weight,
     roll_p, roll_d, pitch_p, pitch_d, max_tilt,
     fwd_p, fwd_i, side_p, side_i, speed_integ_lim, max_speed,
     pos_p, pos_max_speed,
     head_p, rate_p, rate_i, yaw_integ_lim, max_yaw_rate,
     alt_p, climb_p, climb_i, col_integ_lim, max_climb, max_descent,
     trim_tilt_factor) = g  # fmt: skip
    qw, qx, qy, qz = quat
    pn, pe, pd = pos
    vn, ve, vd = vel
    p, q, r = rates
    nothing = (INVALID_INPUT, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
               hold_ne_set, hold_n, hold_e, hold_down_set, hold_down, hold_yaw_set, hold_yaw)  # fmt: skip
    if not math.isfinite(qw + qx + qy + qz + pn + pe + pd + vn + ve + vd + p + q + r):
        return nothing
    nq = qw * qw + qx * qx + qy * qy + qz * qz
    if not 0.25 < nq < 4.0:
        return nothing
    if nq != 1.0:
        s = 1.0 / math.sqrt(nq)
        qw, qx, qy, qz = qw * s, qx * s, qy * s, qz * s
    if 0.0 < dt_s <= MAX_DT_S:
        dt = dt_s
    else:
        dt = MAX_DT_S if dt_s > MAX_DT_S else 0.0

    cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
    roll = math.atan2(2.0 * (qw * qx + qy * qz), cos_tilt)
    pitch = math.asin(clamp(2.0 * (qw * qy - qz * qx), -1.0, 1.0))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

    # Horizontal: position -> NE velocity command (+ feed-forward), limited to the envelope
    pos_ok = math.isfinite(sp_pn + sp_pe)
    vel_ok = math.isfinite(sp_vn + sp_ve)
    vn_c, ve_c = (sp_vn, sp_ve) if vel_ok else (0.0, 0.0)
    has_target = pos_ok
    tn, te = sp_pn, sp_pe
    if pos_ok or vel_ok:
        hold_ne_set = False
    else:
        if not hold_ne_set:
            hold_ne_set, hold_n, hold_e = True, pn, pe
        has_target, tn, te = True, hold_n, hold_e
    if has_target:
        dvn, dve = limit_norm(pos_p * (tn - pn), pos_p * (te - pe), pos_max_speed)
        vn_c += dvn
        ve_c += dve
    vn_c, ve_c = limit_norm(vn_c, ve_c, max_speed)

    # Speeds in the heading frame -> roll and pitch commands (loops.speed_attitude) -> cyclic
    cy, sy = math.cos(yaw), math.sin(yaw)
    integ_f = cy * integ_n + sy * integ_e
    integ_s = cy * integ_e - sy * integ_n
    err_f = (cy * vn_c + sy * ve_c) - (cy * vn + sy * ve)
    err_s = (cy * ve_c - sy * vn_c) - (cy * ve - sy * vn)
    pitch_c = trim_pitch - (fwd_p * err_f + integ_f)
    roll_c = trim_roll + side_p * err_s + integ_s
    tilt2 = roll_c * roll_c + pitch_c * pitch_c
    if tilt2 > max_tilt * max_tilt:
        s = max_tilt / math.sqrt(tilt2)
        roll_c, pitch_c = roll_c * s, pitch_c * s
    elif not hold and dt > 0.0:
        integ_f = clamp(integ_f + fwd_i * err_f * dt, -speed_integ_lim, speed_integ_lim)
        integ_s = clamp(integ_s + side_i * err_s * dt, -speed_integ_lim, speed_integ_lim)
    integ_n2, integ_e2 = cy * integ_f - sy * integ_s, sy * integ_f + cy * integ_s
    lat = trim_lat + roll_p * (roll_c - roll) - roll_d * p
    lon = trim_lon + pitch_p * (pitch_c - pitch) - pitch_d * q

    # Vertical: height -> down-rate command -> collective (loops.altitude_rate, loops.climb_collective)
    climb_ok = math.isfinite(sp_climb)
    down_ff = -sp_climb if climb_ok else 0.0
    down_ok = math.isfinite(sp_down)
    down_target = sp_down
    if down_ok or climb_ok:
        hold_down_set = False
    else:
        if not hold_down_set:
            hold_down_set, hold_down = True, pd
        down_ok, down_target = True, hold_down
    if down_ok:
        vd_c = clamp(alt_p * (down_target - pd) + down_ff, -max_climb, max_descent)
    else:
        vd_c = clamp(down_ff, -max_climb, max_descent)
    tilt_factor = 1.0 / cos_tilt if cos_tilt > _MIN_COS_TILT else MAX_TILT_FACTOR
    err = vd - vd_c
    col = trim_col + col_per_weight * (tilt_factor - trim_tilt_factor) + climb_p * err + integ_col
    integ_c = integ_col
    if not hold and dt > 0.0 and ((-1.0 < col < 1.0) or (col >= 1.0 and err < 0.0) or (col <= -1.0 and err > 0.0)):
        integ_c = clamp(integ_c + climb_i * err * dt, -col_integ_lim, col_integ_lim)
    col = clamp(col, -1.0, 1.0)

    # Heading -> yaw-rate command -> tail pitch (loops.heading_rate, loops.heading_tail)
    rate_ok = math.isfinite(sp_yaw_rate)
    rate_ff = sp_yaw_rate if rate_ok else 0.0
    if math.isfinite(sp_yaw):
        hold_yaw_set = False
        r_c = clamp(head_p * remainder(sp_yaw - yaw, _TAU) + rate_ff, -max_yaw_rate, max_yaw_rate)
    elif rate_ok:
        hold_yaw_set = False
        r_c = clamp(rate_ff, -max_yaw_rate, max_yaw_rate)
    else:
        if not hold_yaw_set:
            hold_yaw_set, hold_yaw = True, yaw
        r_c = clamp(head_p * remainder(hold_yaw - yaw, _TAU) + 0.0, -max_yaw_rate, max_yaw_rate)
    err = r_c - r
    tail = trim_tail + tail_per_col * (col - trim_col) + rate_p * err + integ_yaw
    integ_y = integ_yaw
    if not hold and dt > 0.0 and ((-1.0 < tail < 1.0) or (tail >= 1.0 and err < 0.0) or (tail <= -1.0 and err > 0.0)):
        integ_y = clamp(integ_y + rate_i * err * dt, -yaw_integ_lim, yaw_integ_lim)

    lat = clamp(lat, -1.0, 1.0)
    lon = clamp(lon, -1.0, 1.0)
    tail = clamp(tail, -1.0, 1.0)
    status = OK
    if not math.isfinite(lat + lon + tail + col + integ_f + integ_s + integ_c + integ_y):
        status = INVALID_OUTPUT
    return (status, lat, lon, tail, col, integ_n2, integ_e2, integ_c, integ_y, roll_c, pitch_c, r_c, vd_c, vn_c,
            ve_c, yaw, hold_ne_set, hold_n, hold_e, hold_down_set, hold_down, hold_yaw_set, hold_yaw)  # fmt: skip
