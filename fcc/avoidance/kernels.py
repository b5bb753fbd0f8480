"""The steering behaviours' scans over every obstacle, compiled with numba (docs/avoidance.md, "Cost").

Each FCC cycle runs a handful of scans over the whole picture: the closest threat in the detection boxes, the
first obstacle on a straight path (and the stopping guard: fcc/avoidance/stopping.py). Written as numpy
expressions they cost a few microseconds each in call overhead alone, at any number of obstacles; as loops over
plain floats they cost less than one.
Each kernel does the arithmetic of the numpy expression it replaced: complex products as (ac - bd, ad + bc), a
complex divided by a real one as numpy divides (times its reciprocal). |z| is sqrt(x^2 + y^2) (``norm``): numpy's
absolute value, CPython's math.hypot and the C library's hypot are three algorithms, and the kernels, compiled
without fast-math, must give their ``py_func``'s floats (tests/fcc/test_avoidance_kernels.py). Against the numpy
expressions they differ in the last bits of a distance.

Obstacles come as the ObstacleSet's arrays: d = centers - own position (complex n + i e), their velocities or
conjugates (complex), E_br and r + l_dmin per obstacle, the movers (bool), the source codes (int).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fcc.avoidance.obstacles import ALL_SOURCES  # a global: numba freezes it into the kernels


@njit(cache=True)
def norm(x: float, y: float) -> float:
    """|(x, y)| as sqrt(x^2 + y^2): CPython's math.hypot is its own algorithm, numba's the C library's, and the
    kernels must give their py_func's floats."""
    return math.sqrt(x * x + y * y)


@njit(cache=True)
def closest_threat(d: np.ndarray, vconj: np.ndarray, e: np.ndarray, r_lmin: np.ndarray, movers: np.ndarray,
                   source: np.ndarray, sources: int, exclude: int, moving: bool, w_n: float, w_e: float,
                   wm_n: float, wm_e: float, u_n: float, u_e: float, look_ahead_s: float,
                   reach_m: float) -> int:  # fmt: skip
    """ODA steps 1-6 (``steering._detect_core``): the index of the obstacle whose box intersection x_ip is
    closest, or -1. A picture with no mover: one box along own velocity w (u = conj(w) / |w|). Else a box per
    obstacle along the velocity relative to it, the own velocity w for a static one and wm for a mover. A static
    obstacle whose x_ip lies beyond ``reach_m`` is no threat."""
    n = d.size
    s = norm(w_n, w_e)
    if not moving and s == 0.0:
        return -1
    best, best_x, count, only = -1, math.inf, 0, -1
    for k in range(n):
        dr, di = d[k].real, d[k].imag
        if moving:
            on, oe = (wm_n, -wm_e) if movers[k] else (w_n, -w_e)  # conj(own)
            rr, ri = on - vconj[k].real, oe - vconj[k].imag  # conj(v_rel)
            rs = norm(rr, ri)
            lx, ly = dr * rr - di * ri, dr * ri + di * rr  # |v_rel| (C_x + i C_y)
            if not (lx >= 0.0 and abs(ly) < e[k] * rs and norm(dr, di) < r_lmin[k] + look_ahead_s * rs):
                continue
        else:
            rs = 1.0
            lx, ly = dr * u_n - di * u_e, dr * u_e + di * u_n
            if not (lx >= 0.0 and abs(ly) < e[k] and norm(dr, di) < r_lmin[k] + look_ahead_s * s):
                continue
        if (sources != ALL_SOURCES and (source[k] & sources) == 0) or k == exclude:
            continue
        count += 1
        only = k
        cx, cy = (lx / rs, ly / rs) if moving else (lx, ly)
        h = math.sqrt(max(e[k] * e[k] - cy * cy, 0.0))
        x_ip = cx - h if cx - h > 0.0 else cx + h  # step 5: where the center line enters the expanded circle
        if reach_m != math.inf and not (x_ip <= reach_m or movers[k]):
            continue
        if x_ip < best_x:
            best, best_x = k, x_ip
    if count <= 1 and reach_m == math.inf:
        return only
    return best


@njit(cache=True)
def first_blocker(d: np.ndarray, vz: np.ndarray, e: np.ndarray, source: np.ndarray, sources: int, exclude: int,
                  moving: bool, seg_n: float, seg_e: float, length: float, time_s: float, u_n: float,
                  u_e: float) -> int:  # fmt: skip
    """The obstacle whose E_br the straight path ``seg`` (from the vehicle, of ``length``, flown in ``time_s``)
    meets first, by the closest approach's place along it, or -1 (``steering._first_blocker``). Static picture:
    u = conj(seg) / length. An E_br below 0 never blocks."""
    best, best_t = -1, math.inf
    for k in range(d.size):
        dr, di = d[k].real, d[k].imag
        if moving:  # the obstacle's frame: the path relative to it, rotated onto its x axis
            rn, re = seg_n - vz[k].real * time_s, seg_e - vz[k].imag * time_s
            rl = norm(rn, re)
            qr, qi = dr * rn - di * (-re), dr * (-re) + di * rn  # d conj(rel)
            inv = 1.0 / max(rl, 1e-9)
            qr, qi = (qr + qi * 0.0) * inv, (qi - qr * 0.0) * inv
            t = min(max(qr, 0.0), rl)
        else:
            qr, qi = dr * u_n - di * u_e, dr * u_e + di * u_n
            t = min(max(qr, 0.0), length)
        if not norm(qr - t, qi) < e[k]:
            continue
        if (sources != ALL_SOURCES and (source[k] & sources) == 0) or k == exclude:
            continue
        if t < best_t:
            best, best_t = k, t
    return best
