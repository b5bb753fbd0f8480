"""plant/wind.py: the steady wind, the 1-cosine gust, and Dryden turbulence against MIL-F-8785C's spectra."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from plant.wind import (
    KT_M_S,
    Gust,
    TurbulenceState,
    WindConfig,
    WindField,
    analytic_psd,
    dryden_params,
    from_direction_ned,
    gust_speed_m_s,
    stationary_turbulence,
    turbulence_ned,
    turbulence_step,
)


def test_meteorological_direction() -> None:
    # from the west blows toward the east; from the north toward the south
    assert from_direction_ned(5.0, 270.0) == pytest.approx((0.0, 5.0, 0.0), abs=1e-12)
    assert from_direction_ned(5.0, 0.0) == pytest.approx((-5.0, 0.0, 0.0), abs=1e-12)
    assert from_direction_ned(2.0, 45.0) == pytest.approx((-math.sqrt(2), -math.sqrt(2), 0.0))


def test_one_minus_cosine_gust() -> None:
    g = Gust(start_s=10.0, duration_s=4.0, amplitude_m_s=6.0, from_deg=90.0)
    assert gust_speed_m_s(g, 9.99) == 0.0
    assert gust_speed_m_s(g, 14.01) == 0.0
    assert gust_speed_m_s(g, 12.0) == pytest.approx(6.0)
    assert gust_speed_m_s(g, 11.0) == pytest.approx(3.0)
    field = WindField(WindConfig(speed_m_s=2.0, from_deg=0.0, gust=g), np.random.default_rng(0))
    winds = [field.advance(0.004, 10.0, (0.0, 0.0, 0.0)) for _ in range(5000)]  # 20 s
    assert min(w[1] for w in winds) == pytest.approx(-6.0, abs=1e-3)  # from the east: toward -E, on the steady
    assert all(w[0] == pytest.approx(-2.0) for w in winds)
    assert winds[-1] == pytest.approx((-2.0, 0.0, 0.0))


def test_gust_blows_from_its_direction() -> None:
    g = Gust(start_s=0.0, duration_s=2.0, amplitude_m_s=4.0, from_deg=90.0)  # from the east: toward -E
    field = WindField(WindConfig(gust=g), np.random.default_rng(0))
    w = field.advance(1.0, 10.0, (0.0, 0.0, 0.0))
    assert w == pytest.approx((0.0, -4.0, 0.0), abs=1e-9)


def test_dryden_intensities_and_scales() -> None:
    # MIL-F-8785C at h = 100 ft (30.48 m), light: sigma_w = 0.1 * 15 kt, L_w = h
    p = dryden_params(30.48, "light")
    k = 0.177 + 0.000823 * 100.0
    assert p.sigma_w_m_s == pytest.approx(1.5 * KT_M_S)
    assert p.sigma_u_m_s == pytest.approx(1.5 * KT_M_S / k**0.4)
    assert p.length_w_m == pytest.approx(30.48)
    assert p.length_u_m == pytest.approx(100.0 / k**1.2 * 0.3048)
    assert dryden_params(30.48, "severe").sigma_w_m_s == pytest.approx(3 * p.sigma_w_m_s)
    # below 10 ft the 10 ft values hold
    assert dryden_params(0.0, "light") == dryden_params(3.048, "light")


def _series(n: int, dt: float, speed: float, height: float, seed: int) -> np.ndarray:
    p = dryden_params(height, "moderate")
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((n, 5)).tolist()
    st = stationary_turbulence(tuple(rng.standard_normal(5)))
    out = np.empty((n, 3))
    for i in range(n):
        st = turbulence_step(st, dt, p, speed, noise[i])
        out[i] = turbulence_ned(st, p, 0.0)  # axis north: u = N, v = E, w = D
    return out


def test_dryden_spectra_match_the_analytic_psd() -> None:
    """Welch PSD of a long seeded series against Phi_u, Phi_v, Phi_w: every band's mean within 15 %.

    Moderate, 40 m/s at 30 m (T_u = 3.8 s, T_w = 0.75 s), 2^17 samples of 20 ms (44 min; the discretization is
    exact at any step, so a long step keeps the test short), Welch segments of 2^12 samples; six log-spaced bands
    from 0.1 to 5 Hz. Variances within 10 % of sigma^2 (the series is 690 T_u long: its variance estimate
    scatters by about 5 %).
    """
    dt, speed, height = 0.02, 40.0, 30.0
    x = _series(2**17, dt, speed, height, seed=3)
    p = dryden_params(height, "moderate")
    f, pxx = welch(x, fs=1.0 / dt, nperseg=2**12, axis=0)
    edges = np.geomspace(0.1, 5.0, 7)
    for axis, phi in enumerate(analytic_psd(f, p, speed)):
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            band = (f >= lo) & (f < hi)
            ratio = pxx[band, axis].mean() / phi[band].mean()
            assert abs(ratio - 1.0) < 0.15, (axis, lo, hi, ratio)
    sig = (p.sigma_u_m_s, p.sigma_u_m_s, p.sigma_w_m_s)
    for axis in range(3):
        assert x[:, axis].var() == pytest.approx(sig[axis] ** 2, rel=0.10)


def test_filters_hold_their_variance_at_any_step() -> None:
    # the exact discretization: a 0.1 s step gives the same stationary variance as 4 ms
    p = dryden_params(10.0, "light")
    rng = np.random.default_rng(5)
    st = TurbulenceState()
    ws = []
    for _ in range(40000):
        st = turbulence_step(st, 0.1, p, 5.0, tuple(rng.standard_normal(5)))
        ws.append(turbulence_ned(st, p, 0.0)[2])
    assert np.var(ws[2000:]) == pytest.approx(p.sigma_w_m_s**2, rel=0.05)


def test_fields_are_seeded_and_independent() -> None:
    cfg = WindConfig(speed_m_s=5.0, from_deg=270.0, turbulence="light")

    def run(seed: int) -> list[tuple[float, float, float]]:
        wf = WindField(cfg, np.random.default_rng(seed))
        return [wf.advance(0.004, 10.0, (0.0, 0.0, 0.0)) for _ in range(500)]

    a, b, c = run(1), run(1), run(2)
    assert a == b
    assert a != c
    mean_e = np.mean([w[1] for w in run(1)])
    assert 0.0 < mean_e < 10.0  # blows toward the east around its steady 5 m/s


def test_bad_turbulence_level() -> None:
    with pytest.raises(ValueError, match="turbulence"):
        WindConfig(turbulence="storm")
