"""The movers' guard of the steering behaviours: the command checked against every mover's collision cone at once.

The box method steers around one obstacle at a time, the closest intersection. Among several RUAVs that one
changes from cycle to cycle, and the tangent of one can aim at another (docs/avoidance.md, rule 14). This is the
detection box over several obstacles at once, in velocity space: a command is in conflict with a mover when, held
for ``horizon_s``, it carries the vehicle into the mover's E_br (relative motion, the mover moving on; the
velocity obstacle of Fiorini and Shiller, truncated at the horizon). A command in conflict with none passes
unchanged. Otherwise the nearest candidate that is in conflict with none is flown: the command turned by steps
of ``turn_step_deg`` (right before left: the way every RUAV gives way, rule 1) and slowed by steps of a quarter.
When every candidate is in conflict, the one whose first conflict comes latest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class CrowdParams:
    horizon_s: float = 3.0  # how long a command is held in the check
    turn_step_deg: float = 10.0  # the candidates' spacing in direction
    max_turn_deg: float = 90.0  # the farthest a candidate turns off the command
    left_penalty_m_s: float = 0.2  # a turn left counts this much farther than the same turn right


def _candidates(v: complex, p: CrowdParams) -> tuple[np.ndarray, np.ndarray]:
    """Candidate velocities around ``v`` (turned, slowed) and what each costs: its distance from v, plus the
    penalty for turning left."""
    steps = int(p.max_turn_deg // p.turn_step_deg)
    angles = np.radians(p.turn_step_deg) * np.arange(-steps, steps + 1)
    turned = v * np.exp(1j * angles)  # NE as n + i e: a positive angle turns right
    fractions = np.array([1.0, 0.75, 0.5, 0.25])
    cand = np.concatenate([(turned[None, :] * fractions[:, None]).ravel(), [0j]])
    cost = np.abs(cand - v)
    left = np.concatenate([np.tile(angles < 0.0, fractions.size), [False]])
    return cand, cost + np.where(left, p.left_penalty_m_s, 0.0)


def first_conflict_s(cand: np.ndarray, d: np.ndarray, vo: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Per candidate velocity, when it first enters any mover's E_br (inf: never). d: the movers' centers relative
    to the vehicle, vo: their velocities, e: their E_br. Already inside one: 0 while closing on it, else never."""
    rel = cand[:, None] - vo[None, :]  # the vehicle's motion relative to each mover
    b = (d[None, :] * rel.conj()).real  # d . rel: > 0 while closing
    a = np.abs(rel) ** 2
    c = np.abs(d) ** 2 - e * e  # < 0: inside
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (b - np.sqrt(np.maximum(disc, 0.0))) / a
    hit = (disc > 0.0) & (b > 0.0) & (a > 1e-12)
    t = np.where(hit, np.maximum(t, 0.0), np.inf)
    t = np.where(c[None, :] < 0.0, np.where(b > 0.0, 0.0, np.inf), t)
    return t.min(axis=1)


def in_conflict(v: complex, d: np.ndarray, vo: np.ndarray, e: np.ndarray, horizon_s: float) -> bool:
    """Whether ``v`` enters some mover's E_br within ``horizon_s``: ``first_conflict_s`` of the one velocity,
    in fewer array operations (every cycle checks its command; only a command in conflict needs the candidates).
    With the cross term x = d x rel, the entry is at (b - sqrt(|rel|^2 e^2 - x^2)) / |rel|^2."""
    rel = v - vo
    q = d * rel.conj()  # b + i x: along and across the relative motion, times |rel|
    b, x = q.real, q.imag
    a = rel.real * rel.real + rel.imag * rel.imag
    disc = a * (e * e) - x * x  # > 0: the line of the relative motion passes inside E_br
    hit = (b > 0.0) & (disc > 0.0)
    if not hit.any():
        return False
    return bool(np.any(b[hit] - np.sqrt(disc[hit]) < horizon_s * a[hit]))


def clear_of_movers(v: complex, d: np.ndarray, vo: np.ndarray, e: np.ndarray, p: CrowdParams) -> complex:
    """The command ``v`` (NE as a complex), or the nearest candidate that no mover's cone holds within the
    horizon (``first_conflict_s``); all held: the one whose first conflict comes latest."""
    if d.size == 0:
        return v
    if not in_conflict(v, d, vo, e, p.horizon_s):
        return v
    if abs(v) < 1e-6:
        return v  # hovering: nothing to turn; the box method brakes or creeps
    cand, cost = _candidates(v, p)
    t = first_conflict_s(cand, d, vo, e)
    free = t >= p.horizon_s
    if free.any():
        return complex(cand[int(np.argmin(np.where(free, cost, np.inf)))])
    latest = t.max()
    return complex(cand[int(np.argmin(np.where(t >= latest - 1e-9, cost, np.inf)))])

