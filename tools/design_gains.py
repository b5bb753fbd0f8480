"""Design the helicopter's inner-loop gains on the plant's model: trim, linearize, place poles axis by axis.

    python tools/design_gains.py                # design, check on the coupled model, print table and literal
    python tools/design_gains.py --robustness   # also re-check the shipped gains with rotor parameters varied
    python tools/design_gains.py --check        # exit 1 when fcc/control/gains.py's defaults differ from the design

Method (docs/fcc-control.md, "Gains"):

1. `hover_trim` and `linearize` of the plant's model give x' = A x + B u around hover (14 states, 4 inputs).
2. Each axis is designed on its own block of A and B (decoupled), loop by loop from the inside out, by pole
   placement. Why not LQR: the loops are structured output feedback. The FCC measures attitude, rates, velocity
   and position, never the flapping a1s, b1s, so a full-state LQR (which feeds flapping back) cannot be
   implemented as is, and the cascade (with its limits between the loops) is what the limits need anyway. For a
   single-input loop the closed-loop characteristic polynomial is affine in the gains, so each placement is a
   small linear solve.
3. The result is checked on the coupled 14-state model with every loop closed at once (the tail rotor's side
   force and roll moment, the main-rotor torque's yaw, the trim roll and the feed-forwards all in), in velocity
   hold and in position hold; discretized at 250 Hz with one step of actuator delay; and with the model's
   unconfirmed rotor parameters varied (--robustness).

Targets, closed-loop poles in rad/s (each outer loop slower than the loop it drives, so the limits between them act
on settled inner loops):
  attitude     a real pole at -ATT_POLE; the rotor-body pair kept at its open-loop natural frequency
  speed        real poles at -SPEED_POLE (the response) and -SPEED_I_POLE (the integrator's slow tail)
  position     the largest gain that keeps the slow poles' damping ratio at POS_ZETA
  yaw rate     a pair at YAW_RATE_WN, YAW_RATE_ZETA; heading: a real pole at -HEADING_POLE
  climb rate   a pair at CLIMB_WN, CLIMB_ZETA; altitude: a real pole at -ALT_POLE

Why the attitude loop's rate gain is small: cyclic -> flapping -> hub moment makes each attitude axis a third-order
system [angle, rate, flap] whose poles sum to -1/tau_e whatever the angle and rate gains (they do not feed flapping
back). The rotor's own -tau_e p term already damps the body rate through the stiff hub (open loop -5 +- 19.5j), so
rate feedback cannot add damping there: it raises the rotor-body frequency and cuts the gain margin. The second
condition of the attitude placement keeps that frequency where the rotor puts it, which asks for a small rate gain.
The same sum is why the attitude pole is not faster: every rad/s given to it is taken from the rotor-body mode's
damping (ATT_POLE = 4 leaves it at zeta 0.15, the open loop has 0.25).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

try:
    import plant  # noqa: F401
except ModuleNotFoundError:  # run from a clone without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from plant.dynamics import HeliParams, RotorControls, RotorcraftState, SmallHelicopter  # noqa: E402
from plant.dynamics.trim import STATE_NAMES, euler_from_quat, hover_trim, linearize  # noqa: E402

# Design targets (rad/s)
ATT_POLE = 4.0  # attitude time constant 0.25 s
SPEED_POLE, SPEED_I_POLE = 1.5, 0.35
POS_ZETA = 0.7
YAW_RATE_WN, YAW_RATE_ZETA = 6.0, 0.8
HEADING_POLE = 1.5
CLIMB_WN, CLIMB_ZETA = 3.0, 0.8
ALT_POLE = 0.8

# Limits: not designed, the envelope the loops stay inside
LIMITS = {
    "max_tilt_rad": math.radians(25.0),  # tan(25 deg) g = 4.6 m/s^2 of horizontal acceleration
    "speed_integrator_limit_rad": math.radians(8.0),  # covers the 4.6 deg trim roll with margin
    "max_speed_m_s": 10.0,
    "position_max_speed_m_s": 5.0,
    "max_yaw_rate_rad_s": math.radians(60.0),
    "yaw_integrator_limit": 0.3,
    "max_climb_m_s": 2.0,
    "max_descent_m_s": 1.5,
    "climb_integrator_limit": 0.3,
}

GAIN_CLASSES = (
    "TrimFeedForward", "AttitudeLoopGains", "SpeedLoopGains", "PositionLoopGains", "HeadingLoopGains",
    "VerticalLoopGains",
)  # fmt: skip
IDX = {name: k for k, name in enumerate(STATE_NAMES)}
LAT, LON, TAIL, COL = 0, 1, 2, 3
Builder = Callable[[np.ndarray], np.ndarray]


# ----------------------------------------------------------------------------------------------- pole placement
def char_poly_affine(build: Builder, n_gains: int) -> tuple[np.ndarray, np.ndarray]:
    """coef(g) = c0 + J g (np.poly ordering) for a closed loop that is affine in its gains through one input."""
    c0 = np.real(np.poly(build(np.zeros(n_gains))))
    jac = np.zeros((c0.size, n_gains))
    for k in range(n_gains):
        unit = np.zeros(n_gains)
        unit[k] = 1.0
        jac[:, k] = np.real(np.poly(build(unit))) - c0
    probe = np.arange(1.0, n_gains + 1.0) * 0.37
    if not np.allclose(np.real(np.poly(build(probe))), c0 + jac @ probe, rtol=1e-6, atol=1e-6):
        raise ValueError("the closed loop is not affine in these gains")
    return c0, jac


def root_rows(s: complex, degree: int) -> list[np.ndarray]:
    """Linear functionals of the coefficients that vanish when s is a root (real and, if complex, imaginary part)."""
    powers = np.array([s ** (degree - k) for k in range(degree + 1)])
    return [np.real(powers), np.imag(powers)] if abs(s.imag) > 0 else [np.real(powers)]


def place(build: Builder, n_gains: int, rows: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """The gains for which every (row . coef) equals its value: n_gains linear conditions."""
    c0, jac = char_poly_affine(build, n_gains)
    m = np.array([r for r, _ in rows]) @ jac
    rhs = np.array([v - r @ c0 for r, v in rows])
    return np.linalg.solve(m, rhs)


def block(a: np.ndarray, b: np.ndarray, names: Sequence[str], u: int) -> tuple[np.ndarray, np.ndarray]:
    idx = [IDX[n] for n in names]
    return a[np.ix_(idx, idx)], b[idx, u]


def closed(a: np.ndarray, b: np.ndarray, k: Sequence[float], extra: Sequence[Sequence[float]] = ()) -> np.ndarray:
    """The loop u = k . [x, z] around x' = A x + b u, with controller states z' = extra rows . [x, z]."""
    n, m = a.shape[0], len(extra)
    acl = np.zeros((n + m, n + m))
    acl[:n, :n] = a
    acl[:n, :] += np.outer(b, np.asarray(k, dtype=float))
    for i, row in enumerate(extra):
        acl[n + i, :] = row
    return acl


def damping(eigs: np.ndarray) -> np.ndarray:
    return np.array([-e.real / abs(e) if abs(e) > 1e-9 else 1.0 for e in eigs])


def describe(eigs: np.ndarray) -> str:
    parts = []
    for e in sorted(eigs, key=lambda e: (abs(e), e.imag)):
        if e.imag < -1e-9:
            continue
        parts.append(f"{e.real:.2f}+-{e.imag:.2f}j" if abs(e.imag) > 1e-9 else f"{e.real:.2f}")
    return ", ".join(parts)


# ----------------------------------------------------------------------------------------------- axis designs
@dataclass(frozen=True)
class CyclicAxis:
    """One cyclic axis: attitude PD, speed PI -> attitude command, position P -> speed command."""

    att_p: float
    rate_d: float
    speed_p: float
    speed_i: float
    pos_p: float
    poles: dict[str, np.ndarray]


def design_cyclic_axis(a: np.ndarray, b: np.ndarray, names: Sequence[str], u: int, tilt_sign: float) -> CyclicAxis:
    """names: (position, speed, angle, rate, flap). tilt_sign: +1 when a positive angle accelerates toward +speed
    (roll and side speed), -1 when it decelerates (pitch and forward speed)."""
    pos, speed, angle, rate, flap = names

    # 1. attitude, on [angle, rate, flap]: u = kp (angle_cmd - angle) - kd rate
    aa, ba = block(a, b, (angle, rate, flap), u)
    wn_rb2 = max(abs(e) ** 2 for e in np.linalg.eigvals(aa) if e.imag > 1e-6)  # open-loop rotor-body mode

    def att(g: np.ndarray) -> np.ndarray:
        return closed(aa, ba, (-g[0], -g[1], 0.0))

    # (s + p)(s^2 + a s + wn^2) = s^3 + c2 s^2 + c1 s + c0: the root at -p, and c0 = p wn^2 for the frequency
    kp, kd = place(att, 2, [(root_rows(complex(-ATT_POLE), 3)[0], 0.0), (np.array([0, 0, 0, 1.0]), ATT_POLE * wn_rb2)])

    # 2. speed PI, on [speed, angle, rate, flap, z], z' = -speed (command 0); angle_cmd = sign (kv (0 - speed) + ki z)
    av, bv = block(a, b, (speed, angle, rate, flap), u)

    def vel(g: np.ndarray) -> np.ndarray:
        k = (-kp * tilt_sign * g[0], -kp, -kd, 0.0, kp * tilt_sign * g[1])
        return closed(av, bv, k, [(-1.0, 0.0, 0.0, 0.0, 0.0)])

    kv, ki = place(vel, 2, [(root_rows(complex(-p), 5)[0], 0.0) for p in (SPEED_POLE, SPEED_I_POLE)])

    # 3. position P, on [pos, speed, angle, rate, flap, zp]: the speed integrator integrates kpos (0 - pos) - speed,
    #    that is -kpos zp - pos with zp' = pos, which keeps the loop affine in kpos.
    ap, bp = block(a, b, (pos, speed, angle, rate, flap), u)

    def posl(g: np.ndarray) -> np.ndarray:
        kpos = g[0]
        k = (kp * tilt_sign * (-kv * kpos - ki), -kp * tilt_sign * kv, -kp, -kd, 0.0, -kp * tilt_sign * ki * kpos)
        return closed(ap, bp, k, [(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)])

    # Not a root placement: one gain cannot place the three slow poles, and one placed root says little about the
    # others. More gain makes the position/speed pair faster and less damped: take the largest gain that keeps
    # every slow pole's damping ratio at POS_ZETA.
    def slow_damping(kpos: float) -> float:
        eigs = np.linalg.eigvals(posl(np.array([kpos])))
        return float(min(damping(eigs[np.abs(eigs) < 0.5 * ATT_POLE]))) - POS_ZETA

    kpos = brentq(slow_damping, 0.01, 3.0, xtol=1e-7)
    poles = {
        "attitude": np.linalg.eigvals(att(np.array([kp, kd]))),
        "speed": np.linalg.eigvals(vel(np.array([kv, ki]))),
        "position": np.linalg.eigvals(posl(np.array([kpos]))),
    }
    return CyclicAxis(float(kp), float(kd), float(kv), float(ki), float(kpos), poles)


@dataclass(frozen=True)
class RateAxis:
    """Yaw or heave: an outer P (heading or height) -> rate command, a rate PI -> the input."""

    outer_p: float
    rate_p: float
    rate_i: float
    poles: dict[str, np.ndarray]


def design_rate_axis(
    a: np.ndarray, b: np.ndarray, names: Sequence[str], u: int, wn: float, zeta: float, outer_pole: float, sign: float
) -> RateAxis:
    """names: (angle or height, its rate). The input is sign (kr e + ki z), e = rate_cmd - rate, z' = e; the rate
    command is kout (target - angle). sign: +1 for yaw (tail pitch yaws right), -1 for heave (collective climbs,
    a negative down rate)."""
    angle, rate = names
    ar, br = block(a, b, (rate,), u)

    def rate_loop(g: np.ndarray) -> np.ndarray:
        return closed(ar, br, (-sign * g[0], sign * g[1]), [(-1.0, 0.0)])

    s_r = wn * complex(-zeta, math.sqrt(1.0 - zeta**2))
    kr, ki = place(rate_loop, 2, [(r, 0.0) for r in root_rows(s_r, 2)])

    ao, bo = block(a, b, (angle, rate), u)

    def outer(g: np.ndarray) -> np.ndarray:
        # z = integral of (-kout angle - rate) = -kout za - angle, za' = angle
        kout = g[0]
        return closed(ao, bo, (sign * (-kr * kout - ki), -sign * kr, -sign * ki * kout), [(1.0, 0.0, 0.0)])

    (kout,) = place(outer, 1, [(root_rows(complex(-outer_pole), 3)[0], 0.0)])
    poles = {
        "rate": np.linalg.eigvals(rate_loop(np.array([kr, ki]))),
        "outer": np.linalg.eigvals(outer(np.array([kout]))),
    }
    return RateAxis(float(kout), float(kr), float(ki), poles)


# ----------------------------------------------------------------------------------------------- the design
@dataclass(frozen=True)
class Model:
    """The linear model around hover, with its trim."""

    controls: RotorControls
    state: RotorcraftState
    a: np.ndarray
    b: np.ndarray

    @property
    def roll_rad(self) -> float:
        return euler_from_quat(self.state.attitude_q)[0]

    @property
    def pitch_rad(self) -> float:
        return euler_from_quat(self.state.attitude_q)[1]


def hover_model(params: HeliParams | None = None) -> Model:
    controls, state = hover_trim(params)
    a, b = linearize(SmallHelicopter(params), state, controls)
    return Model(controls, state, a, b)


@dataclass(frozen=True)
class Design:
    model: Model
    roll: CyclicAxis
    pitch: CyclicAxis
    yaw: RateAxis
    heave: RateAxis
    tail_per_collective: float
    collective_per_weight: float

    def gains(self) -> dict[str, dict[str, float]]:
        """What fcc/control/gains.py ships, by dataclass and field (4 significant digits)."""

        def r4(x: float) -> float:
            return float(f"{x:.4g}")

        c, m = self.model.controls, self.model
        return {
            "TrimFeedForward": {
                "lateral_cyclic": r4(c.lateral_cyclic),
                "longitudinal_cyclic": r4(c.longitudinal_cyclic),
                "tail_pitch": r4(c.tail_pitch),
                "collective": r4(c.collective),
                "roll_rad": r4(m.roll_rad),
                "pitch_rad": r4(m.pitch_rad),
                "tail_per_collective": r4(self.tail_per_collective),
                "collective_per_weight": r4(self.collective_per_weight),
            },
            "AttitudeLoopGains": {
                "roll_p_per_rad": r4(self.roll.att_p),
                "roll_rate_d_per_rad_s": r4(self.roll.rate_d),
                "pitch_p_per_rad": r4(self.pitch.att_p),
                "pitch_rate_d_per_rad_s": r4(self.pitch.rate_d),
                "max_tilt_rad": r4(LIMITS["max_tilt_rad"]),
            },
            "SpeedLoopGains": {
                "forward_p_rad_per_m_s": r4(self.pitch.speed_p),
                "forward_i_rad_per_m": r4(self.pitch.speed_i),
                "side_p_rad_per_m_s": r4(self.roll.speed_p),
                "side_i_rad_per_m": r4(self.roll.speed_i),
                "integrator_limit_rad": r4(LIMITS["speed_integrator_limit_rad"]),
                "max_speed_m_s": LIMITS["max_speed_m_s"],
            },
            "PositionLoopGains": {
                # one gain for both directions (the slower axis's), so a position error is flown straight at
                "p_per_s": r4(min(self.roll.pos_p, self.pitch.pos_p)),
                "max_speed_m_s": LIMITS["position_max_speed_m_s"],
            },
            "HeadingLoopGains": {
                "heading_p_per_s": r4(self.yaw.outer_p),
                "rate_p_per_rad_s": r4(self.yaw.rate_p),
                "rate_i_per_rad": r4(self.yaw.rate_i),
                "integrator_limit": LIMITS["yaw_integrator_limit"],
                "max_yaw_rate_rad_s": r4(LIMITS["max_yaw_rate_rad_s"]),
            },
            "VerticalLoopGains": {
                "altitude_p_per_s": r4(self.heave.outer_p),
                "climb_p_per_m_s": r4(self.heave.rate_p),
                "climb_i_per_m": r4(self.heave.rate_i),
                "integrator_limit": LIMITS["climb_integrator_limit"],
                "max_climb_m_s": LIMITS["max_climb_m_s"],
                "max_descent_m_s": LIMITS["max_descent_m_s"],
            },
        }


def design(params: HeliParams | None = None) -> Design:
    m = hover_model(params)
    a, b = m.a, m.b
    roll = design_cyclic_axis(a, b, ("e_m", "v_m_s", "roll_rad", "p_rad_s", "b1s_rad"), LAT, +1.0)
    pitch = design_cyclic_axis(a, b, ("n_m", "u_m_s", "pitch_rad", "q_rad_s", "a1s_rad"), LON, -1.0)
    yaw = design_rate_axis(a, b, ("yaw_rad", "r_rad_s"), TAIL, YAW_RATE_WN, YAW_RATE_ZETA, HEADING_POLE, +1.0)
    heave = design_rate_axis(a, b, ("d_m", "w_m_s"), COL, CLIMB_WN, CLIMB_ZETA, ALT_POLE, -1.0)
    # Feed-forwards from B: the tail pitch that cancels collective's torque; collective per g of thrust
    tail_per_collective = -b[IDX["r_rad_s"], COL] / b[IDX["r_rad_s"], TAIL]
    collective_per_weight = (params or HeliParams()).gravity_m_s2 / -b[IDX["w_m_s"], COL]
    return Design(m, roll, pitch, yaw, heave, float(tail_per_collective), float(collective_per_weight))


# ----------------------------------------------------------------------------------------------- coupled check
N_X = 14
Z_FWD, Z_SIDE, Z_YAW, Z_CLIMB = 14, 15, 16, 17  # the controller's integrators, as it implements them


def controller_rows(m: Model, gains: dict[str, dict[str, float]], position_hold: bool) -> tuple[np.ndarray, np.ndarray]:
    """fcc/control's HeliController in its linear region (heading north) as rows over [x (14), integrators (4)].

    Returns (K, Z): the inputs u = K xa and the integrators' derivatives z' = Z xa. Speed integrators in radians of
    attitude, yaw and climb integrators in input units, as in the controller. It uses NED velocity, which around
    hover is R0 (u, v, w) (the n, e, d rows of A).
    """
    t, at, sp, ps, hd, vt = (gains[k] for k in GAIN_CLASSES)
    e = np.eye(N_X + 4)
    x = {name: e[IDX[name]] for name in STATE_NAMES}
    vn, ve, vd = m.a[0:3, 3:6] @ np.array([x["u_m_s"], x["v_m_s"], x["w_m_s"]])
    kpos = ps["p_per_s"] if position_hold else 0.0
    fwd_err, side_err = -kpos * x["n_m"] - vn, -kpos * x["e_m"] - ve  # heading frame = NE at yaw 0
    pitch_cmd = -(sp["forward_p_rad_per_m_s"] * fwd_err + e[Z_FWD])
    roll_cmd = sp["side_p_rad_per_m_s"] * side_err + e[Z_SIDE]
    lat = at["roll_p_per_rad"] * (roll_cmd - x["roll_rad"]) - at["roll_rate_d_per_rad_s"] * x["p_rad_s"]
    lon = at["pitch_p_per_rad"] * (pitch_cmd - x["pitch_rad"]) - at["pitch_rate_d_per_rad_s"] * x["q_rad_s"]
    r_err = hd["heading_p_per_s"] * -x["yaw_rad"] - x["r_rad_s"]
    vd_err = vd - vt["altitude_p_per_s"] * -x["d_m"]
    # tilt compensation: the derivative of 1 / (cos roll cos pitch) at the trim attitude
    sec = 1.0 / (math.cos(m.roll_rad) * math.cos(m.pitch_rad))
    tilt = (
        t["collective_per_weight"]
        * sec
        * (math.tan(m.roll_rad) * x["roll_rad"] + math.tan(m.pitch_rad) * x["pitch_rad"])
    )
    col = vt["climb_p_per_m_s"] * vd_err + e[Z_CLIMB] + tilt
    tail = hd["rate_p_per_rad_s"] * r_err + e[Z_YAW] + t["tail_per_collective"] * col
    k = np.array([lat, lon, tail, col])
    z = np.array([
        sp["forward_i_rad_per_m"] * fwd_err, sp["side_i_rad_per_m"] * side_err, hd["rate_i_per_rad"] * r_err,
        vt["climb_i_per_m"] * vd_err,
    ])  # fmt: skip
    return k, z


def coupled_closed_loop(m: Model, gains: dict[str, dict[str, float]], position_hold: bool) -> np.ndarray:
    """xa' = M xa: the full 14-state model with every loop closed, and the controller's 4 integrators."""
    k, z = controller_rows(m, gains, position_hold)
    out = np.zeros((N_X + 4, N_X + 4))
    out[:N_X, :N_X] = m.a
    out[:N_X, :] += m.b @ k
    out[N_X:] = z
    return out


def discrete_with_delay(m: Model, gains: dict[str, dict[str, float]], position_hold: bool, dt_s: float) -> np.ndarray:
    """The loop sampled at dt_s: zero-order hold, Euler integrators, the actuators one sample late.

    State [x (14), z (4), u_prev (4)]. In lockstep the FCC answers before the plant integrates (no delay): the
    extra sample is a margin for an estimator's or a real link's lag.
    """
    k, z = controller_rows(m, gains, position_hold)
    aug = np.zeros((N_X + 4, N_X + 4))
    aug[:N_X, :N_X] = m.a
    aug[:N_X, N_X:] = m.b
    phi = expm(aug * dt_s)
    n = N_X + 4
    big = np.zeros((n + 4, n + 4))
    big[:N_X, :N_X] = phi[:N_X, :N_X]
    big[:N_X, n:] = phi[:N_X, N_X:]
    big[N_X:n, :n] = np.eye(n)[N_X:] + dt_s * z
    big[n:, :n] = k
    return big


def check_coupled(m: Model, gains: dict[str, dict[str, float]], dt_s: float = 0.004) -> dict[str, float]:
    out: dict[str, float] = {}
    for mode, pos in (("velocity", False), ("position", True)):
        eigs = np.linalg.eigvals(coupled_closed_loop(m, gains, pos))
        moving = eigs[np.abs(eigs) > 1e-7]  # velocity hold leaves n, e free: their zero eigenvalues
        zd = np.linalg.eigvals(discrete_with_delay(m, gains, pos, dt_s))
        zd = zd[np.abs(zd - 1.0) > 1e-7]
        out[f"{mode}_slowest_per_s"] = float(min(-moving.real))
        out[f"{mode}_min_damping"] = float(min(damping(moving)))
        out[f"{mode}_max_abs_z"] = float(max(np.abs(zd)))
        print(f"  {mode} hold: {describe(eigs)}")
        print(f"    slowest {out[f'{mode}_slowest_per_s']:.3f} /s, least damping {out[f'{mode}_min_damping']:.3f};"
              f" at 250 Hz with one step of delay the largest |z| is {out[f'{mode}_max_abs_z']:.5f}")  # fmt: skip
    return out


def check_robustness(gains: dict[str, dict[str, float]]) -> None:
    """The shipped gains on models with the unconfirmed rotor parameters moved (docs/plant-model.md)."""
    base = HeliParams()
    lat, lon = base.lateral_cyclic_gain_rad_rad, base.longitudinal_cyclic_gain_rad_rad
    variants = {
        "tau_e 0.08 s": replace(base, flapping_tau_s=0.08),
        "tau_e 0.12 s": replace(base, flapping_tau_s=0.12),
        "cyclic gains x0.7": replace(
            base, lateral_cyclic_gain_rad_rad=0.7 * lat, longitudinal_cyclic_gain_rad_rad=0.7 * lon
        ),
        "cyclic gains x1.3": replace(
            base, lateral_cyclic_gain_rad_rad=1.3 * lat, longitudinal_cyclic_gain_rad_rad=1.3 * lon
        ),
        "hub stiffness x0.5": replace(base, hub_stiffness_n_m_rad=0.5 * base.hub_stiffness_n_m_rad),
        "hub stiffness x1.5": replace(base, hub_stiffness_n_m_rad=1.5 * base.hub_stiffness_n_m_rad),
        "K_mu x2": replace(base, flap_speed_scale_k_mu=2.0 * base.flap_speed_scale_k_mu),
        "mass x1.15": replace(base, mass_kg=1.15 * base.mass_kg),
    }  # fmt: skip
    print(f"  {'variant':20s} {'slowest /s':>10s} {'least damping':>14s}  (position hold, coupled)")
    for name, params in variants.items():
        eigs = np.linalg.eigvals(coupled_closed_loop(hover_model(params), gains, True))
        print(f"  {name:20s} {min(-eigs.real):10.3f} {min(damping(eigs)):14.3f}")


UNITS = {
    "TrimFeedForward": "normalized input / rad / input per input",
    "AttitudeLoopGains": "cyclic per rad, cyclic per rad/s",
    "SpeedLoopGains": "rad per m/s, rad per m",
    "PositionLoopGains": "(m/s) per m",
    "HeadingLoopGains": "(rad/s) per rad, tail pitch per rad/s, per rad",
    "VerticalLoopGains": "(m/s) per m, collective per m/s, per m",
}


def print_design(d: Design) -> None:
    print(f"hover trim: {d.model.controls}")
    print(f"  roll {math.degrees(d.model.roll_rad):.2f} deg, pitch {math.degrees(d.model.pitch_rad):.2f} deg")
    print(f"open loop: {describe(np.linalg.eigvals(d.model.a))}")
    print("decoupled designs: gains, and each stage's closed-loop poles")
    for name, ax in (("roll", d.roll), ("pitch", d.pitch)):
        print(f"  {name}: attitude kp {ax.att_p:.4f} /rad, kd {ax.rate_d:.4f} s/rad; speed kp {ax.speed_p:.4f}"
              f" rad/(m/s), ki {ax.speed_i:.4f} rad/m; position {ax.pos_p:.4f} /s")  # fmt: skip
        for stage, poles in ax.poles.items():
            print(f"      {stage:9s} {describe(poles)}")
    for name, rx in (("yaw", d.yaw), ("heave", d.heave)):
        print(f"  {name}: outer {rx.outer_p:.4f} /s; rate kp {rx.rate_p:.4f}, ki {rx.rate_i:.4f}")
        for stage, poles in rx.poles.items():
            print(f"      {stage:9s} {describe(poles)}")
    print(f"  feed-forward: tail per collective {d.tail_per_collective:.4f}, collective per weight"
          f" {d.collective_per_weight:.4f}")  # fmt: skip


def print_table(gains: dict[str, dict[str, float]]) -> None:
    print("| dataclass | field | value |")
    print("|---|---|---|")
    for cls, fields in gains.items():
        for name, value in fields.items():
            print(f"| {cls} | `{name}` | {value:g} |")


def print_literal(gains: dict[str, dict[str, float]]) -> None:
    print("# defaults for fcc/control/gains.py")
    for cls, fields in gains.items():
        print(f"{cls}(")
        for name, value in fields.items():
            print(f"    {name}={value!r},")
        print(")")


def shipped() -> dict[str, dict[str, float]]:
    """The defaults fcc/control/gains.py ships, in the shape of Design.gains()."""
    import fcc.control.gains as g

    return {name: asdict(getattr(g, name)()) for name in GAIN_CLASSES}


def compare(designed: dict[str, dict[str, float]], ship: dict[str, dict[str, float]], rel: float = 1e-3) -> list[str]:
    """Fields whose shipped default differs from the design (beyond the 4-digit rounding)."""
    diffs = []
    for cls, fields in designed.items():
        for name, value in fields.items():
            have = ship.get(cls, {}).get(name)
            if have is None or not math.isclose(have, value, rel_tol=rel, abs_tol=1e-9):
                diffs.append(f"{cls}.{name}: shipped {have!r}, designed {value!r}")
    return diffs


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when fcc/control/gains.py differs from the design")
    ap.add_argument("--robustness", action="store_true", help="re-check with the unconfirmed rotor parameters varied")
    args = ap.parse_args(argv)

    d = design()
    gains = d.gains()
    print_design(d)
    print("coupled 14-state model, every loop closed (the shipped rounding):")
    check_coupled(d.model, gains)
    if args.robustness:
        print("robustness:")
        check_robustness(gains)
    print_table(gains)
    print_literal(gains)
    if args.check:
        diffs = compare(gains, shipped())
        for line in diffs:
            print("DIFFERS:", line)
        print("shipped defaults match the design" if not diffs else f"{len(diffs)} shipped defaults differ")
        return 1 if diffs else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
