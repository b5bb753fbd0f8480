"""The small-helicopter model's numerics as numba kernels (paper section 3, eq. 3-11; docs/plant-model.md, "Cost").

`SmallHelicopter` (plant/dynamics/heli.py) is the Python face: it validates dt and builds the frozen states; these
functions do everything else of a step (control sanitising, blade pitch, RK4, inflow solves, the ground contact) in
one compiled call.

Bit for bit the pure-Python model of plant/dynamics/heli_reference.py: every expression is written as there, in the
same order (numba compiles the same bytecode; no fastmath, so LLVM neither contracts a*b+c into an FMA nor
reassociates), math.sqrt/atan2/cos/sin are the C library's as in CPython, the constants are computed by Python once
(`pack_constants`). tests/plant/test_heli_kernel.py checks it float for float.

The entry points have explicit signatures: compiled once (at import, from the on-disk cache after the first time,
__pycache__/*.nbi, *.nbc next to this file) and never again for other argument types; ints and numpy floats are
converted to float64 on the way in, as Python's arithmetic would. NUMBA_DISABLE_JIT=1, or `kernel.py_func`, runs
the same code as Python (slowly; its floats are then numpy float64).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types

from plant.dynamics.params import HeliParams

_sqrt = math.sqrt
_THIRD, _SEVEN_THIRDS, _FOUR_THIRDS = 1.0 / 3.0, 7.0 / 3.0, 4.0 / 3.0  # frozen into the compiled code as constants

# Layout of the constants vector (pack_constants); the integrated non-position states are, in this order,
# vn, ve, vd, qw, qx, qy, qz, p, q, r, a1s, b1s.
(
    G, INV_M, KP, KQ, KR, INV_IXX, INV_IYY, INV_IZZ,
    VT, INV_VT, INV_VT2, A_SIGMA, K_CT, THRUST_SCALE, TORQUE_SCALE, CQ_PROFILE, INV_2ETA, K_BETA, H_MR,
    INV_TAU, A_LON, B_LAT, K_MU2, K_MU16,
    VT_T, INV_VT_T, INV_VT_T2, K_CT_T, THRUST_SCALE_T, TORQUE_SCALE_T, CQ_PROFILE_T, L_TR, H_TR,
    HALF_RHO, S_X, S_Y, S_Z, TOL, N_IT,
    COL_MID, COL_HALF, LAT_MAX, LON_MAX, TAIL_MID, TAIL_HALF,
    N_CONSTANTS,
) = range(46)  # fmt: skip


def pack_constants(p: HeliParams, inflow_tol: float, inflow_max_iter: int) -> np.ndarray:
    """The airframe's derived constants, computed in Python exactly as the reference model's closures do."""
    c = np.zeros(N_CONSTANTS)
    rho = p.air_density_kg_m3
    c[G] = p.gravity_m_s2
    c[INV_M] = 1.0 / p.mass_kg
    ixx, iyy, izz = p.ixx_kg_m2, p.iyy_kg_m2, p.izz_kg_m2
    c[KP], c[KQ], c[KR] = (iyy - izz) / ixx, (izz - ixx) / iyy, (ixx - iyy) / izz
    c[INV_IXX], c[INV_IYY], c[INV_IZZ] = 1.0 / ixx, 1.0 / iyy, 1.0 / izz

    radius = p.main_rotor_radius_m
    vt = p.main_rotor_speed_rad_s * radius  # tip speed Omega R
    inv_vt = 1.0 / vt
    sigma = p.main_rotor_blades * p.main_rotor_chord_m / (math.pi * radius)  # solidity
    a_sigma = p.main_rotor_lift_slope_per_rad * sigma
    thrust_scale = rho * math.pi * radius * radius * vt * vt  # N per unit C_T
    c[VT], c[INV_VT], c[INV_VT2] = vt, inv_vt, inv_vt * inv_vt
    c[A_SIGMA], c[K_CT] = a_sigma, 0.5 * a_sigma
    c[THRUST_SCALE], c[TORQUE_SCALE] = thrust_scale, thrust_scale * radius
    c[CQ_PROFILE] = sigma * p.main_rotor_cd0 / 8.0
    c[INV_2ETA] = 1.0 / (2.0 * p.wake_contraction_eta_w)
    c[K_BETA], c[H_MR] = p.hub_stiffness_n_m_rad, p.hub_height_m

    c[INV_TAU] = 1.0 / p.flapping_tau_s
    c[A_LON], c[B_LAT] = p.longitudinal_cyclic_gain_rad_rad, p.lateral_cyclic_gain_rad_rad
    c[K_MU2], c[K_MU16] = 2.0 * p.flap_speed_scale_k_mu, 16.0 * p.flap_speed_scale_k_mu

    r_tr = p.tail_rotor_radius_m
    vt_t = p.tail_gear_ratio * p.main_rotor_speed_rad_s * r_tr
    inv_vt_t = 1.0 / vt_t
    sigma_t = p.tail_rotor_blades * p.tail_rotor_chord_m / (math.pi * r_tr)
    thrust_scale_t = rho * math.pi * r_tr * r_tr * vt_t * vt_t
    c[VT_T], c[INV_VT_T], c[INV_VT_T2] = vt_t, inv_vt_t, inv_vt_t * inv_vt_t
    c[K_CT_T] = 0.5 * p.tail_rotor_lift_slope_per_rad * sigma_t
    c[THRUST_SCALE_T], c[TORQUE_SCALE_T] = thrust_scale_t, thrust_scale_t * r_tr
    c[CQ_PROFILE_T] = sigma_t * p.tail_rotor_cd0 / 8.0
    c[L_TR], c[H_TR] = p.tail_arm_m, p.tail_height_m

    c[HALF_RHO] = 0.5 * rho
    c[S_X], c[S_Y], c[S_Z] = p.fuselage_area_x_m2, p.fuselage_area_y_m2, p.fuselage_area_z_m2
    c[TOL], c[N_IT] = inflow_tol, int(inflow_max_iter)

    # blade_pitch_rad's mapping (plant/dynamics/params.py), its mid points and half ranges
    c[COL_MID] = 0.5 * (p.collective_max_rad + p.collective_min_rad)
    c[COL_HALF] = 0.5 * (p.collective_max_rad - p.collective_min_rad)
    c[LAT_MAX], c[LON_MAX] = p.lateral_cyclic_max_rad, p.longitudinal_cyclic_max_rad
    c[TAIL_MID] = 0.5 * (p.tail_pitch_max_rad + p.tail_pitch_min_rad)
    c[TAIL_HALF] = 0.5 * (p.tail_pitch_max_rad - p.tail_pitch_min_rad)
    return c


# ----------------------------------------------------------------------------------------------- building blocks
@njit(cache=True)
def _sanitized(value: float) -> float:
    """sanitize_controls (plant/dynamics/controls.py) of one input: NaN -> neutral (0), clamped to [-1, 1]."""
    if value != value:
        return 0.0
    if value > 1.0:
        return 1.0
    if value < -1.0:
        return -1.0
    return value


@njit(cache=True)
def _blade_pitch(c: np.ndarray, lat: float, lon: float, ped: float, col: float) -> tuple[float, float, float, float]:
    """blade_pitch_rad of the sanitized controls: (collective, lateral, longitudinal, tail pitch) in radians."""
    return (
        c[COL_MID] + c[COL_HALF] * _sanitized(col),
        c[LAT_MAX] * _sanitized(lat),
        c[LON_MAX] * _sanitized(lon),
        c[TAIL_MID] + c[TAIL_HALF] * _sanitized(ped),
    )


@njit(cache=True)
def _level_quat(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float, float]:
    """The level quaternion of the same heading (3-2-1 Euler yaw)."""
    half = 0.5 * math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return (math.cos(half), 0.0, 0.0, math.sin(half))


@njit(cache=True)
def _ned_to_body(qw: float, qx: float, qy: float, qz: float, vn: float, ve: float, vd: float):  # noqa: ANN202
    """R^T vec, written as heli.rotate_ned_to_body."""
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (
        (1.0 - 2.0 * (yy + zz)) * vn + 2.0 * (xy + wz) * ve + 2.0 * (xz - wy) * vd,
        2.0 * (xy - wz) * vn + (1.0 - 2.0 * (xx + zz)) * ve + 2.0 * (yz + wx) * vd,
        2.0 * (xz + wy) * vn + 2.0 * (yz - wx) * ve + (1.0 - 2.0 * (xx + yy)) * vd,
    )


@njit(cache=True)
def _solve_inflow(
    lam: float, mu2: float, muz: float, pitch_term: float, k_ct: float, inv_2eta: float, tol: float, max_iter: int
) -> tuple[float, float]:
    """Eq. 6 by Heffley-Mnich fixed point: C_T from blade element with the current inflow, then inflow from momentum.

    Momentum theory is used in the squared form lam^2 (lam^2 + vhat^2) = (C_T / 2 eta)^2 with
    vhat^2 = mu^2 + mu_z (mu_z - 2 lam), the same root as eq. 6 but a contracting map (slope about -0.5 in hover, where
    the printed lam = C_T / (2 eta sqrt(...)) has slope -2 and diverges). A relaxation of 0.65 cancels that slope.
    Negative thrust gives an upward inflow (the sign follows C_T).
    """
    ct = k_ct * (0.5 * (muz - lam) + pitch_term)
    for _ in range(max_iter):
        vh = mu2 + muz * (muz - 2.0 * lam)
        x = ct * inv_2eta
        s = _sqrt(0.25 * vh * vh + x * x)
        lam_sq = x * x / (s + 0.5 * vh) if vh > 0.0 else s - 0.5 * vh  # no cancellation in fast flight
        target = _sqrt(lam_sq) if ct >= 0.0 else -_sqrt(lam_sq)
        change = target - lam
        lam += 0.65 * change
        ct = k_ct * (0.5 * (muz - lam) + pitch_term)
        if -tol < change < tol:
            break
    return lam, ct


@njit(cache=True)
def _aero(
    c: np.ndarray, u: float, v: float, w: float, pr: float, qr: float, rr: float, a1s: float, b1s: float,
    lam: float, lam_t: float, th0: float, th_lat: float, th_lon: float, th_tr: float,
):  # fmt: skip  # noqa: ANN202
    """Body forces and moments without gravity, flapping rates, converged inflows (nondimensional), as a 17-tuple:

    fx, fy, fz, mx, my, mz, a1s_dot, b1s_dot, lam, lam_t, thrust, torque, thrust_t, torque_t, xf, yf, zf.
    (u, v, w) is the body velocity through the air (ground velocity minus wind), as everything below uses it.
    """
    inv_vt = c[INV_VT]
    tol, n_it = c[TOL], int(c[N_IT])
    # Main rotor thrust and torque, eq. 6-7
    mu2 = (u * u + v * v) * c[INV_VT2]
    muz = w * inv_vt
    lam, ct = _solve_inflow(lam, mu2, muz, (_THIRD + 0.5 * mu2) * th0, c[K_CT], c[INV_2ETA], tol, n_it)
    thrust = c[THRUST_SCALE] * ct
    torque = c[TORQUE_SCALE] * (c[CQ_PROFILE] * (1.0 + _SEVEN_THIRDS * mu2) + (lam - muz) * ct)

    # Tip-path-plane flapping, eq. 8: blow-back from speed, rate lag (-tau q, -tau p), cyclic input
    da_dmu = c[K_MU2] * (_FOUR_THIRDS * th0 - lam)
    if mu2 > 0.0:
        mu = _sqrt(mu2)
        da_dmuz = c[K_MU16] * mu2 / ((1.0 - 0.5 * mu2) * (8.0 * mu + c[A_SIGMA]))
        if u < 0.0:
            da_dmuz = -da_dmuz
    else:
        da_dmuz = 0.0
    inv_tau = c[INV_TAU]
    a1s_dot = (-a1s + da_dmu * u * inv_vt + da_dmuz * muz + c[A_LON] * th_lon) * inv_tau - qr
    b1s_dot = (-b1s - da_dmu * v * inv_vt + c[B_LAT] * th_lat) * inv_tau - pr

    # Tail rotor, eq. 9-10: the same blade-element/momentum pair, axial velocity v_TR = v - l r + h p
    l_tr, h_tr = c[L_TR], c[H_TR]
    v_tr = v - l_tr * rr + h_tr * pr
    u_tr = u - h_tr * qr
    w_tr = w + l_tr * qr
    mu2_t = (u_tr * u_tr + w_tr * w_tr) * c[INV_VT_T2]
    muz_t = v_tr * c[INV_VT_T]
    lam_t, ct_t = _solve_inflow(lam_t, mu2_t, muz_t, (_THIRD + 0.5 * mu2_t) * th_tr, c[K_CT_T], 0.5, tol, n_it)
    thrust_t = c[THRUST_SCALE_T] * ct_t
    torque_t = c[TORQUE_SCALE_T] * (c[CQ_PROFILE_T] * (1.0 + _SEVEN_THIRDS * mu2_t) + (lam_t - muz_t) * ct_t)

    # Fuselage drag in the downwash, eq. 11
    wd = w - lam * c[VT]
    kf = -c[HALF_RHO] * _sqrt(u * u + v * v + wd * wd)

    xf, yf, zf = kf * c[S_X] * u, kf * c[S_Y] * v, kf * c[S_Z] * wd

    fx = -thrust * a1s + xf
    fy = thrust * b1s - thrust_t + yf
    fz = -thrust + zf
    k_hub = c[K_BETA] + thrust * c[H_MR]  # hub spring plus thrust offset above the CG
    mx = k_hub * b1s - h_tr * thrust_t
    my = k_hub * a1s - torque_t  # tail spins top blade aft: its reaction pitches nose down
    mz = l_tr * thrust_t - torque  # clockwise main rotor: reaction yaws nose left
    return fx, fy, fz, mx, my, mz, a1s_dot, b1s_dot, lam, lam_t, thrust, torque, thrust_t, torque_t, xf, yf, zf


@njit(cache=True)
def _deriv(
    c: np.ndarray, x: np.ndarray, dx: np.ndarray, lam: float, lam_t: float,
    th0: float, th_lat: float, th_lon: float, th_tr: float, wind_n: float, wind_e: float, wind_d: float,
) -> tuple[float, float]:  # fmt: skip
    """d/dt of x = (vn, ve, vd, qw, qx, qy, qz, p, q, r, a1s, b1s) into dx, airborne; returns the converged inflows.

    wind_*: the air mass's NED velocity; the aerodynamics see the body velocity through the air.
    """
    vn, ve, vd, qw, qx, qy, qz = x[0], x[1], x[2], x[3], x[4], x[5], x[6]
    pr, qr, rr, a1s, b1s = x[7], x[8], x[9], x[10], x[11]
    # Body -> NED rotation matrix of the (nearly unit) quaternion
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    r00, r01, r02 = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)
    r10, r11, r12 = 2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)
    r20, r21, r22 = 2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)
    an, ae, ad = vn - wind_n, ve - wind_e, vd - wind_d
    u = r00 * an + r10 * ae + r20 * ad
    v = r01 * an + r11 * ae + r21 * ad
    w = r02 * an + r12 * ae + r22 * ad
    out = _aero(c, u, v, w, pr, qr, rr, a1s, b1s, lam, lam_t, th0, th_lat, th_lon, th_tr)
    fx, fy, fz, mx, my, mz, a1s_dot, b1s_dot = out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7]
    inv_m = c[INV_M]
    dx[0] = (r00 * fx + r01 * fy + r02 * fz) * inv_m
    dx[1] = (r10 * fx + r11 * fy + r12 * fz) * inv_m
    dx[2] = (r20 * fx + r21 * fy + r22 * fz) * inv_m + c[G]
    dx[3] = 0.5 * (-qx * pr - qy * qr - qz * rr)
    dx[4] = 0.5 * (qw * pr + qy * rr - qz * qr)
    dx[5] = 0.5 * (qw * qr + qz * pr - qx * rr)
    dx[6] = 0.5 * (qw * rr + qx * qr - qy * pr)
    dx[7] = (mx + c[KP] * qr * rr) * c[INV_IXX]
    dx[8] = (my + c[KQ] * pr * rr) * c[INV_IYY]
    dx[9] = (mz + c[KR] * pr * qr) * c[INV_IZZ]
    dx[10] = a1s_dot
    dx[11] = b1s_dot
    return out[8], out[9]


# ----------------------------------------------------------------------------------------------- entry points
_F = types.float64
_B = types.boolean
_V2 = types.UniTuple(_F, 2)
_V3 = types.UniTuple(_F, 3)
_V4 = types.UniTuple(_F, 4)
_C = types.Array(_F, 1, "C")
# state fields in RotorcraftState's order but on_ground: position, velocity, attitude, rates, flapping, inflows
_STATE = (_V3, _V3, _V4, _V3, _V2, _F, _F)
_CONTROLS = (_F, _F, _F, _F)  # lateral, longitudinal, tail pitch, collective (raw: sanitized inside)
_STATE_OUT = types.Tuple((_V3, _V3, _V4, _V3, _V2, _F, _B, _F))  # RotorcraftState's fields in order


@njit(_STATE_OUT(_C, *_STATE, _B, _F, *_CONTROLS, _F, types.int64, _V3), cache=True)
def step(
    c: np.ndarray, pos: tuple, vel: tuple, att: tuple, rates: tuple, flap: tuple, inflow_m_s: float,
    tail_inflow_m_s: float, on_ground: bool, ground: float, lat: float, lon: float, ped: float, col: float,
    dt_s: float, n_sub: int, wind: tuple,
) -> tuple:  # fmt: skip
    """SmallHelicopter.step after the dt check: n_sub RK4 sub-steps of dt_s / n_sub; RotorcraftState's fields."""
    th0, th_lat, th_lon, th_tr = _blade_pitch(c, lat, lon, ped, col)
    wn, we, wd = wind
    pn, pe, pd = pos
    work = np.empty((8, 12))
    x, x2, x3, x4, k1, k2, k3, k4 = work[0], work[1], work[2], work[3], work[4], work[5], work[6], work[7]
    # A stale on_ground flag high above the ground does not glue the vehicle to the air.
    contact = on_ground and pd >= ground - 1e-3
    if contact:  # start from rest on the ground: the skids hold it level, still, at ground height
        pd = ground
        x[:] = 0.0
        x[3], x[4], x[5], x[6] = _level_quat(att[0], att[1], att[2], att[3])
    else:
        x[0], x[1], x[2] = vel
        x[3], x[4], x[5], x[6] = att
        x[7], x[8], x[9] = rates
    x[10], x[11] = flap
    lam = inflow_m_s / c[VT]
    lam_t = tail_inflow_m_s / c[VT_T]

    h = dt_s / n_sub
    h2, h6 = 0.5 * h, h / 6.0
    for _ in range(n_sub):
        lam, lam_t = _deriv(c, x, k1, lam, lam_t, th0, th_lat, th_lon, th_tr, wn, we, wd)
        for i in range(12):
            x2[i] = x[i] + h2 * k1[i]
        lam, lam_t = _deriv(c, x2, k2, lam, lam_t, th0, th_lat, th_lon, th_tr, wn, we, wd)
        for i in range(12):
            x3[i] = x[i] + h2 * k2[i]
        lam, lam_t = _deriv(c, x3, k3, lam, lam_t, th0, th_lat, th_lon, th_tr, wn, we, wd)
        for i in range(12):
            x4[i] = x[i] + h * k3[i]
        lam, lam_t = _deriv(c, x4, k4, lam, lam_t, th0, th_lat, th_lon, th_tr, wn, we, wd)
        # Position from the stage velocities (its derivative), the rest from the stage derivatives
        pn += h6 * (x[0] + 2.0 * (x2[0] + x3[0]) + x4[0])
        pe += h6 * (x[1] + 2.0 * (x2[1] + x3[1]) + x4[1])
        pd += h6 * (x[2] + 2.0 * (x2[2] + x3[2]) + x4[2])
        for i in range(12):
            x[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        inv_norm = 1.0 / _sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
        x[3] *= inv_norm
        x[4] *= inv_norm
        x[5] *= inv_norm
        x[6] *= inv_norm

    inflow, tail_inflow = lam * c[VT], lam_t * c[VT_T]
    flapping = (x[10], x[11])
    if pd >= ground:  # stayed on (or came down to) the ground: no sinking, bouncing or sliding
        if contact:  # held by the skids: where it was, heading where it was (no creep from sub-step motion)
            pn, pe = pos[0], pos[1]
            attitude = _level_quat(att[0], att[1], att[2], att[3])
        else:  # touchdown: the skids level it and stop it
            attitude = _level_quat(x[3], x[4], x[5], x[6])
        return (pn, pe, ground), (0.0, 0.0, 0.0), attitude, (0.0, 0.0, 0.0), flapping, inflow, True, tail_inflow
    return (
        (pn, pe, pd), (x[0], x[1], x[2]), (x[3], x[4], x[5], x[6]), (x[7], x[8], x[9]), flapping, inflow, False,
        tail_inflow,
    )  # fmt: skip


@njit(cache=True)
def _evaluate(
    c: np.ndarray, vel: tuple, att: tuple, rates: tuple, flap: tuple, inflow_m_s: float, tail_inflow_m_s: float,
    lat: float, lon: float, ped: float, col: float, wind: tuple,
):  # fmt: skip  # noqa: ANN202
    """_aero at a state in a wind, the inflows warm-started from the state's."""
    th0, th_lat, th_lon, th_tr = _blade_pitch(c, lat, lon, ped, col)
    (vn, ve, vd), (wn, we, wd) = vel, wind
    qw, qx, qy, qz = att
    u, v, w = _ned_to_body(qw, qx, qy, qz, vn - wn, ve - we, vd - wd)
    pr, qr, rr = rates
    return _aero(
        c, u, v, w, pr, qr, rr, flap[0], flap[1], inflow_m_s / c[VT], tail_inflow_m_s / c[VT_T],
        th0, th_lat, th_lon, th_tr,
    )  # fmt: skip


_LOADS_OUT = types.Tuple((_F, _F, _F, _F, _F, _F, _V3, _V3, _V3, _V2))  # HeliLoads' fields in order


@njit(_LOADS_OUT(_C, *_STATE, *_CONTROLS, _V3), cache=True)
def loads(
    c: np.ndarray, pos: tuple, vel: tuple, att: tuple, rates: tuple, flap: tuple, inflow_m_s: float,
    tail_inflow_m_s: float, lat: float, lon: float, ped: float, col: float, wind: tuple,
) -> tuple:  # fmt: skip
    """SmallHelicopter.loads: HeliLoads' fields (pos is not used; it is there for one argument list)."""
    out = _evaluate(c, vel, att, rates, flap, inflow_m_s, tail_inflow_m_s, lat, lon, ped, col, wind)
    return (
        out[10], out[11], out[12], out[13], out[8] * c[VT], out[9] * c[VT_T], (out[0], out[1], out[2]),
        (out[14], out[15], out[16]), (out[3], out[4], out[5]), (out[6], out[7]),
    )  # fmt: skip


@njit(_V3(_C, *_STATE, _B, _F, *_CONTROLS, _V3), cache=True)
def specific_force(
    c: np.ndarray, pos: tuple, vel: tuple, att: tuple, rates: tuple, flap: tuple, inflow_m_s: float,
    tail_inflow_m_s: float, on_ground: bool, ground: float, lat: float, lon: float, ped: float, col: float,
    wind: tuple,
) -> tuple:  # fmt: skip
    """SmallHelicopter.specific_force_frd_m_s2: (total force - gravity) / m in body axes, ground reaction included."""
    out = _evaluate(c, vel, att, rates, flap, inflow_m_s, tail_inflow_m_s, lat, lon, ped, col, wind)
    inv_m = c[INV_M]
    fx, fy, fz = out[0] * inv_m, out[1] * inv_m, out[2] * inv_m
    if on_ground and pos[2] >= ground - 1e-3:  # in contact (as in step)
        qw, qx, qy, qz = att
        r20, r21, r22 = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
        if r20 * fx + r21 * fy + r22 * fz + c[G] >= 0.0:  # the rotor does not lift it: the ground holds it
            gx, gy, gz = _ned_to_body(qw, qx, qy, qz, 0.0, 0.0, c[G])
            return (-gx, -gy, -gz)
    return (fx, fy, fz)


@njit(types.UniTuple(_F, 15)(_C, *_STATE, *_CONTROLS), cache=True)
def airborne_derivative(
    c: np.ndarray, pos: tuple, vel: tuple, att: tuple, rates: tuple, flap: tuple, inflow_m_s: float,
    tail_inflow_m_s: float, lat: float, lon: float, ped: float, col: float,
) -> tuple:  # fmt: skip
    """SmallHelicopter.airborne_derivative: d/dt of (n, e, d, vn, ve, vd, qw, qx, qy, qz, p, q, r, a1s, b1s)."""
    th0, th_lat, th_lon, th_tr = _blade_pitch(c, lat, lon, ped, col)
    x = np.empty(12)
    dx = np.empty(12)
    x[0], x[1], x[2] = vel
    x[3], x[4], x[5], x[6] = att
    x[7], x[8], x[9] = rates
    x[10], x[11] = flap
    _deriv(c, x, dx, inflow_m_s / c[VT], tail_inflow_m_s / c[VT_T], th0, th_lat, th_lon, th_tr, 0.0, 0.0, 0.0)
    return (
        vel[0], vel[1], vel[2], dx[0], dx[1], dx[2], dx[3], dx[4], dx[5], dx[6], dx[7], dx[8], dx[9], dx[10], dx[11],
    )  # fmt: skip
