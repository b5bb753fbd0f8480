"""Optimal reciprocal collision avoidance through RVO2 (van den Berg et al. 2011; ``pyrvo``), ``OA_ALGO`` 3.

ORCA is not written again here: the FCC's obstacle picture is handed to an ``pyrvo.RVOSimulator`` and its answer
for our own agent is the command. The picture becomes, in RVO2's terms:

* every obstacle that moves, and every ADS-B target (another RUAV even when it hovers): an agent with the
  obstacle's radius, its velocity as both its velocity and its preferred velocity;
* every static fence circle and static scan cluster: a polygonal obstacle, the regular ``circle_sides``-gon that
  circumscribes the circle (so the polygon covers it);
* ourselves: an agent of radius vehicle radius + safety margin, our estimated velocity, the guidance's desired
  velocity as the preferred one, the envelope as its maximum speed.

RVO2 builds a tree over the obstacle polygons (``process_obstacles``), which costs milliseconds for ten circles,
and cannot remove an obstacle: so the simulator is built again only when the static obstacles change (one comes
or goes, or a scan cluster's circle moved or grew by more than ``rebuild_tolerance_m``); a new picture with the same
static obstacles (a scan, an ADS-B report: 10-20 Hz) reuses the simulator's agents. They are never removed:
pyrvo's ``clear_agents`` deletes the agents but leaves RVO2's k-d tree holding pointers to them, so the next
``do_step`` reads freed memory and its answer depends on the process's heap (docs/avoidance.md). The agents only
grow in number, one per agent of the busiest picture so far; a slot the picture does not need is parked far away,
still. Only our own agent's answer is read, so only it looks for agent neighbours. Each cycle moves the agents to
where the picture extrapolates them, runs one ``do_step`` and reads our new velocity.
ORCA assumes the other agents share the avoidance: the other RUAVs do when they fly ORCA too, the movers do not (a
known limit of ORCA against non-cooperative obstacles, kept as it is). RVO2 computes in float32, x = east,
y = north (its polygons are counter-clockwise in that right-handed frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyrvo

from fcc.avoidance.base import SAFETY_MARGIN_M, AvoidanceCommand
from fcc.avoidance.obstacles import ALL_SOURCES, RUAV_RADIUS_M, TRAFFIC, ObstacleSet

NE = tuple[float, float]
PARKED_XY_M = (1.0e7, 1.0e7)  # where an unused agent slot waits: beyond any neighbour distance of a local frame


@dataclass(frozen=True, slots=True)
class OrcaParams:
    sources: int = ALL_SOURCES  # OA_SOURCES
    time_horizon_s: float = 3.0  # tau for other agents
    time_horizon_obst_s: float = 2.0  # tau for static obstacles
    neighbor_dist_m: float = 30.0
    max_neighbors: int = 16
    time_step_s: float = 0.1  # RVO2's step: sets how hard it pushes out of an overlap (1 / step)
    circle_sides: int = 8  # polygon of a static circle (its corners 8 % outside it)
    rebuild_tolerance_m: float = 0.3  # a static circle moved or grown by more: the polygons are built again
    moving_speed_m_s: float = 0.1  # faster than this: an agent, not a polygon
    vehicle_radius_m: float = RUAV_RADIUS_M
    safety_margin_m: float = SAFETY_MARGIN_M  # OA_MARGIN_M
    max_speed_m_s: float = 5.0  # envelope when the caller gives none
    active_threshold_m_s: float = 0.01  # ORCA changed the preferred velocity by more than this: active


def circle_polygon(center_ne_m: NE, radius_m: float, sides: int) -> list[tuple[float, float]]:
    """The regular polygon around a circle, as RVO2 vertices (east, north), counter-clockwise."""
    outer = radius_m / math.cos(math.pi / sides)
    n, e = center_ne_m
    return [(e + outer * math.cos(2 * math.pi * k / sides), n + outer * math.sin(2 * math.pi * k / sides))
            for k in range(sides)]  # fmt: skip


class OrcaAvoider:
    """ORCA per FCC cycle, through pyrvo; holds the simulator of the last picture."""

    def __init__(self, params: OrcaParams = OrcaParams()) -> None:
        self.params = params
        self._picture: ObstacleSet | None = None
        self._built_with: OrcaParams | None = None
        self._sim: pyrvo.RVOSimulator | None = None
        self._agents = np.zeros(0, dtype=np.int64)  # picture indices that are agents, in RVO2 agent order 1..
        self._own = 0
        self._slots = 0  # RVO2 agents beside our own in the simulator (used or parked): never fewer
        self._static: tuple[list[tuple[int, int]], np.ndarray, np.ndarray] | None = None  # the polygons' circles
        self.builds = 0  # simulators built (the expensive part), for the bench and tests

    def reset(self) -> None:
        self._picture = None
        self._sim = None
        self._static = None

    def _same_static(self, ids: list[tuple[int, int]], c: np.ndarray, r: np.ndarray) -> bool:
        if self._static is None or self._static[0] != ids:
            return False
        tol = self.params.rebuild_tolerance_m
        return not ids or bool(np.all(np.hypot(*(c - self._static[1]).T) <= tol) and
                               np.all(np.abs(r - self._static[2]) <= tol))  # fmt: skip

    def _build(self, obstacles: ObstacleSet, vmax: float) -> None:
        p = self.params
        speed = np.hypot(obstacles.velocities_ne_m_s[:, 0], obstacles.velocities_ne_m_s[:, 1])
        used = np.ones(len(obstacles), dtype=bool)
        if p.sources != ALL_SOURCES:
            used &= (obstacles.source & p.sources) != 0
        agent = used & ((speed > p.moving_speed_m_s) | (obstacles.source == TRAFFIC))
        polygons = np.flatnonzero(used & ~agent)
        ids = list(zip(obstacles.source[polygons].tolist(), obstacles.ids[polygons].tolist(), strict=True))
        c, r = obstacles.centers_ne_m[polygons], obstacles.radii_m[polygons]
        sim = self._sim
        if sim is None or p is not self._built_with or not self._same_static(ids, c, r):
            sim = pyrvo.RVOSimulator()
            sim.set_time_step(p.time_step_s)
            sim.set_agent_defaults(p.neighbor_dist_m, p.max_neighbors, p.time_horizon_s, p.time_horizon_obst_s,
                                   p.vehicle_radius_m + p.safety_margin_m, vmax)  # fmt: skip
            for (n, e), rk in zip(c.tolist(), r.tolist(), strict=True):
                sim.add_obstacle(circle_polygon((n, e), rk, p.circle_sides))
            if ids:
                sim.process_obstacles()
            self._static = (ids, c.copy(), r.copy())
            self._own, self._slots = sim.add_agent((0.0, 0.0)), 0
            self.builds += 1
        self._agents = np.flatnonzero(agent)
        while self._slots < len(self._agents):  # the same polygons: the agents are reused, never removed
            sim.add_agent(PARKED_XY_M, p.neighbor_dist_m, 0, p.time_horizon_s, p.time_horizon_obst_s, 0.0, 0.0)
            self._slots += 1
        for j, k in enumerate(self._agents.tolist(), start=1):  # position and velocity: each cycle, in update
            sim.set_agent_radius(j, float(obstacles.radii_m[k]))
            sim.set_agent_max_speed(j, max(float(speed[k]), 0.1))
        for j in range(len(self._agents) + 1, self._slots + 1):
            sim.set_agent_position(j, PARKED_XY_M)
            sim.set_agent_velocity(j, (0.0, 0.0))
            sim.set_agent_pref_velocity(j, (0.0, 0.0))
            sim.set_agent_max_speed(j, 0.0)
        self._sim, self._picture, self._built_with = sim, obstacles, p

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
        vmax = p.max_speed_m_s if max_speed_m_s is None else max_speed_m_s
        if self._sim is None or obstacles is not self._picture or p is not self._built_with:
            self._build(obstacles, vmax)
        sim = self._sim
        assert sim is not None
        dt = (now_usec - obstacles.time_usec) * 1e-6
        for j, k in enumerate(self._agents.tolist(), start=1):  # the agents where the picture has them now
            n, e = obstacles.centers_ne_m[k].tolist()
            vn, ve = obstacles.velocities_ne_m_s[k].tolist()
            sim.set_agent_position(j, (e + ve * dt, n + vn * dt))
            sim.set_agent_velocity(j, (ve, vn))
            sim.set_agent_pref_velocity(j, (ve, vn))
        own = self._own
        sim.set_agent_max_speed(own, vmax)
        sim.set_agent_position(own, (position_ne_m[1], position_ne_m[0]))
        sim.set_agent_velocity(own, (velocity_ne_m_s[1], velocity_ne_m_s[0]))
        sim.set_agent_pref_velocity(own, (desired_velocity_ne_m_s[1], desired_velocity_ne_m_s[0]))
        sim.do_step()
        ve, vn = sim.get_agent_velocity(own).to_tuple()
        changed = math.hypot(vn - desired_velocity_ne_m_s[0], ve - desired_velocity_ne_m_s[1])
        if changed <= p.active_threshold_m_s:
            return AvoidanceCommand(desired_velocity_ne_m_s)
        return AvoidanceCommand((vn, ve), active=True)
