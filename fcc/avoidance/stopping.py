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
from numba import njit

from fcc.avoidance.kernels import norm


@dataclass(frozen=True, slots=True)
class StoppingParams:
    brake_accel_m_s2: float = 1.5  # the deceleration counted on (the velocity loop's, well inside the airframe's)
    reaction_s: float = 0.7  # the velocity loop's lag before the braking takes hold (its time constant, 0.67 s)
    clearance_m: float = 1.0  # the gap kept between the vehicle's disc and the obstacle when it has stopped


def stopping_speed_m_s(gap_m: float, p: StoppingParams) -> float:
    """The highest speed of approach from which the vehicle stops within ``gap_m``."""
    return _stopping_speed(gap_m, p.brake_accel_m_s2, p.reaction_s)


def reach_m(speed_m_s: float, p: StoppingParams) -> float:
    """The gap within which an approach at ``speed_m_s`` can be limited: its stopping distance."""
    return _reach(speed_m_s, p.brake_accel_m_s2, p.reaction_s)


def limit_approach(v: complex, d: np.ndarray, radii_m: np.ndarray, velocities: np.ndarray, vehicle_radius_m: float,
                   p: StoppingParams, velocity_now: complex = 0j,
                   shares: np.ndarray | None = None) -> complex:  # fmt: skip
    """The command ``v`` (NE as a complex) with its approach to each obstacle cut to the stopping speed.

    d: the obstacles' centers relative to the vehicle (complex); velocities: theirs (complex); velocity_now: the
    vehicle's own; shares: per obstacle, the share of the cut taken (default all of it; another RUAV applying the
    same guard takes the rest). The nearest obstacle is taken first, so a cut for it is seen by the next one's test.
    """
    if d.size == 0:
        return v
    if shares is None:
        shares = np.ones(d.size)
    n, e = _limit_approach(v.real, v.imag, d, radii_m, velocities, vehicle_radius_m, p.brake_accel_m_s2,
                           p.reaction_s, p.clearance_m, velocity_now.real, velocity_now.imag, shares)  # fmt: skip
    return complex(n, e)


@njit(cache=True)
def _stopping_speed(gap_m: float, brake: float, reaction: float) -> float:
    at = brake * reaction
    return math.sqrt(at * at + 2.0 * brake * max(gap_m, 0.0)) - at


@njit(cache=True)
def _reach(speed_m_s: float, brake: float, reaction: float) -> float:
    return speed_m_s * reaction + speed_m_s * speed_m_s / (2.0 * brake)


@njit(cache=True)
def _limit_approach(v_n: float, v_e: float, d: np.ndarray, radii_m: np.ndarray, velocities: np.ndarray,
                    vehicle_radius_m: float, brake: float, reaction: float, clearance_m: float, now_n: float,
                    now_e: float, shares: np.ndarray) -> tuple[float, float]:  # fmt: skip
    """``limit_approach`` over floats (a kernel: it runs every cycle over every obstacle the guard sees)."""
    n = d.size
    gap = np.empty(n)
    own = max(norm(v_n, v_e), norm(now_n, now_e))
    fastest = 0.0  # the fastest approach any obstacle could see
    for k in range(n):
        gap[k] = norm(d[k].real, d[k].imag) - radii_m[k] - (vehicle_radius_m + clearance_m)
        fastest = max(fastest, own + norm(velocities[k].real, velocities[k].imag))
    reach = _reach(fastest, brake, reaction)
    near = 0
    for k in range(n):
        near += gap[k] < reach
    for i in np.argsort(gap)[:near]:
        r = norm(d[i].real, d[i].imag)
        if r < 1e-9:
            continue
        un, ue = d[i].real / r, d[i].imag / r  # toward the obstacle
        von, voe = velocities[i].real, velocities[i].imag
        toward = (v_n - von) * un + (v_e - voe) * ue
        allowed = _stopping_speed(gap[i], brake, reaction)
        allowed -= max((now_n - von) * un + (now_e - voe) * ue - allowed, 0.0)  # already too fast: brake
        if toward > allowed:
            cut = (toward - allowed) * shares[i]
            v_n, v_e = v_n - cut * un, v_e - cut * ue
    return v_n, v_e
