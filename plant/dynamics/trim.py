"""Hover trim and finite-difference linearization of the custom model (for the gain-design tool).

numpy/scipy live here, off the stepping path.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from plant.dynamics.heli import SmallHelicopter
from plant.dynamics.params import HeliParams
from plant.dynamics.state import RotorControls, RotorcraftState

# Ordering of linearize()'s A and B: NED position, body velocity, 3-2-1 Euler angles, body rates, flapping.
STATE_NAMES: tuple[str, ...] = (
    "n_m", "e_m", "d_m", "u_m_s", "v_m_s", "w_m_s", "roll_rad", "pitch_rad", "yaw_rad",
    "p_rad_s", "q_rad_s", "r_rad_s", "a1s_rad", "b1s_rad",
)  # fmt: skip
INPUT_NAMES: tuple[str, ...] = ("lateral_cyclic", "longitudinal_cyclic", "tail_pitch", "collective")


def _precise(params: HeliParams | None, ground_z_ned_m: float = 0.0) -> SmallHelicopter:
    """A twin of the model with the inflow iterated to round-off, so finite differences see no iteration noise."""
    return SmallHelicopter(params, ground_z_ned_m, inflow_tol=1e-14, inflow_max_iter=200)


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float, float]:
    """Body -> NED quaternion (scalar first) of 3-2-1 (yaw, pitch, roll) Euler angles."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """3-2-1 (roll, pitch, yaw) of a body -> NED quaternion."""
    qw, qx, qy, qz = q
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (qw * qy - qz * qx))))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def _hover_state(model: SmallHelicopter, z: np.ndarray, altitude_m: float, yaw_rad: float) -> RotorcraftState:
    roll, pitch, a1s, b1s = float(z[4]), float(z[5]), float(z[6]), float(z[7])
    return RotorcraftState(
        position_ned_m=(0.0, 0.0, model.ground_z_ned_m - altitude_m),
        attitude_q=quat_from_euler(roll, pitch, yaw_rad),
        flapping_rad=(a1s, b1s),
        inflow_m_s=4.0,
        on_ground=False,
        tail_inflow_m_s=7.0,
    )


def hover_trim(
    params: HeliParams | None = None, altitude_m: float = 10.0, yaw_rad: float = 0.0
) -> tuple[RotorControls, RotorcraftState]:
    """Controls and state of a steady hover out of ground: all accelerations and flapping rates zero.

    Unknowns: collective, both cyclics, tail pitch, roll, pitch, a1s, b1s (8); equations: the NED accelerations,
    the angular accelerations and the two flapping rates (8). The returned state carries the converged inflows.
    """
    model = _precise(params)

    def controls_of(z: np.ndarray) -> RotorControls:
        return RotorControls(float(z[0]), float(z[1]), float(z[2]), float(z[3]))

    def residual(z: np.ndarray) -> np.ndarray:
        d = model.airborne_derivative(_hover_state(model, z, altitude_m, yaw_rad), controls_of(z))
        return np.array([d[3], d[4], d[5], d[10], d[11], d[12], d[13], d[14]])

    z0 = np.array([0.2, 0.0, 0.2, 0.2, 0.0, 0.0, 0.0, 0.0])
    sol = least_squares(residual, z0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    worst = float(np.max(np.abs(residual(sol.x))))
    if worst > 1e-9:
        raise RuntimeError(f"hover trim did not converge: largest residual {worst:.3g}")
    controls = controls_of(sol.x)
    if max(abs(controls.lateral_cyclic), abs(controls.longitudinal_cyclic), abs(controls.tail_pitch),
           abs(controls.collective)) > 1.0:  # fmt: skip
        raise RuntimeError(f"hover trim needs controls out of range: {controls}")
    state = _hover_state(model, sol.x, altitude_m, yaw_rad)
    loads = model.loads(state, controls)
    state = RotorcraftState(
        position_ned_m=state.position_ned_m,
        attitude_q=state.attitude_q,
        flapping_rad=state.flapping_rad,
        inflow_m_s=loads.inflow_m_s,
        on_ground=False,
        tail_inflow_m_s=loads.tail_inflow_m_s,
    )
    return controls, state


def _state_vector(state: RotorcraftState) -> np.ndarray:
    qw, qx, qy, qz = state.attitude_q
    vn, ve, vd = state.velocity_ned_m_s
    # body velocity = R^T v_ned
    r = _rotation(state.attitude_q)
    uvw = r.T @ np.array([vn, ve, vd])
    return np.array(
        [*state.position_ned_m, *uvw, *euler_from_quat((qw, qx, qy, qz)), *state.body_rates_frd_rad_s,
         *state.flapping_rad]
    )  # fmt: skip


def _rotation(q: tuple[float, float, float, float]) -> np.ndarray:
    qw, qx, qy, qz = q
    return np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
            [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
            [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )


def _state_from_vector(x: np.ndarray, like: RotorcraftState) -> RotorcraftState:
    q = quat_from_euler(float(x[6]), float(x[7]), float(x[8]))
    v_ned = _rotation(q) @ x[3:6]
    return RotorcraftState(
        position_ned_m=(float(x[0]), float(x[1]), float(x[2])),
        velocity_ned_m_s=(float(v_ned[0]), float(v_ned[1]), float(v_ned[2])),
        attitude_q=q,
        body_rates_frd_rad_s=(float(x[9]), float(x[10]), float(x[11])),
        flapping_rad=(float(x[12]), float(x[13])),
        inflow_m_s=like.inflow_m_s,
        on_ground=False,
        tail_inflow_m_s=like.tail_inflow_m_s,
    )


def _xdot(model: SmallHelicopter, x: np.ndarray, u: np.ndarray, like: RotorcraftState) -> np.ndarray:
    """Continuous-time derivative in the STATE_NAMES coordinates (airborne: the ground is ignored)."""
    s = _state_from_vector(x, like)
    d = model.airborne_derivative(s, RotorControls(float(u[0]), float(u[1]), float(u[2]), float(u[3])))
    r = _rotation(s.attitude_q)
    omega = x[9:12]
    uvw = x[3:6]
    uvw_dot = r.T @ np.array(d[3:6]) - np.cross(omega, uvw)  # d/dt (R^T v) = R^T a - omega x v_body
    roll, pitch = x[6], x[7]
    p, q, rr = omega
    euler_dot = [
        p + (q * math.sin(roll) + rr * math.cos(roll)) * math.tan(pitch),
        q * math.cos(roll) - rr * math.sin(roll),
        (q * math.sin(roll) + rr * math.cos(roll)) / math.cos(pitch),
    ]
    return np.array([*d[0:3], *uvw_dot, *euler_dot, *d[10:15]])


def linearize(
    model: SmallHelicopter, state: RotorcraftState, controls: RotorControls, eps: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time A (14x14) and B (14x4) by central differences: x_dot ~ A dx + B du around (state, controls).

    Coordinates: STATE_NAMES and INPUT_NAMES (normalized inputs). Inflows are quasi-static (solved at each point).
    """
    model = _precise(model.params, model.ground_z_ned_m)
    x0 = _state_vector(state)
    u0 = np.array([controls.lateral_cyclic, controls.longitudinal_cyclic, controls.tail_pitch, controls.collective])
    n, m = x0.size, u0.size
    a = np.zeros((n, n))
    b = np.zeros((n, m))
    for i in range(n):
        dx = np.zeros(n)
        dx[i] = eps
        a[:, i] = (_xdot(model, x0 + dx, u0, state) - _xdot(model, x0 - dx, u0, state)) / (2 * eps)
    for j in range(m):
        du = np.zeros(m)
        du[j] = eps
        b[:, j] = (_xdot(model, x0, u0 + du, state) - _xdot(model, x0, u0 - du, state)) / (2 * eps)
    return a, b
