"""Wind for the plant: a steady wind, a discrete 1-cosine gust and Dryden turbulence (MIL-F-8785C low altitude).

The air mass moves at `wind_ned_m_s` (NED, m/s: where the air goes); the dynamics see the air-relative velocity
v_air = v_ground - wind. Directions are meteorological: `from_deg` is where the wind blows FROM, clockwise from
north (a wind from 270 deg blows toward the east: +E).

Turbulence (MIL-F-8785C section 3.7 / MIL-HDBK-1797 low-altitude Dryden, h < 1000 ft), with h the height above
the ground in feet, clamped to [10, 1000] ft and W20 the wind speed at 20 ft given by the intensity:

    L_w = h,   L_u = L_v = h / (0.177 + 0.000823 h)^1.2                  (ft)
    sigma_w = 0.1 W20,   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4
    Phi_u(w) = sigma_u^2 (2 T_u / pi) / (1 + (T_u w)^2)                   (one-sided, per rad/s; T = L / V)
    Phi_v(w) = sigma_v^2 (T_v / pi) (1 + 3 (T_v w)^2) / (1 + (T_v w)^2)^2,  Phi_w likewise with T_w

V is the speed through the air (Taylor's frozen field); below `MIN_TURBULENCE_SPEED_M_S` that speed is used (a
hovering helicopter still sees the eddies drift by). u is along the mean wind's horizontal direction (north when
calm), v to its right, w down. The filters run on unit-variance states, each exactly discretized over the step
(first order: exact AR(1); second order: the double pole's transition matrix and noise covariance in closed
form), so the spectra hold for any step and the states stay valid when V or h change between steps.
Only the translational gust velocities are modelled (no p_g, q_g, r_g).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from plant.dynamics.state import CALM, Vec3

KT_M_S = 1852.0 / 3600.0
FT_M = 0.3048
W20_KT = {"none": 0.0, "light": 15.0, "moderate": 30.0, "severe": 45.0}  # MIL-F-8785C fig. 10, at 20 ft
TURBULENCE_LEVELS = tuple(W20_KT)
MIN_TURBULENCE_SPEED_M_S = 1.0
_H_MIN_FT, _H_MAX_FT = 10.0, 1000.0
PARAMS_HEIGHT_STEP_M = 0.1  # a field re-evaluates its intensities and scales when the height moved this much
_SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True, slots=True)
class Gust:
    """A discrete 1-cosine gust: 0 before start_s, A/2 (1 - cos(2 pi (t - start_s) / duration_s)) over its
    duration (peak A halfway), 0 after; horizontal, from `from_deg`."""

    start_s: float
    duration_s: float
    amplitude_m_s: float
    from_deg: float


@dataclass(frozen=True, slots=True)
class WindConfig:
    """The scenario's wind: steady (uniform with height), an optional gust, the Dryden turbulence level."""

    speed_m_s: float = 0.0
    from_deg: float = 0.0
    turbulence: str = "none"  # one of TURBULENCE_LEVELS
    gust: Gust | None = None

    def __post_init__(self) -> None:
        if self.turbulence not in W20_KT:
            raise ValueError(f"turbulence must be one of {', '.join(TURBULENCE_LEVELS)}, got {self.turbulence!r}")

    @property
    def is_calm(self) -> bool:
        return self.speed_m_s == 0.0 and self.turbulence == "none" and self.gust is None


@dataclass(frozen=True, slots=True)
class DrydenParams:
    """Intensities (m/s) and scale lengths (m) at one height."""

    sigma_u_m_s: float
    sigma_w_m_s: float
    length_u_m: float
    length_w_m: float


@dataclass(frozen=True, slots=True)
class TurbulenceState:
    """The shaping filters' unit-variance states: u (first order), v and w (two stages each)."""

    u: float = 0.0
    v1: float = 0.0
    v2: float = 0.0
    w1: float = 0.0
    w2: float = 0.0


# --------------------------------------------------------------------------------------------------- pure parts
def from_direction_ned(speed_m_s: float, from_deg: float) -> Vec3:
    """The NED velocity of air blowing at `speed_m_s` from `from_deg` (meteorological)."""
    a = math.radians(from_deg)
    return (-speed_m_s * math.cos(a), -speed_m_s * math.sin(a), 0.0)


def gust_speed_m_s(gust: Gust, t_s: float) -> float:
    x = (t_s - gust.start_s) / gust.duration_s
    if not 0.0 <= x <= 1.0:
        return 0.0
    return 0.5 * gust.amplitude_m_s * (1.0 - math.cos(2.0 * math.pi * x))


def dryden_params(height_m: float, turbulence: str) -> DrydenParams:
    """MIL-F-8785C low-altitude intensities and scale lengths at `height_m` above the ground."""
    h = min(max(height_m / FT_M, _H_MIN_FT), _H_MAX_FT)
    k = 0.177 + 0.000823 * h
    sigma_w = 0.1 * W20_KT[turbulence] * KT_M_S
    return DrydenParams(sigma_w / k**0.4, sigma_w, h / k**1.2 * FT_M, h * FT_M)


def analytic_psd(freq_hz: np.ndarray, p: DrydenParams, speed_m_s: float) -> tuple[np.ndarray, ...]:
    """One-sided PSDs (m^2/s^2 per Hz) of u, v and w at these frequencies (tests, docs)."""
    w = 2.0 * np.pi * np.asarray(freq_hz, dtype=float)
    tu, tw = p.length_u_m / speed_m_s, p.length_w_m / speed_m_s

    def second_order(sigma: float, t: float) -> np.ndarray:
        return sigma**2 * (t / np.pi) * (1.0 + 3.0 * (t * w) ** 2) / (1.0 + (t * w) ** 2) ** 2

    phi_u = p.sigma_u_m_s**2 * (2.0 * tu / np.pi) / (1.0 + (tu * w) ** 2)
    # per rad/s -> per Hz
    return (
        2.0 * np.pi * phi_u,
        2.0 * np.pi * second_order(p.sigma_u_m_s, tu),
        2.0 * np.pi * second_order(p.sigma_w_m_s, tw),
    )


def _second_order(x1: float, x2: float, eta: float, e: float, n1: float, n2: float) -> tuple[float, float]:
    """Exact step of x1' = (-x1 + xi)/T, x2' = (-x2 + x1)/T (unit-variance output sqrt3 x1 + (1 - sqrt3) x2)
    over eta = dt/T, e = exp(-eta): transition e [[1, 0], [eta, 1]], covariance of the driven part
    [[I0, I1], [I1, I2]] with I_n = int_0^eta t^n e^-2t dt (a series for small eta, where the closed form cancels)."""
    if eta < 1e-2:
        e2t = eta * eta
        i0 = eta - e2t + 2.0 / 3.0 * e2t * eta
        i1 = e2t * (0.5 - 2.0 / 3.0 * eta + 0.5 * e2t)
        i2 = e2t * eta * (1.0 / 3.0 - 0.5 * eta + 0.4 * e2t)
    else:
        e2 = e * e
        i0 = 0.5 * (1.0 - e2)
        i1 = 0.25 * (1.0 - e2 * (1.0 + 2.0 * eta))
        i2 = 0.25 * (1.0 - e2 * (1.0 + 2.0 * eta * (1.0 + eta)))
    l11 = math.sqrt(i0)
    l21 = i1 / l11
    l22 = math.sqrt(max(i2 - l21 * l21, 0.0))
    return e * x1 + l11 * n1, e * (eta * x1 + x2) + l21 * n1 + l22 * n2


def turbulence_step(
    state: TurbulenceState, dt_s: float, p: DrydenParams, speed_m_s: float, noise: tuple[float, ...]
) -> TurbulenceState:
    """The filters dt_s later, driven by five standard normal draws `noise`."""
    v = max(speed_m_s, MIN_TURBULENCE_SPEED_M_S)
    eta_u = dt_s * v / p.length_u_m
    eta_w = dt_s * v / p.length_w_m
    a = math.exp(-eta_u)
    u = a * state.u + math.sqrt(1.0 - a * a) * noise[0]
    v1, v2 = _second_order(state.v1, state.v2, eta_u, a, noise[1], noise[2])  # L_v = L_u at low altitude
    w1, w2 = _second_order(state.w1, state.w2, eta_w, math.exp(-eta_w), noise[3], noise[4])
    return TurbulenceState(u, v1, v2, w1, w2)


def stationary_turbulence(noise: tuple[float, ...]) -> TurbulenceState:
    """A draw from the filters' stationary distribution (covariance [[1/2, 1/4], [1/4, 1/4]] for each pair)."""
    l21 = 0.25 / math.sqrt(0.5)
    l22 = math.sqrt(0.25 - l21 * l21)
    s = math.sqrt(0.5)
    return TurbulenceState(
        noise[0], s * noise[1], l21 * noise[1] + l22 * noise[2], s * noise[3], l21 * noise[3] + l22 * noise[4]
    )


def turbulence_ned(state: TurbulenceState, p: DrydenParams, axis_rad: float) -> Vec3:
    """The gust velocity in NED: u along the horizontal axis `axis_rad` (clockwise from north), v right, w down."""
    ug = p.sigma_u_m_s * state.u
    vg = p.sigma_u_m_s * (_SQRT3 * state.v1 + (1.0 - _SQRT3) * state.v2)
    wg = p.sigma_w_m_s * (_SQRT3 * state.w1 + (1.0 - _SQRT3) * state.w2)
    c, s = math.cos(axis_rad), math.sin(axis_rad)
    return (c * ug - s * vg, s * ug + c * vg, wg)


# --------------------------------------------------------------------------------------------------- per vehicle
_BLOCK = 4096  # noise draws per refill (five per step)


@dataclass
class WindField:
    """One vehicle's wind: the config, its turbulence filter and its own generator (run-time bookkeeping).

    `wind_ned_m_s` is the air velocity at the vehicle for the current step; `advance` moves it one step on.
    """

    config: WindConfig
    rng: np.random.Generator
    t_s: float = 0.0
    turbulence: TurbulenceState = field(default_factory=TurbulenceState)
    wind_ned_m_s: Vec3 = CALM

    def __post_init__(self) -> None:
        cfg = self.config
        self._steady = from_direction_ned(cfg.speed_m_s, cfg.from_deg)
        # the turbulence axes: along the mean wind (where it goes), north when calm
        self._axis_rad = math.radians(cfg.from_deg + 180.0) if cfg.speed_m_s > 0.0 else 0.0
        self._gust_dir = from_direction_ned(1.0, cfg.gust.from_deg) if cfg.gust is not None else CALM
        self._turbulent = cfg.turbulence != "none"
        self._buf: list[float] = []
        self._i = 0
        self._params = dryden_params(0.0, cfg.turbulence) if self._turbulent else None
        self._params_height_m = 0.0
        if self._turbulent:
            self.turbulence = stationary_turbulence(self._draw())
        self.wind_ned_m_s = self._total(self.t_s, 0.0)

    def _draw(self) -> tuple[float, ...]:
        i = self._i
        if i + 5 > len(self._buf):
            self._buf = self.rng.standard_normal(_BLOCK * 5).tolist()
            i = 0
        self._i = i + 5
        return tuple(self._buf[i : i + 5])

    def _total(self, t_s: float, height_m: float) -> Vec3:
        n, e, d = self._steady
        gust = self.config.gust
        if gust is not None:
            g = gust_speed_m_s(gust, t_s)
            n += g * self._gust_dir[0]
            e += g * self._gust_dir[1]
        if self._turbulent:
            if abs(height_m - self._params_height_m) > PARAMS_HEIGHT_STEP_M:
                self._params = dryden_params(height_m, self.config.turbulence)
                self._params_height_m = height_m
            tn, te, td = turbulence_ned(self.turbulence, self._params, self._axis_rad)
            n, e, d = n + tn, e + te, d + td
        return (n, e, d)

    def advance(self, dt_s: float, height_m: float, velocity_ned_m_s: Vec3) -> Vec3:
        """Step to t + dt_s for a vehicle now at `height_m` above the ground moving at `velocity_ned_m_s`."""
        self.t_s += dt_s
        if self._turbulent:
            p = self._params
            assert p is not None
            w = self.wind_ned_m_s
            speed = math.hypot(velocity_ned_m_s[0] - w[0], velocity_ned_m_s[1] - w[1], velocity_ned_m_s[2] - w[2])
            self.turbulence = turbulence_step(self.turbulence, dt_s, p, speed, self._draw())
        elif self.config.gust is None:
            return self.wind_ned_m_s  # steady: nothing changes
        self.wind_ned_m_s = self._total(self.t_s, height_m)
        return self.wind_ned_m_s
