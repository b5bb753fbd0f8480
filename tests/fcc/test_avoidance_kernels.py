"""The steering behaviours' compiled scans (fcc/avoidance/kernels.py, the stopping guard's and the movers'
guard's kernels) give their Python functions' floats, on random pictures of every kind."""

from __future__ import annotations

import math

import numpy as np

from fcc.avoidance import AvoidanceParams, ObstacleSet
from fcc.avoidance.kernels import closest_threat, first_blocker
from fcc.avoidance.steering import _arrays
from fcc.avoidance.stopping import _limit_approach


def _pictures(count: int, seed: int):  # noqa: ANN202
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n = int(rng.integers(1, 30))
        moving = rng.random() < 0.6
        v = rng.uniform(-3, 3, (n, 2)) * (rng.random((n, 1)) < 0.7) if moving else None
        obs = ObstacleSet.build(rng.uniform(-30, 30, (n, 2)), rng.uniform(0.3, 3.0, n), v, rng.choice([1, 2, 4], n))
        yield rng, obs, AvoidanceParams(sources=int(rng.choice([7, 5, 3]))), obs.z - complex(*rng.uniform(-5, 5, 2))


def test_closest_threat_and_first_blocker_equal_their_python_functions() -> None:
    found = 0
    for rng, obs, p, d in _pictures(600, 3):
        e, r_lmin, movers = _arrays(obs, p)
        w, wm = rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2)
        s = math.hypot(*w)
        reach = math.inf if rng.random() < 0.5 else float(rng.uniform(5.0, 50.0))
        exclude = int(rng.integers(-1, len(obs)))
        args = (d, obs.vconj, e, r_lmin, movers, obs.source, p.sources, exclude, obs.moving, w[0], w[1], wm[0],
                wm[1], w[0] / s, -w[1] / s, p.look_ahead_s, reach)  # fmt: skip
        k = closest_threat(*args)
        assert k == closest_threat.py_func(*args)
        seg = complex(*rng.uniform(-20, 20, 2))
        length = abs(seg)
        u = seg.conjugate() / length
        args = (d, obs.vz, e, obs.source, p.sources, exclude, obs.moving, seg.real, seg.imag, length,
                length / float(rng.uniform(0.3, 6.0)), u.real, u.imag)  # fmt: skip
        j = first_blocker(*args)
        assert j == first_blocker.py_func(*args)
        found += (k >= 0) + (j >= 0)
    assert found > 300  # threats and blockers found often, not only the empty answer


def test_the_stopping_guard_equals_its_python_function() -> None:
    cut = 0
    for rng, obs, p, d in _pictures(600, 4):
        v, now = rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2)
        s = p.stopping
        shares = rng.choice((0.5, 1.0), len(obs))  # another RUAV's share, and the whole cut
        args = (v[0], v[1], d / 4.0, obs.radii_m, obs.vz, p.vehicle_radius_m, s.brake_accel_m_s2, s.reaction_s,
                s.clearance_m, now[0], now[1], shares)  # fmt: skip
        got = _limit_approach(*args)
        assert got == _limit_approach.py_func(*args)
        cut += got != (v[0], v[1])
    assert cut > 100  # the guard cut the command in many of them
