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


def _entry(rel: np.ndarray, d: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The entry into E_br of the relative motion ``rel`` from ``d`` (the mover's center relative to the vehicle):
    b = d . rel (> 0 while closing), disc = |rel|^2 e^2 - (d x rel)^2 (> 0: the line passes inside E_br) and
    a = |rel|^2; the entry is at (b - sqrt(disc)) / a, negative when already inside."""
    q = d * rel.conj()  # b + i (d x rel)
    b, x = q.real, q.imag
    a = rel.real * rel.real + rel.imag * rel.imag
    return b, a * (e * e) - x * x, a


def first_conflict_s(cand: np.ndarray, d: np.ndarray, vo: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Per candidate velocity, when it first enters any mover's E_br (inf: never). d: the movers' centers relative
    to the vehicle, vo: their velocities, e: their E_br. Already inside one: 0 while closing on it, else never."""
    b, disc, a = _entry(cand[:, None] - vo[None, :], d[None, :], e[None, :])
    hit = (b > 0.0) & (disc > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(hit, np.maximum((b - np.sqrt(np.maximum(disc, 0.0))) / a, 0.0), np.inf)
    return t.min(axis=1)


def in_conflict(v: complex, d: np.ndarray, vo: np.ndarray, e: np.ndarray, horizon_s: float) -> bool:
    """Whether ``v`` enters some mover's E_br within ``horizon_s`` (``first_conflict_s`` of the one velocity, with
    no division and stopping early: every cycle checks its command, and only a command in conflict needs the
    candidates)."""
    b, disc, a = _entry(v - vo, d, e)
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

