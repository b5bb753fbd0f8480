"""The movers' guard of the steering behaviours: the command checked against every mover's collision cone at once.

The box method steers around one obstacle at a time, the closest intersection. Among several RUAVs that one
changes from cycle to cycle, and the tangent of one can aim at another (docs/avoidance.md, rule 14). This is the
detection box over several obstacles at once, in velocity space: a command is in conflict with a mover when, held
for ``horizon_s``, it carries the vehicle into the mover's E_br (relative motion, the mover moving on; the
velocity obstacle of Fiorini and Shiller, truncated at the horizon). A command in conflict with none passes
unchanged. Otherwise the nearest candidate that is in conflict with none is flown: the command turned by steps
of ``turn_step_deg`` (right before left: the way every RUAV gives way, rule 1) and slowed by steps of a quarter.
When every candidate is in conflict, the one whose first conflict comes latest.

The vehicle does not fly a command at once: its velocity turns toward it at about ``accel_m_s2`` (OA_TURN_ACC),
and a turn of 90 deg at 5 m/s takes 2.4 s, most of the horizon. So the path checked is the one flown from the
velocity now (rule 15): the turn, then the command held. With ``accel_m_s2`` infinite, or no velocity given, it
is the straight velocity obstacle.

The checks run once per FCC cycle over every mover, and the candidates' over 77 commands, so they are numba
kernels over plain floats (as the estimator's: fcc/estimation/kernels.py); ``py_func`` gives the same floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from fcc.avoidance.kernels import norm

# One straight piece of the path flown: start time (s), start point (n, e; m), velocity (n, e; m/s), duration (s).
Piece = tuple[float, float, float, float, float, float]


@dataclass(frozen=True, slots=True)
class CrowdParams:
    horizon_s: float = 3.0  # how long a command is held in the check
    turn_step_deg: float = 10.0  # the candidates' spacing in direction
    max_turn_deg: float = 90.0  # the farthest a candidate turns off the command
    left_penalty_m_s: float = 0.2  # a turn left counts this much farther than the same turn right
    accel_m_s2: float = 3.0  # how fast the vehicle's velocity turns toward a command (OA_TURN_ACC); inf: at once
    escape_speed_m_s: float = 3.0  # a stopped vehicle in a mover's way leaves it at up to this (rule 18)
    # Rule 22: a mover ahead going the vehicle's way (both within this of the vehicle's course) that the vehicle
    # catches up on (by follow_closing_m_s or more) may turn back, as a patrol does at the end of its beat; its
    # reversed cone is checked too (0: off). Not a RUAV flying on with the stream at the same speed.
    follow_cone_deg: float = 60.0
    follow_closing_m_s: float = 0.5


@njit(cache=True)
def _pieces(cn: float, ce: float, v0n: float, v0e: float, horizon_s: float, accel_m_s2: float,
            ) -> tuple[Piece, Piece, Piece]:  # fmt: skip
    """The path flown under the command (cn, ce) from the velocity (v0n, v0e) (NaN: none given): two chords of
    the turn's parabola p(t) = v0 t + dv t^2 / (2 T) (within |dv|^2 / (32 a) of it), then on at the velocity
    reached by the horizon. Without a turn, the first two pieces last 0 s."""
    if math.isnan(v0n) or math.isinf(accel_m_s2):
        v0n, v0e = cn, ce
    dvn, dve = cn - v0n, ce - v0e
    full = norm(dvn, dve) / accel_m_s2  # how long the whole change takes
    turn = full if full < horizon_s else horizon_s
    frac = turn / full if full > 0.0 else 1.0  # the share of dv reached by then
    half = 0.5 * turn
    u1n, u1e = v0n + dvn * (0.25 * frac), v0e + dve * (0.25 * frac)  # the mean velocity up to turn / 2
    u2n, u2e = v0n + dvn * (0.75 * frac), v0e + dve * (0.75 * frac)  # and from there to the turn's end
    p1n, p1e = u1n * half, u1e * half
    return (
        (0.0, 0.0, 0.0, u1n, u1e, half),
        (half, p1n, p1e, u2n, u2e, half),
        (turn, p1n + u2n * half, p1e + u2e * half, v0n + dvn * frac, v0e + dve * frac, math.inf),
    )


@njit(cache=True)
def _first_conflict(cn: float, ce: float, v0n: float, v0e: float, d: np.ndarray, vo: np.ndarray, e: np.ndarray,
                    horizon_s: float, accel_m_s2: float, stop_before_s: float) -> float:  # fmt: skip
    """When the path flown under the command (``_pieces``) first enters a mover's E_br (inf: never), or, as soon
    as one is found earlier than ``stop_before_s``, that one. d: the movers' centers relative to the vehicle,
    vo: their velocities (complex n + i e), e: their E_br. Already inside one: 0 while closing on it, else never.

    Per piece, relative to the mover: b = d . rel (> 0 while closing), x = d x rel, a = |rel|^2; the line passes
    inside E_br when a e^2 - x^2 > 0, entering at (b - sqrt(a e^2 - x^2)) / a."""
    best = math.inf
    for t0, pn, pe, un, ue, dur in _pieces(cn, ce, v0n, v0e, horizon_s, accel_m_s2):
        if dur <= 0.0 or t0 >= best:
            continue
        for k in range(d.size):
            von, voe = vo[k].real, vo[k].imag
            dn, de = d[k].real + von * t0 - pn, d[k].imag + voe * t0 - pe  # the mover from the piece's start
            rn, re = un - von, ue - voe
            b = dn * rn + de * re
            x = de * rn - dn * re
            a = rn * rn + re * re
            disc = a * (e[k] * e[k]) - x * x
            if b > 0.0 and disc > 0.0:
                t = (b - math.sqrt(disc)) / a
                t = t if t > 0.0 else 0.0
                if t < dur and t0 + t < best:
                    best = t0 + t
                    if best < stop_before_s:
                        return best
    return best


@njit(cache=True)
def _clear(vn: float, ve: float, v0n: float, v0e: float, d: np.ndarray, vo: np.ndarray, e: np.ndarray,
           horizon_s: float, accel_m_s2: float, turn_step_deg: float, max_turn_deg: float,
           left_penalty_m_s: float) -> tuple[float, float]:  # fmt: skip
    """``clear_of_movers`` over floats: the candidates in order of cost (distance from the command, plus the
    penalty for a left turn; ties: the lower index), the first free one; none free: the latest conflict."""
    steps = int(max_turn_deg // turn_step_deg)
    n_turn = 2 * steps + 1
    count = 4 * n_turn + 1
    cand_n, cand_e, cost = np.zeros(count), np.zeros(count), np.zeros(count)
    i = 0
    for fraction in (1.0, 0.75, 0.5, 0.25):
        for j in range(-steps, steps + 1):
            ang = math.radians(turn_step_deg) * j  # NE as n + i e: a positive angle turns right
            c, s = math.cos(ang), math.sin(ang)
            cand_n[i] = (vn * c - ve * s) * fraction
            cand_e[i] = (vn * s + ve * c) * fraction
            dn, de = cand_n[i] - vn, cand_e[i] - ve
            cost[i] = norm(dn, de) + (left_penalty_m_s if j < 0 else 0.0)
            i += 1
    cost[count - 1] = norm(vn, ve)  # the last candidate: hover
    order = np.argsort(cost, kind="mergesort")
    for k in order:
        if _first_conflict(cand_n[k], cand_e[k], v0n, v0e, d, vo, e, horizon_s, accel_m_s2, horizon_s) >= horizon_s:
            return cand_n[k], cand_e[k]
    latest, pick = -1.0, -1
    when = np.empty(count)
    for k in range(count):
        when[k] = _first_conflict(cand_n[k], cand_e[k], v0n, v0e, d, vo, e, horizon_s, accel_m_s2, -math.inf)
        latest = when[k] if when[k] > latest else latest
    for k in order:
        if when[k] >= latest - 1e-9:
            pick = k
            break
    return cand_n[pick], cand_e[pick]


@njit(cache=True)
def _min_gap(cn: float, ce: float, v0n: float, v0e: float, d: np.ndarray, vo: np.ndarray, e: np.ndarray,
             horizon_s: float, accel_m_s2: float) -> float:  # fmt: skip
    """The least clearance to any E_br (negative: inside) along the path flown under the command (``_pieces``)
    within the horizon; d, vo, e as in ``_first_conflict``."""
    least = math.inf
    for t0, pn, pe, un, ue, dur in _pieces(cn, ce, v0n, v0e, horizon_s, accel_m_s2):
        span = min(dur, horizon_s - t0)
        if span <= 0.0:
            continue
        for k in range(d.size):
            von, voe = vo[k].real, vo[k].imag
            rn, re = d[k].real + von * t0 - pn, d[k].imag + voe * t0 - pe  # the obstacle from the piece's start
            wn, we = von - un, voe - ue  # and how it moves relative to the vehicle
            ww = wn * wn + we * we
            tau = 0.0 if ww < 1e-12 else min(max(-(rn * wn + re * we) / ww, 0.0), span)
            gap = norm(rn + wn * tau, re + we * tau) - e[k]
            least = gap if gap < least else least
    return least


@njit(cache=True)
def _escape(v0n: float, v0e: float, d: np.ndarray, vo: np.ndarray, e: np.ndarray, horizon_s: float,
            accel_m_s2: float, turn_step_deg: float, speed_m_s: float) -> tuple[float, float]:  # fmt: skip
    """Rule 18: a stopped (zero) command in a mover's way. The candidates: staying, and every direction at
    ``speed_m_s`` and half of it, in order of how far each is from the velocity now; the first whose path keeps
    out of every E_br, none: the one that keeps farthest out (or least far in: already inside one, no path is
    out of it at once)."""
    steps = int(360.0 // turn_step_deg)
    count = 2 * steps + 1
    cand_n, cand_e, cost = np.zeros(count), np.zeros(count), np.zeros(count)
    has_v0 = not math.isnan(v0n)
    cost[0] = norm(v0n, v0e) if has_v0 else 0.0  # candidate 0: stay stopped
    i = 1
    for fraction in (1.0, 0.5):
        for j in range(steps):
            ang = math.radians(turn_step_deg) * j
            cand_n[i], cand_e[i] = speed_m_s * fraction * math.cos(ang), speed_m_s * fraction * math.sin(ang)
            cost[i] = norm(cand_n[i] - v0n, cand_e[i] - v0e) if has_v0 else speed_m_s * fraction
            i += 1
    order = np.argsort(cost, kind="mergesort")
    best, pick = -math.inf, 0
    for k in order:
        gap = _min_gap(cand_n[k], cand_e[k], v0n, v0e, d, vo, e, horizon_s, accel_m_s2)
        if gap >= 0.0:
            return cand_n[k], cand_e[k]
        if gap > best + 1e-9:
            best, pick = gap, k
    return cand_n[pick], cand_e[pick]


@njit(cache=True)
def _guard(vn: float, ve: float, v0n: float, v0e: float, z: np.ndarray, vo: np.ndarray, e: np.ndarray,
           speed: np.ndarray, zs: np.ndarray, es: np.ndarray, dt_s: float, pn: float, pe: float, horizon_s: float,
           accel_m_s2: float, turn_step_deg: float, max_turn_deg: float, left_penalty_m_s: float,
           escape_speed_m_s: float, follow_cone_deg: float, follow_closing_m_s: float,
           ) -> tuple[float, float]:  # fmt: skip
    """``guard_command`` over floats: the obstacles that can meet the vehicle within the horizon, the check of
    the command against the movers (and the reversed ones of those followed, rule 22), and when it is in
    conflict, the candidates (``_clear``; ``_escape`` for a stopped command) against both."""
    stopped = norm(vn, ve) < 1e-6
    reach = max(norm(vn, ve), norm(v0n, v0e), escape_speed_m_s if stopped else 0.0)
    n = 2 * z.size + zs.size
    d, vs, ee = np.empty(n, np.complex128), np.zeros(n, np.complex128), np.empty(n)
    m = 0
    for k in range(z.size):  # the movers moved on to now, those that can meet the vehicle
        dk = complex(z[k].real + vo[k].real * dt_s - pn, z[k].imag + vo[k].imag * dt_s - pe)
        if norm(dk.real, dk.imag) - e[k] < (reach + speed[k]) * horizon_s:
            d[m], vs[m], ee[m] = dk, vo[k], e[k]
            m += 1
    if m == 0:
        return vn, ve
    # rule 22: the course is the velocity now (the command's without one); a mover followed is ahead within the
    # cone, goes the same way within it, and is caught up on
    un, ue = (vn, ve) if math.isnan(v0n) else (v0n, v0e)
    own = norm(un, ue)
    cos_cone = math.cos(math.radians(follow_cone_deg))
    if follow_cone_deg > 0.0 and own > 0.5:
        un, ue = un / own, ue / own
        for k in range(m):
            dist, vk = norm(d[k].real, d[k].imag), norm(vs[k].real, vs[k].imag)
            ahead = d[k].real * un + d[k].imag * ue > cos_cone * dist
            along = vs[k].real * un + vs[k].imag * ue
            same_way = vk > 0.5 and along > cos_cone * vk
            if ahead and same_way and own - along >= follow_closing_m_s:
                d[m], vs[m], ee[m] = d[k], -vs[k], ee[k]
                m += 1
    movers = m
    for k in range(zs.size):  # then the static ones within reach, standing still
        dk = complex(zs[k].real - pn, zs[k].imag - pe)
        if norm(dk.real, dk.imag) - es[k] < reach * horizon_s:
            d[m], ee[m] = dk, es[k]
            m += 1
    d, vs, ee = d[:m], vs[:m], ee[:m]
    if _first_conflict(vn, ve, v0n, v0e, d[:movers], vs[:movers], ee[:movers], horizon_s, accel_m_s2,
                       horizon_s) >= horizon_s:  # fmt: skip
        return vn, ve
    if stopped:  # braked (both ways blocked) or hovering, with a mover coming: out of its way
        if escape_speed_m_s <= 0.0:
            return vn, ve
        return _escape(v0n, v0e, d, vs, ee, horizon_s, accel_m_s2, turn_step_deg, escape_speed_m_s)
    return _clear(vn, ve, v0n, v0e, d, vs, ee, horizon_s, accel_m_s2, turn_step_deg, max_turn_deg, left_penalty_m_s)


def guard_command(v: complex, v0: complex, movers: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                  statics: tuple[np.ndarray, np.ndarray], dt_s: float, position: complex,
                  p: CrowdParams) -> complex:  # fmt: skip
    """Rules 14-16 in one call per FCC cycle. ``movers``: centers at the picture's time, velocities, E_br and
    speeds, moved on by ``dt_s`` to now; ``statics``: the static obstacles' centers and E_br. Those that can
    meet the vehicle at ``position`` within the horizon are kept; the command ``v`` is checked against the
    movers along the path flown from the velocity ``v0``, and when it is in conflict, replaced by the nearest
    candidate that enters no mover's E_br and no static one's (``clear_of_movers``): a turn away from a RUAV must
    not be a turn into a pole (rule 16)."""
    z, vo, e, speed = movers
    n, e_ = _guard(v.real, v.imag, v0.real, v0.imag, z, vo, e, speed, statics[0], statics[1], dt_s, position.real,
                   position.imag, p.horizon_s, p.accel_m_s2, p.turn_step_deg, p.max_turn_deg,
                   p.left_penalty_m_s, p.escape_speed_m_s, p.follow_cone_deg, p.follow_closing_m_s)  # fmt: skip
    return complex(n, e_)


def _v0(v0: complex | None) -> tuple[float, float]:
    return (math.nan, math.nan) if v0 is None else (v0.real, v0.imag)


def first_conflict_s(cand: np.ndarray, d: np.ndarray, vo: np.ndarray, e: np.ndarray, v0: complex | None = None,
                     p: CrowdParams = CrowdParams()) -> np.ndarray:  # fmt: skip
    """Per candidate command (complex NE), when the path flown from the velocity ``v0`` first enters any mover's
    E_br (inf: never); d, vo, e as in ``_first_conflict``."""
    d, vo, e = np.asarray(d, complex), np.asarray(vo, complex), np.asarray(e, float)
    v0n, v0e = _v0(v0)
    return np.array([_first_conflict(c.real, c.imag, v0n, v0e, d, vo, e, p.horizon_s, p.accel_m_s2, -math.inf)
                     for c in np.asarray(cand, complex)])  # fmt: skip


def in_conflict(v: complex, d: np.ndarray, vo: np.ndarray, e: np.ndarray, v0: complex | None = None,
                p: CrowdParams = CrowdParams()) -> bool:  # fmt: skip
    """Whether the command ``v`` enters some mover's E_br within the horizon (stopping at the first such)."""
    v0n, v0e = _v0(v0)
    return _first_conflict(v.real, v.imag, v0n, v0e, d, vo, e, p.horizon_s, p.accel_m_s2, p.horizon_s) < p.horizon_s


def clear_of_movers(v: complex, d: np.ndarray, vo: np.ndarray, e: np.ndarray, p: CrowdParams,
                    v0: complex | None = None) -> complex:  # fmt: skip
    """The command ``v`` (NE as a complex), or the nearest candidate whose path from the velocity ``v0`` no
    mover's cone holds within the horizon; all held: the one whose first conflict comes latest."""
    if d.size == 0 or not in_conflict(v, d, vo, e, v0, p):
        return v
    if abs(v) < 1e-6:
        return v  # hovering: nothing to turn; the box method brakes or creeps
    v0n, v0e = _v0(v0)
    n, e_ = _clear(v.real, v.imag, v0n, v0e, d, vo, e, p.horizon_s, p.accel_m_s2, p.turn_step_deg, p.max_turn_deg,
                   p.left_penalty_m_s)  # fmt: skip
    return complex(n, e_)
