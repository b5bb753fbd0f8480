"""Minimum-complexity small-helicopter model (paper section 3, eq. 3-11; Heffley & Mnich; Gavrilets' X-Cell 60).

The equations run as numba kernels (plant/dynamics/heli_kernel.py), one compiled call per step; they give the same
floats, bit for bit, as the pure-Python model they were written from (plant/dynamics/heli_reference.py, kept as the
tests' reference). See docs/plant-model.md, "Cost".

Conventions: NED local frame, FRD body frame, quaternion scalar-first body -> NED. Forces are computed in body axes;
the translational equation is integrated in NED, which is eq. 3/5 rotated (the omega x V term disappears in an
inertial frame), the rotational one in body axes (eq. 4/5).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from plant.dynamics.params import HeliParams
from plant.dynamics.state import CALM, RotorControls, RotorcraftState, Vec3


@dataclass(frozen=True, slots=True)
class HeliLoads:
    """Forces and moments at one state (diagnostics; the same code path the integrator uses)."""

    main_rotor_thrust_n: float
    main_rotor_torque_n_m: float
    tail_rotor_thrust_n: float  # + pushes the tail left, yawing the nose right
    tail_rotor_torque_n_m: float
    inflow_m_s: float  # converged main-rotor induced velocity, + down
    tail_inflow_m_s: float
    aero_force_frd_n: Vec3  # everything but gravity and the ground
    fuselage_force_frd_n: Vec3  # eq. 11 alone; in hover its z is the download of the rotor wake on the fuselage
    moment_frd_n_m: Vec3
    flapping_rate_rad_s: tuple[float, float]  # d/dt of (a1s, b1s)


def yaw_rad(q: Sequence[float]) -> float:
    """Heading of a body -> NED quaternion (3-2-1 Euler yaw)."""
    qw, qx, qy, qz = q
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def rotate_ned_to_body(q: Sequence[float], vec: Sequence[float]) -> Vec3:
    """Rotate an NED vector into body axes (R^T vec)."""
    qw, qx, qy, qz = q
    vn, ve, vd = vec
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (
        (1.0 - 2.0 * (yy + zz)) * vn + 2.0 * (xy + wz) * ve + 2.0 * (xz - wy) * vd,
        2.0 * (xy - wz) * vn + (1.0 - 2.0 * (xx + zz)) * ve + 2.0 * (yz + wx) * vd,
        2.0 * (xz + wy) * vn + 2.0 * (yz - wx) * ve + (1.0 - 2.0 * (xx + yy)) * vd,
    )


class SmallHelicopter:
    """The custom 6-DoF model behind the `Dynamics` protocol. Immutable after construction; `step` is pure.

    ground_z_ned_m: the ground plane's z (NED, + down) in the local frame; 0 = home level.
    max_substep_s: RK4 sub-step bound; the outer 4 ms step is one sub-step (rotor-body modes are ~20 rad/s).
    The numerics are compiled kernels (plant/dynamics/heli_kernel.py), bit for bit the pure-Python
    plant/dynamics/heli_reference.py; this class validates dt and builds the frozen states.
    """

    __slots__ = ("params", "ground_z_ned_m", "max_substep_s", "_c", "_g", "_step", "_sf", "_loads", "_deriv")

    def __init__(
        self,
        params: HeliParams | None = None,
        ground_z_ned_m: float = 0.0,
        max_substep_s: float = 0.005,
        inflow_tol: float = 1e-11,
        inflow_max_iter: int = 30,
    ) -> None:
        self.params = params if params is not None else HeliParams()
        self.ground_z_ned_m = float(ground_z_ned_m)
        self.max_substep_s = float(max_substep_s)
        # Imported here, not at the top: numba and the kernels' cache load take ~0.4 s of CPU, which a process that
        # imports plant.dynamics only for its types, yaw_rad or rotate_ned_to_body need not pay.
        from plant.dynamics import heli_kernel

        self._c = heli_kernel.pack_constants(self.params, inflow_tol, inflow_max_iter)
        self._g = self.params.gravity_m_s2
        self._step, self._sf = heli_kernel.step, heli_kernel.specific_force
        self._loads, self._deriv = heli_kernel.loads, heli_kernel.airborne_derivative

    @property
    def vehicle_radius_m(self) -> float:
        return self.params.vehicle_radius_m

    @property
    def makes_turbulence(self) -> bool:
        return False  # the wind it is given is all the air does (plant/wind.py makes the turbulence)

    # ----------------------------------------------------------------------------------------------- stepping
    def step(
        self, state: RotorcraftState, controls: RotorControls, dt_s: float, wind_ned_m_s: Vec3 = CALM
    ) -> RotorcraftState:
        """Advance by dt_s with the controls and the wind held (zero-order hold). Pure: returns a new state.

        Controls are sanitized inside (NaN -> neutral, clamped to [-1, 1]), as `sanitize_controls` does.
        """
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            if dt_s == 0.0:
                return state
            raise ValueError(f"dt_s must be positive and finite, got {dt_s!r}")
        n_sub = max(1, math.ceil(dt_s / self.max_substep_s - 1e-9))
        s, u = state, controls
        try:
            out = self._step(
                self._c, s.position_ned_m, s.velocity_ned_m_s, s.attitude_q, s.body_rates_frd_rad_s, s.flapping_rad,
                s.inflow_m_s, s.tail_inflow_m_s, s.on_ground, self.ground_z_ned_m, u.lateral_cyclic,
                u.longitudinal_cyclic, u.tail_pitch, u.collective, dt_s, n_sub, wind_ned_m_s,
            )  # fmt: skip
        except TypeError:  # not tuples of numbers (lists, arrays): the same values as float tuples
            out = self._step(
                self._c, *_state_args(s), bool(s.on_ground), self.ground_z_ned_m, *_control_args(u), float(dt_s), n_sub,
                _floats(wind_ned_m_s, 3),
            )  # fmt: skip
        return RotorcraftState(*out)

    def _in_contact(self, state: RotorcraftState) -> bool:
        # A stale on_ground flag high above the ground does not glue the vehicle to the air (as in the kernels).
        return state.on_ground and state.position_ned_m[2] >= self.ground_z_ned_m - 1e-3

    # ----------------------------------------------------------------------------------------------- outputs
    def specific_force_frd_m_s2(
        self, state: RotorcraftState, controls: RotorControls, wind_ned_m_s: Vec3 = CALM
    ) -> Vec3:
        """What an ideal accelerometer at the CG reads: (total force - gravity) / m in body axes.

        Resting on the ground (the rotor does not lift it) the ground reaction cancels gravity: (0, 0, -g) when level.
        """
        s, u = state, controls
        try:
            return self._sf(
                self._c, s.position_ned_m, s.velocity_ned_m_s, s.attitude_q, s.body_rates_frd_rad_s, s.flapping_rad,
                s.inflow_m_s, s.tail_inflow_m_s, s.on_ground, self.ground_z_ned_m, u.lateral_cyclic,
                u.longitudinal_cyclic, u.tail_pitch, u.collective, wind_ned_m_s,
            )  # fmt: skip
        except TypeError:
            return self._sf(
                self._c, *_state_args(s), bool(s.on_ground), self.ground_z_ned_m, *_control_args(u),
                _floats(wind_ned_m_s, 3),
            )  # fmt: skip

    def _deriv_down_accel(self, state: RotorcraftState, fx: float, fy: float, fz: float) -> float:
        """NED down acceleration of the free body from the specific force: > 0 means the rotor does not lift it."""
        qw, qx, qy, qz = state.attitude_q
        r20, r21, r22 = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
        return r20 * fx + r21 * fy + r22 * fz + self._g

    def loads(self, state: RotorcraftState, controls: RotorControls, wind_ned_m_s: Vec3 = CALM) -> HeliLoads:
        """Forces and moments at this state in this wind (inflows converged from the state's warm start)."""
        s, u = state, controls
        try:
            out = self._loads(
                self._c, s.position_ned_m, s.velocity_ned_m_s, s.attitude_q, s.body_rates_frd_rad_s, s.flapping_rad,
                s.inflow_m_s, s.tail_inflow_m_s, u.lateral_cyclic, u.longitudinal_cyclic, u.tail_pitch, u.collective,
                wind_ned_m_s,
            )  # fmt: skip
        except TypeError:
            out = self._loads(self._c, *_state_args(s), *_control_args(u), _floats(wind_ned_m_s, 3))
        return HeliLoads(*out)

    def rotor_thrust_n(self, state: RotorcraftState, controls: RotorControls) -> float:
        return self.loads(state, controls).main_rotor_thrust_n

    def airborne_derivative(self, state: RotorcraftState, controls: RotorControls) -> tuple[float, ...]:
        """d/dt of (n, e, d, vn, ve, vd, qw, qx, qy, qz, p, q, r, a1s, b1s), ground ignored (trim, linearization)."""
        s, u = state, controls
        try:
            return self._deriv(
                self._c, s.position_ned_m, s.velocity_ned_m_s, s.attitude_q, s.body_rates_frd_rad_s, s.flapping_rad,
                s.inflow_m_s, s.tail_inflow_m_s, u.lateral_cyclic, u.longitudinal_cyclic, u.tail_pitch, u.collective,
            )  # fmt: skip
        except TypeError:
            return self._deriv(self._c, *_state_args(s), *_control_args(u))


def _floats(values: Sequence[float], n: int) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if len(out) != n:
        raise ValueError(f"expected {n} numbers, got {len(out)}")
    return out


def _state_args(s: RotorcraftState) -> tuple:
    """The kernels' state arguments but on_ground, as float tuples (the slow path for lists, arrays, odd types)."""
    return (
        _floats(s.position_ned_m, 3), _floats(s.velocity_ned_m_s, 3), _floats(s.attitude_q, 4),
        _floats(s.body_rates_frd_rad_s, 3), _floats(s.flapping_rad, 2), float(s.inflow_m_s), float(s.tail_inflow_m_s),
    )  # fmt: skip


def _control_args(u: RotorControls) -> tuple[float, float, float, float]:
    return float(u.lateral_cyclic), float(u.longitudinal_cyclic), float(u.tail_pitch), float(u.collective)
