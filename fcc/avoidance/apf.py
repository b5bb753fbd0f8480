"""An artificial potential field in Khatib's form (1986), the classic baseline (``OA_ALGO`` 2).

The command is a velocity: the attraction toward the active waypoint plus the repulsion of every obstacle within
the influence distance. With rho the distance from the vehicle to an obstacle's circle expanded by the vehicle's
radius and the safety margin (the same E_br the steering behaviours use),

    v_att = k_att (g - p), its speed at most the guidance's (so the slow-down at a leg's end applies)
    v_rep = sum over rho < rho_0 of  eta (1 / rho - 1 / rho_0) / rho^2  (p - c) / |p - c|      (Khatib's gradient)
    v     = v_att + v_rep, limited to the envelope

Movers are taken where they are now (the picture extrapolated to ``now_usec``): Khatib's field has no velocity
term. With nothing within rho_0 the guidance's own command passes through unchanged (inactive), so away from
obstacles APF flies exactly as ``none``. Its known weakness is kept, not patched: a local minimum where the
repulsion balances the attraction (an obstacle dead ahead of the goal, two vehicles exactly head-on) stops the
vehicle until noise breaks the symmetry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fcc.avoidance.base import SAFETY_MARGIN_M, AvoidanceCommand
from fcc.avoidance.obstacles import ALL_SOURCES, RUAV_RADIUS_M, ObstacleSet

NE = tuple[float, float]


@dataclass(frozen=True, slots=True)
class ApfParams:
    sources: int = ALL_SOURCES  # OA_SOURCES
    attraction_gain_1_s: float = 0.5  # k_att: (m) -> m/s
    repulsion_gain_m4_s: float = 50.0  # eta: the push equals 5 m/s at rho = 2 m
    influence_m: float = 10.0  # rho_0, beyond the expanded circle (a 5 m/s vehicle stops in about 4 m)
    min_distance_m: float = 0.05  # rho is floored here (inside the expanded circle the push is the largest)
    vehicle_radius_m: float = RUAV_RADIUS_M
    safety_margin_m: float = SAFETY_MARGIN_M  # OA_MARGIN_M
    max_speed_m_s: float = 5.0  # envelope when the caller gives none


class PotentialFieldAvoider:
    """Khatib's potential field per FCC cycle; it holds nothing between cycles."""

    def __init__(self, params: ApfParams = ApfParams()) -> None:
        self.params = params

    def reset(self) -> None:
        pass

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
        p = self.params
        if len(obstacles) == 0:
            return AvoidanceCommand(desired_velocity_ne_m_s)
        z = obstacles.z
        if obstacles.moving:  # where the movers are now
            z = z + obstacles.vz * ((now_usec - obstacles.time_usec) * 1e-6)
        d = complex(*position_ne_m) - z  # from each obstacle to the vehicle
        dist = np.abs(d)
        rho = dist - obstacles.radii_m - (p.vehicle_radius_m + p.safety_margin_m)
        near = rho < p.influence_m
        if p.sources != ALL_SOURCES:
            near &= (obstacles.source & p.sources) != 0
        if not near.any():
            return AvoidanceCommand(desired_velocity_ne_m_s)
        r = np.maximum(rho[near], p.min_distance_m)
        u = d[near] / np.maximum(dist[near], 1e-9)
        rep = complex(np.sum(p.repulsion_gain_m4_s * (1.0 / r - 1.0 / p.influence_m) / (r * r) * u))
        want = math.hypot(*desired_velocity_ne_m_s)
        if goal_ne_m is not None:
            to_goal = complex(goal_ne_m[0] - position_ne_m[0], goal_ne_m[1] - position_ne_m[1])
            att = p.attraction_gain_1_s * to_goal
            if abs(att) > want:
                att *= want / abs(att)
        else:
            att = complex(*desired_velocity_ne_m_s)
        v = att + rep
        vmax = p.max_speed_m_s if max_speed_m_s is None else max_speed_m_s
        if abs(v) > vmax:
            v *= vmax / abs(v)
        return AvoidanceCommand((v.real, v.imag), active=True)
