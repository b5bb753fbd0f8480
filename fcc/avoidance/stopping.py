"""The last guard of the steering behaviours: no command the vehicle could not stop from before an obstacle.

The box method picks one obstacle at a time; its command can carry the vehicle toward another one that is not
(yet) in the box, faster than it can stop (docs/avoidance.md, rule 12). This limits, per obstacle near enough to
matter, the command's speed of approach (relative to the obstacle, for a mover) to what a stop within the gap
allows: v = sqrt((a t)^2 + 2 a g) - a t, the speed from which a vehicle reacting after t and braking at a comes
to rest in g (ArduPilot's AC_Avoid limits the velocity toward each fence and obstacle the same way). Only the
approach is removed; the motion along the obstacle, which is how the avoidance goes around it, stays. When the
vehicle already approaches faster than that (its velocity loop lags a sharp turn, or overshoots), the command
asks for as much less again, so the loop brakes in earnest instead of only easing toward the limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class StoppingParams:
    brake_accel_m_s2: float = 1.5  # the deceleration counted on (the velocity loop's, well inside the airframe's)
    reaction_s: float = 0.7  # the velocity loop's lag before the braking takes hold (its time constant, 0.67 s)
    clearance_m: float = 1.0  # the gap kept between the vehicle's disc and the obstacle when it has stopped


def stopping_speed_m_s(gap_m: float, p: StoppingParams) -> float:
    """The highest speed of approach from which the vehicle stops within ``gap_m``."""
    at = p.brake_accel_m_s2 * p.reaction_s
    return math.sqrt(at * at + 2.0 * p.brake_accel_m_s2 * max(gap_m, 0.0)) - at


def reach_m(speed_m_s: float, p: StoppingParams) -> float:
    """The gap within which an approach at ``speed_m_s`` can be limited: its stopping distance."""
    return speed_m_s * p.reaction_s + speed_m_s * speed_m_s / (2.0 * p.brake_accel_m_s2)


def limit_approach(v: complex, d: np.ndarray, radii_m: np.ndarray, velocities: np.ndarray, vehicle_radius_m: float,
                   p: StoppingParams, velocity_now: complex = 0j) -> complex:  # fmt: skip
    """The command ``v`` (NE as a complex) with its approach to each obstacle cut to the stopping speed.

    d: the obstacles' centers relative to the vehicle (complex); velocities: theirs (complex); velocity_now: the
    vehicle's own. The nearest obstacle is taken first, so a cut for it is seen by the next one's test.
    """
    if d.size == 0:
        return v
    dist = np.abs(d)
    gap = dist - radii_m - (vehicle_radius_m + p.clearance_m)
    speed = max(abs(v), abs(velocity_now)) + np.abs(velocities)  # the fastest approach each obstacle could see
    near = np.flatnonzero(gap < reach_m(float(speed.max()), p))
    if near.size == 0:
        return v
    for i in near[np.argsort(gap[near])].tolist():
        di = complex(d[i])
        r = abs(di)
        if r < 1e-9:
            continue
        u = di / r  # toward the obstacle
        vo = complex(velocities[i])
        toward = ((v - vo) * u.conjugate()).real
        allowed = stopping_speed_m_s(float(gap[i]), p)
        allowed -= max(((velocity_now - vo) * u.conjugate()).real - allowed, 0.0)  # already too fast: brake
        if toward > allowed:
            v -= (toward - allowed) * u
    return v
