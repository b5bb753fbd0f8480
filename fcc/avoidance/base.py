"""The avoidance seam: what the commander calls, whichever algorithm is behind it (docs/avoidance.md).

Every algorithm gets the same inputs each cycle: the vehicle's estimated position and velocity, the guidance's
desired velocity, the active waypoint, and the FCC's own obstacle picture (fence, range scan, ADS-B: an
``ObstacleSet``); it answers with a velocity command. What an algorithm keeps beyond that (the steering
behaviours' held obstacle and side, ORCA's simulator) stays inside it.

``OA_ALGO`` selects one (``ALGORITHMS``: the value a GCS sets, an integer because MAVLink parameters are numbers).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from fcc.avoidance.obstacles import ObstacleSet

NE = tuple[float, float]

# The margin flown around the vehicle's radius, for every algorithm. Wider than the 1.0 m a run is judged by: a
# helicopter tracks an avoidance path to within about half a metre, and that must not come out of the clearance.
SAFETY_MARGIN_M = 1.6
# A fence circle is placed through the GPS fix (0.4 m per axis, correlated over 30 s), a scanned obstacle by the
# range itself: the fence is avoided this much wider (OA_FENCE_M).
FENCE_MARGIN_M = 0.25


@dataclass(frozen=True, slots=True)
class AvoidanceCommand:
    """What every avoider answers: the velocity to fly (the guidance's own when inactive), and whether it steers."""

    velocity_ne_m_s: NE
    active: bool = False


class AvoiderProtocol(Protocol):
    """One avoidance algorithm, called by the commander every cycle it flies toward a point (MISSION, RTL).

    ``params`` is its own frozen parameter record; the flight computer replaces it between cycles after a
    PARAM_SET (the implementation keeps what it holds).
    """

    params: object

    def update(
        self,
        position_ne_m: NE,
        velocity_ne_m_s: NE,
        desired_velocity_ne_m_s: NE,
        obstacles: ObstacleSet,
        now_usec: int,
        max_speed_m_s: float | None = None,
        goal_ne_m: NE | None = None,
    ) -> AvoidanceCommand:
        """The velocity command for this cycle; ``goal_ne_m`` is the active waypoint."""
        ...

    def reset(self) -> None:
        """Forget whatever is held from earlier cycles (a mode change, a new leg)."""
        ...


class NoAvoider:
    """``none``: the guidance's desired velocity, unchanged."""

    params = None

    def update(
        self,
        position_ne_m: NE,
        velocity_ne_m_s: NE,
        desired_velocity_ne_m_s: NE,
        obstacles: ObstacleSet,
        now_usec: int,
        max_speed_m_s: float | None = None,
        goal_ne_m: NE | None = None,
    ) -> AvoidanceCommand:
        return AvoidanceCommand(desired_velocity_ne_m_s)

    def reset(self) -> None:
        pass


# OA_ALGO's values (docs/fcc.md): the number a GCS sets, and the name ruav-sim / ruav-sweep take.
# `paper`: the steering behaviours exactly as docs/avoidance.md's corrected equations, without the deviations.
ALGORITHMS: dict[str, int] = {"none": 0, "steering": 1, "apf": 2, "orca": 3, "paper": 4}
ALGORITHM_NAMES: dict[int, str] = {v: k for k, v in ALGORITHMS.items()}
# `steering` since its deviations (rules 1-12, docs/avoidance.md) beat the paper's method on every family of the
# seed-100 sweep: 57/60 against 44/60 (docs/sweep.md)
DEFAULT_ALGORITHM = "steering"


def algorithm_code(name: str) -> int:
    """OA_ALGO's value for ``name``; ValueError (one line, listing the names) for an unknown one."""
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ValueError(f"unknown avoider {name!r} (known: {', '.join(ALGORITHMS)})") from None
