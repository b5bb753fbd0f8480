"""The pure-Python model as it was before the numba kernel (commit 001dad4): the bit-for-bit reference.

`ReferenceHelicopter` is that commit's `SmallHelicopter` unchanged but for its name and for `HeliLoads`, which it
imports from plant/dynamics/heli.py so both return the same class (with the helpers `yaw_rad` and
`rotate_ned_to_body`, which both use as they are). Nothing in the plant uses it:
tests/plant/test_heli_kernel.py compares the compiled kernel (plant/dynamics/heli_kernel.py) against it float for
float, and `tools/bench_plant.py --reference` times it. A change of the model's equations goes into both files.

Written with Python floats and the math module on purpose: one vehicle's 3-vectors as numpy arrays would cost
about 1 us per call and make an RK4 step ~15x slower (see docs/plant-model.md, "Cost").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from plant.dynamics.controls import sanitize_controls
from plant.dynamics.heli import HeliLoads, rotate_ned_to_body, yaw_rad  # shared, not part of the model
from plant.dynamics.params import HeliParams, blade_pitch_rad
from plant.dynamics.state import CALM, RotorControls, RotorcraftState, Vec3

_sqrt = math.sqrt

# The 12 integrated non-position states, in this order, are what the derivative sees:
# vn, ve, vd, qw, qx, qy, qz, p, q, r, a1s, b1s.
_DerivOut = tuple[tuple[float, ...], float, float]
_AeroOut = tuple[float, ...]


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


def _make_functions(
    p: HeliParams, inflow_tol: float, inflow_max_iter: int
) -> tuple[Callable[..., _AeroOut], Callable[..., _DerivOut]]:
    """Bind the airframe's constants into closures (free variables are cheaper than attribute look-ups)."""
    rho = p.air_density_kg_m3
    g = p.gravity_m_s2
    inv_m = 1.0 / p.mass_kg
    ixx, iyy, izz = p.ixx_kg_m2, p.iyy_kg_m2, p.izz_kg_m2
    kp, kq, kr = (iyy - izz) / ixx, (izz - ixx) / iyy, (ixx - iyy) / izz
    inv_ixx, inv_iyy, inv_izz = 1.0 / ixx, 1.0 / iyy, 1.0 / izz

    radius = p.main_rotor_radius_m
    vt = p.main_rotor_speed_rad_s * radius  # tip speed Omega R
    inv_vt = 1.0 / vt
    inv_vt2 = inv_vt * inv_vt
    sigma = p.main_rotor_blades * p.main_rotor_chord_m / (math.pi * radius)  # solidity
    a_sigma = p.main_rotor_lift_slope_per_rad * sigma
    k_ct = 0.5 * a_sigma
    thrust_scale = rho * math.pi * radius * radius * vt * vt  # N per unit C_T
    torque_scale = thrust_scale * radius
    cq_profile = sigma * p.main_rotor_cd0 / 8.0
    inv_2eta = 1.0 / (2.0 * p.wake_contraction_eta_w)
    k_beta = p.hub_stiffness_n_m_rad
    h_mr = p.hub_height_m

    inv_tau = 1.0 / p.flapping_tau_s
    a_lon = p.longitudinal_cyclic_gain_rad_rad
    b_lat = p.lateral_cyclic_gain_rad_rad
    k_mu2 = 2.0 * p.flap_speed_scale_k_mu
    k_mu16 = 16.0 * p.flap_speed_scale_k_mu

    r_tr = p.tail_rotor_radius_m
    vt_t = p.tail_gear_ratio * p.main_rotor_speed_rad_s * r_tr
    inv_vt_t = 1.0 / vt_t
    inv_vt_t2 = inv_vt_t * inv_vt_t
    sigma_t = p.tail_rotor_blades * p.tail_rotor_chord_m / (math.pi * r_tr)
    k_ct_t = 0.5 * p.tail_rotor_lift_slope_per_rad * sigma_t
    thrust_scale_t = rho * math.pi * r_tr * r_tr * vt_t * vt_t
    torque_scale_t = thrust_scale_t * r_tr
    cq_profile_t = sigma_t * p.tail_rotor_cd0 / 8.0
    l_tr, h_tr = p.tail_arm_m, p.tail_height_m

    half_rho = 0.5 * rho
    s_x, s_y, s_z = p.fuselage_area_x_m2, p.fuselage_area_y_m2, p.fuselage_area_z_m2
    tol, n_it = inflow_tol, inflow_max_iter
    third, seven_thirds, four_thirds = 1.0 / 3.0, 7.0 / 3.0, 4.0 / 3.0

    def aero(
        u: float, v: float, w: float, pr: float, qr: float, rr: float, a1s: float, b1s: float,
        lam: float, lam_t: float, th0: float, th_lat: float, th_lon: float, th_tr: float,
    ) -> _AeroOut:  # fmt: skip
        """Body forces and moments without gravity, flapping rates, converged inflows (nondimensional).

        (u, v, w) is the body velocity through the air (ground velocity minus wind), as everything below uses it.
        """
        # Main rotor thrust and torque, eq. 6-7
        mu2 = (u * u + v * v) * inv_vt2
        muz = w * inv_vt
        lam, ct = _solve_inflow(lam, mu2, muz, (third + 0.5 * mu2) * th0, k_ct, inv_2eta, tol, n_it)
        thrust = thrust_scale * ct
        torque = torque_scale * (cq_profile * (1.0 + seven_thirds * mu2) + (lam - muz) * ct)

        # Tip-path-plane flapping, eq. 8: blow-back from speed, rate lag (-tau q, -tau p), cyclic input
        da_dmu = k_mu2 * (four_thirds * th0 - lam)
        if mu2 > 0.0:
            mu = _sqrt(mu2)
            da_dmuz = k_mu16 * mu2 / ((1.0 - 0.5 * mu2) * (8.0 * mu + a_sigma))
            if u < 0.0:
                da_dmuz = -da_dmuz
        else:
            da_dmuz = 0.0
        a1s_dot = (-a1s + da_dmu * u * inv_vt + da_dmuz * muz + a_lon * th_lon) * inv_tau - qr
        b1s_dot = (-b1s - da_dmu * v * inv_vt + b_lat * th_lat) * inv_tau - pr

        # Tail rotor, eq. 9-10: the same blade-element/momentum pair, axial velocity v_TR = v - l r + h p
        v_tr = v - l_tr * rr + h_tr * pr
        u_tr = u - h_tr * qr
        w_tr = w + l_tr * qr
        mu2_t = (u_tr * u_tr + w_tr * w_tr) * inv_vt_t2
        muz_t = v_tr * inv_vt_t
        lam_t, ct_t = _solve_inflow(lam_t, mu2_t, muz_t, (third + 0.5 * mu2_t) * th_tr, k_ct_t, 0.5, tol, n_it)
        thrust_t = thrust_scale_t * ct_t
        torque_t = torque_scale_t * (cq_profile_t * (1.0 + seven_thirds * mu2_t) + (lam_t - muz_t) * ct_t)

        # Fuselage drag in the downwash, eq. 11
        wd = w - lam * vt
        kf = -half_rho * _sqrt(u * u + v * v + wd * wd)

        xf, yf, zf = kf * s_x * u, kf * s_y * v, kf * s_z * wd

        fx = -thrust * a1s + xf
        fy = thrust * b1s - thrust_t + yf
        fz = -thrust + zf
        k_hub = k_beta + thrust * h_mr  # hub spring plus thrust offset above the CG
        mx = k_hub * b1s - h_tr * thrust_t
        my = k_hub * a1s - torque_t  # tail spins top blade aft: its reaction pitches nose down
        mz = l_tr * thrust_t - torque  # clockwise main rotor: reaction yaws nose left
        return fx, fy, fz, mx, my, mz, a1s_dot, b1s_dot, lam, lam_t, thrust, torque, thrust_t, torque_t, xf, yf, zf

    def deriv(
        x: Sequence[float], lam: float, lam_t: float, th0: float, th_lat: float, th_lon: float, th_tr: float,
        wind_n: float = 0.0, wind_e: float = 0.0, wind_d: float = 0.0,
    ) -> _DerivOut:  # fmt: skip
        """d/dt of (vn, ve, vd, qw, qx, qy, qz, p, q, r, a1s, b1s), airborne; also the converged inflows.

        wind_*: the air mass's NED velocity; the aerodynamics see the body velocity through the air.
        """
        vn, ve, vd, qw, qx, qy, qz, pr, qr, rr, a1s, b1s = x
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
        fx, fy, fz, mx, my, mz, a1s_dot, b1s_dot, lam, lam_t, *_ = aero(
            u, v, w, pr, qr, rr, a1s, b1s, lam, lam_t, th0, th_lat, th_lon, th_tr
        )
        return (
            (
                (r00 * fx + r01 * fy + r02 * fz) * inv_m,
                (r10 * fx + r11 * fy + r12 * fz) * inv_m,
                (r20 * fx + r21 * fy + r22 * fz) * inv_m + g,
                0.5 * (-qx * pr - qy * qr - qz * rr),
                0.5 * (qw * pr + qy * rr - qz * qr),
                0.5 * (qw * qr + qz * pr - qx * rr),
                0.5 * (qw * rr + qx * qr - qy * pr),
                (mx + kp * qr * rr) * inv_ixx,
                (my + kq * pr * rr) * inv_iyy,
                (mz + kr * pr * qr) * inv_izz,
                a1s_dot,
                b1s_dot,
            ),
            lam,
            lam_t,
        )

    return aero, deriv


def _level_quat(q: Sequence[float]) -> tuple[float, float, float, float]:
    half = 0.5 * yaw_rad(q)
    return (math.cos(half), 0.0, 0.0, math.sin(half))


class ReferenceHelicopter:
    """The custom 6-DoF model as pure Python (001dad4's SmallHelicopter). Immutable after construction; `step` is pure.

    ground_z_ned_m: the ground plane's z (NED, + down) in the local frame; 0 = home level.
    max_substep_s: RK4 sub-step bound; the outer 4 ms step is one sub-step (rotor-body modes are ~20 rad/s).
    """

    __slots__ = ("params", "ground_z_ned_m", "max_substep_s", "_aero", "_deriv", "_vt", "_vt_t", "_g")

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
        self._aero, self._deriv = _make_functions(self.params, inflow_tol, inflow_max_iter)
        self._vt = self.params.main_rotor_speed_rad_s * self.params.main_rotor_radius_m
        self._vt_t = self.params.tail_gear_ratio * self.params.main_rotor_speed_rad_s * self.params.tail_rotor_radius_m
        self._g = self.params.gravity_m_s2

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
        """Advance by dt_s with the controls and the wind held (zero-order hold). Pure: returns a new state."""
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            if dt_s == 0.0:
                return state
            raise ValueError(f"dt_s must be positive and finite, got {dt_s!r}")
        controls, _ = sanitize_controls(controls)
        th0, th_lat, th_lon, th_tr = blade_pitch_rad(self.params, controls)
        wn, we, wd = wind_ned_m_s
        deriv = self._deriv
        ground = self.ground_z_ned_m

        pn, pe, pd = state.position_ned_m
        contact = self._in_contact(state)
        if contact:  # start from rest on the ground: the skids hold it level, still, at ground height
            pd = ground
            x = [0.0, 0.0, 0.0, *_level_quat(state.attitude_q), 0.0, 0.0, 0.0, *state.flapping_rad]
        else:
            x = [*state.velocity_ned_m_s, *state.attitude_q, *state.body_rates_frd_rad_s, *state.flapping_rad]
        lam = state.inflow_m_s / self._vt
        lam_t = state.tail_inflow_m_s / self._vt_t

        n_sub = max(1, math.ceil(dt_s / self.max_substep_s - 1e-9))
        h = dt_s / n_sub
        h2, h6 = 0.5 * h, h / 6.0
        for _ in range(n_sub):
            k1, lam, lam_t = deriv(x, lam, lam_t, th0, th_lat, th_lon, th_tr, wn, we, wd)
            x2 = [a + h2 * b for a, b in zip(x, k1, strict=True)]
            k2, lam, lam_t = deriv(x2, lam, lam_t, th0, th_lat, th_lon, th_tr, wn, we, wd)
            x3 = [a + h2 * b for a, b in zip(x, k2, strict=True)]
            k3, lam, lam_t = deriv(x3, lam, lam_t, th0, th_lat, th_lon, th_tr, wn, we, wd)
            x4 = [a + h * b for a, b in zip(x, k3, strict=True)]
            k4, lam, lam_t = deriv(x4, lam, lam_t, th0, th_lat, th_lon, th_tr, wn, we, wd)
            # Position from the stage velocities (its derivative), the rest from the stage derivatives
            pn += h6 * (x[0] + 2.0 * (x2[0] + x3[0]) + x4[0])
            pe += h6 * (x[1] + 2.0 * (x2[1] + x3[1]) + x4[1])
            pd += h6 * (x[2] + 2.0 * (x2[2] + x3[2]) + x4[2])
            x = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]
            inv_norm = 1.0 / _sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
            x[3] *= inv_norm
            x[4] *= inv_norm
            x[5] *= inv_norm
            x[6] *= inv_norm

        inflow, tail_inflow = lam * self._vt, lam_t * self._vt_t
        flapping = (x[10], x[11])
        if pd >= ground:  # stayed on (or came down to) the ground: no sinking, bouncing or sliding
            if contact:  # held by the skids: where it was, heading where it was (no creep from sub-step motion)
                pn, pe = state.position_ned_m[0], state.position_ned_m[1]
                attitude = _level_quat(state.attitude_q)
            else:  # touchdown: the skids level it and stop it
                attitude = _level_quat(x[3:7])
            return RotorcraftState(
                (pn, pe, ground), (0.0, 0.0, 0.0), attitude, (0.0, 0.0, 0.0), flapping, inflow, True, tail_inflow
            )
        return RotorcraftState(
            (pn, pe, pd), (x[0], x[1], x[2]), (x[3], x[4], x[5], x[6]), (x[7], x[8], x[9]), flapping, inflow, False,
            tail_inflow,
        )  # fmt: skip

    def _in_contact(self, state: RotorcraftState) -> bool:
        # A stale on_ground flag high above the ground does not glue the vehicle to the air.
        return state.on_ground and state.position_ned_m[2] >= self.ground_z_ned_m - 1e-3

    # ----------------------------------------------------------------------------------------------- outputs
    def _evaluate(
        self, state: RotorcraftState, controls: RotorControls, wind_ned_m_s: Vec3 = CALM
    ) -> tuple[_AeroOut, Vec3]:
        controls, _ = sanitize_controls(controls)
        th = blade_pitch_rad(self.params, controls)
        (vn, ve, vd), (wn, we, wd) = state.velocity_ned_m_s, wind_ned_m_s
        u, v, w = rotate_ned_to_body(state.attitude_q, (vn - wn, ve - we, vd - wd))
        pr, qr, rr = state.body_rates_frd_rad_s
        out = self._aero(
            u, v, w, pr, qr, rr, *state.flapping_rad, state.inflow_m_s / self._vt, state.tail_inflow_m_s / self._vt_t,
            *th,
        )  # fmt: skip
        return out, rotate_ned_to_body(state.attitude_q, (0.0, 0.0, self._g))

    def specific_force_frd_m_s2(
        self, state: RotorcraftState, controls: RotorControls, wind_ned_m_s: Vec3 = CALM
    ) -> Vec3:
        """What an ideal accelerometer at the CG reads: (total force - gravity) / m in body axes.

        Resting on the ground (the rotor does not lift it) the ground reaction cancels gravity: (0, 0, -g) when level.
        """
        out, g_body = self._evaluate(state, controls, wind_ned_m_s)
        inv_m = 1.0 / self.params.mass_kg
        fx, fy, fz = out[0] * inv_m, out[1] * inv_m, out[2] * inv_m
        if self._in_contact(state):
            down_accel = self._deriv_down_accel(state, fx, fy, fz)
            if down_accel >= 0.0:
                return (-g_body[0], -g_body[1], -g_body[2])
        return (fx, fy, fz)

    def _deriv_down_accel(self, state: RotorcraftState, fx: float, fy: float, fz: float) -> float:
        """NED down acceleration of the free body from the specific force: > 0 means the rotor does not lift it."""
        qw, qx, qy, qz = state.attitude_q
        r20, r21, r22 = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
        return r20 * fx + r21 * fy + r22 * fz + self._g

    def loads(self, state: RotorcraftState, controls: RotorControls, wind_ned_m_s: Vec3 = CALM) -> HeliLoads:
        """Forces and moments at this state in this wind (inflows converged from the state's warm start)."""
        out, _ = self._evaluate(state, controls, wind_ned_m_s)
        fx, fy, fz, mx, my, mz, a1s_dot, b1s_dot, lam, lam_t, thrust, torque, thrust_t, torque_t, *fus = out
        return HeliLoads(
            thrust, torque, thrust_t, torque_t, lam * self._vt, lam_t * self._vt_t, (fx, fy, fz),
            (fus[0], fus[1], fus[2]), (mx, my, mz), (a1s_dot, b1s_dot),
        )  # fmt: skip

    def rotor_thrust_n(self, state: RotorcraftState, controls: RotorControls) -> float:
        return self.loads(state, controls).main_rotor_thrust_n

    def airborne_derivative(self, state: RotorcraftState, controls: RotorControls) -> tuple[float, ...]:
        """d/dt of (n, e, d, vn, ve, vd, qw, qx, qy, qz, p, q, r, a1s, b1s), ground ignored (trim, linearization)."""
        controls, _ = sanitize_controls(controls)
        th = blade_pitch_rad(self.params, controls)
        x = [*state.velocity_ned_m_s, *state.attitude_q, *state.body_rates_frd_rad_s, *state.flapping_rad]
        dx, _, _ = self._deriv(x, state.inflow_m_s / self._vt, state.tail_inflow_m_s / self._vt_t, *th)
        return (*state.velocity_ned_m_s, *dx)
