"""Closing the loop in one process: the plant's Simulation and one FlightComputer per vehicle, no ptys.

Flight cards wait on simulated time, as ArduPilot's autotest does: ``run_until(predicate, timeout_s)`` steps the
world until the predicate holds or the simulated timeout passes (and says which).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from fcc.commander import CommandResult
from fcc.core import FlightComputer
from fcc.mission import MissionItem
from fcc.nav_state import euler_from_quat
from hil_bridge.contract import ActuatorCommand, SensorSample
from hil_bridge.geo import LocalFrame
from plant.scenario import Scenario
from plant.sensors import SensorParams
from plant.simulation import Simulation
from ruav_sim.plan import as_stored, fence_for, mission_for

REL_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


@dataclass
class Record:
    """Per step and vehicle: truth and the FCC's estimate side by side."""

    t_s: list[float] = field(default_factory=list)
    truth_ned: list[tuple[float, float, float]] = field(default_factory=list)
    truth_euler: list[tuple[float, float, float]] = field(default_factory=list)
    est_ned: list[tuple[float, float, float]] = field(default_factory=list)
    est_euler: list[tuple[float, float, float]] = field(default_factory=list)
    airborne: list[bool] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.__dict__.items()}


class InProcessFlight:
    def __init__(self, scenario: Scenario, seed: int = 0, sensor_params: SensorParams | None = None) -> None:
        self.sim = Simulation(scenario, seed=seed, sensor_params=sensor_params or SensorParams())
        self.frame = LocalFrame(scenario.home)  # the plant's NED frame: where scenario coordinates live
        self.fcs = {v.sysid: FlightComputer() for v in self.sim.vehicles}
        self.records = {v.sysid: Record() for v in self.sim.vehicles}

    def step(self) -> None:
        commands: dict[int, ActuatorCommand] = {}
        for sysid, values in self.sim.outputs().items():
            for value in values:
                answer = self.deliver(sysid, value)
                if answer is not None:
                    commands[sysid] = answer
        self.sim.run_step(commands)
        self.record()

    def deliver(self, sysid: int, value: object) -> ActuatorCommand | None:
        """One message from the plant to its FCC; the answer to a HIL_SENSOR."""
        return self.fcs[sysid].deliver(value)

    def record(self) -> None:
        for v in self.sim.vehicles:
            fc, rec = self.fcs[v.sysid], self.records[v.sysid]
            if fc.nav is None:
                continue
            rec.t_s.append(self.sim.time_s)
            rec.truth_ned.append(v.state.position_ned_m)
            rec.truth_euler.append(euler_from_quat(v.state.attitude_q))
            rec.est_ned.append(self.estimate_in_plant_frame(v.sysid))
            rec.est_euler.append(fc.nav.euler_rad)
            rec.airborne.append(not v.state.on_ground)

    def estimate_in_plant_frame(self, sysid: int) -> tuple[float, float, float]:
        """The FCC's position estimate expressed in the plant's frame.

        Horizontally through latitude and longitude (the FCC's origin is its first GPS fix). Vertically the FCC's
        own down: its heights are barometric, relative to its origin on the ground where it started, which is the
        plant's ground level too; going through the origin's GPS altitude would add that one fix's vertical error.
        """
        fc = self.fcs[sysid]
        assert fc.nav is not None and fc.estimator.frame is not None
        geo = fc.estimator.frame.to_geodetic(*fc.nav.position_ned_m)
        n, e, _ = self.frame.to_ned(geo)
        return n, e, fc.nav.position_ned_m[2]

    def run_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        end = self.sim.time_s + timeout_s
        while self.sim.time_s < end:
            self.step()
            if done():
                return True
        return False

    def run_for(self, seconds: float) -> None:
        end = self.sim.time_s + seconds
        while self.sim.time_s < end:
            self.step()

    def truth(self, sysid: int):
        return self.sim.vehicles[self.sim.index_of[sysid]].state

    def waypoint(self, seq: int, north_m: float, east_m: float, height_m: float,
                 command: int = mavlink.MAV_CMD_NAV_WAYPOINT) -> MissionItem:  # fmt: skip
        geo = self.frame.to_geodetic(north_m, east_m, 0.0)
        return MissionItem(seq, REL_INT, command, param4=math.nan, x=round(geo.lat_deg * 1e7),
                           y=round(geo.lon_deg * 1e7), z=height_m)  # fmt: skip

    def arm_when_ready(self, sysid: int, timeout_s: float = 20.0) -> None:
        fc = self.fcs[sysid]
        ready = self.run_until(lambda: fc.estimator.converged and fc.commander.prearm_failure() is None, timeout_s)
        assert ready, f"not ready to arm: {fc.commander.prearm_failure() or 'estimator not converged'}"
        assert fc.arm() is CommandResult.ACCEPTED, list(fc.commander.events)


class StarvedFlight(InProcessFlight):
    """The FCC starved as on a loaded machine: its inputs held back in bursts (the plant flies on with the last
    command), then delivered late at once, some HIL_SENSOR samples of each burst lost. Bursts start at random
    (``bursts_per_s``), last ``burst_s`` (uniform range), from ``after_s`` of simulated time on; seeded."""

    def __init__(self, scenario: Scenario, seed: int = 0, *, starve_seed: int = 7, bursts_per_s: float = 3.0,
                 burst_s: tuple[float, float] = (0.05, 0.6), drop: float = 0.5, after_s: float = 8.0) -> None:
        super().__init__(scenario, seed)
        self.rng = np.random.default_rng(starve_seed)
        self.bursts_per_s, self.burst_s, self.drop, self.after_s = bursts_per_s, burst_s, drop, after_s
        self._held: list[tuple[int, object]] = []
        self._burst_end_s: float | None = None
        self.bursts = self.samples_late = self.samples_dropped = 0

    def step(self) -> None:
        now, dt = self.sim.time_s, self.sim.dt_s
        if self._burst_end_s is None and now >= self.after_s and self.rng.random() < self.bursts_per_s * dt:
            self._burst_end_s = now + self.rng.uniform(*self.burst_s)
            self.bursts += 1
        out = [(sysid, v) for sysid, values in self.sim.outputs().items() for v in values]
        commands: dict[int, ActuatorCommand] = {}
        if self._burst_end_s is not None:
            self._held += out
            if now < self._burst_end_s:
                out = []
            else:
                out, self._held, self._burst_end_s = self._held, [], None
                kept = [(s, v) for s, v in out if not (isinstance(v, SensorSample) and self.rng.random() < self.drop)]
                self.samples_dropped += len(out) - len(kept)
                self.samples_late += len(kept)
                out = kept
        for sysid, value in out:
            answer = self.deliver(sysid, value)
            if answer is not None:
                commands[sysid] = answer
        self.sim.run_step(commands)
        self.record()


def scenario_mission(f: InProcessFlight, sysid: int) -> tuple[MissionItem, ...]:
    """What ruav-sim uploads (ruav_sim.plan): take-off at the start, the speed, the waypoints, a landing."""
    spec = f.sim.scenario.vehicles[f.sim.scenario.vehicle_index(sysid)]
    return as_stored(mission_for(spec, f.frame), mavlink.MAV_MISSION_TYPE_MISSION)


def scenario_fence(f: InProcessFlight, sysid: int = 1) -> tuple[MissionItem, ...]:
    """The known obstacles as ruav-sim uploads them (ruav_sim.plan)."""
    return as_stored(fence_for(f.sim.scenario, f.frame), mavlink.MAV_MISSION_TYPE_FENCE)


def fly_scenario(scenario: Scenario, avoidance: bool = True, timeout_s: float = 400.0,
                 start_at_s: float = 6.0) -> InProcessFlight:  # fmt: skip
    """A scenario as ruav-sim flies it, in one process: every vehicle's mission and fence, armed, and started
    together at ``start_at_s`` of simulated time (ruav-sim's set-up instant)."""
    f = InProcessFlight(scenario, seed=scenario.seed)
    for sysid, fc in f.fcs.items():
        if not avoidance:
            fc.params.set("OA_ENABLE", 0)
            fc.apply_params()
        f.arm_when_ready(sysid)
    f.run_until(lambda: f.sim.time_s >= start_at_s, start_at_s)
    for sysid, fc in f.fcs.items():
        fc.commander.set_mission(scenario_mission(f, sysid))
        fc.set_fence(scenario_fence(f, sysid))
        assert fc.commander.start_mission() is CommandResult.ACCEPTED
    f.run_until(lambda: all(not fc.commander.armed for fc in f.fcs.values()), timeout_s)
    return f


def cross_track_m(points_ne: np.ndarray, a: tuple[float, float], b: tuple[float, float]) -> np.ndarray:
    """Distance of each point from the segment a-b (metres)."""
    a_, b_ = np.asarray(a, float), np.asarray(b, float)
    ab = b_ - a_
    t = np.clip(((points_ne - a_) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points_ne - (a_ + t[:, None] * ab), axis=1)


def wrap_deg(x: np.ndarray) -> np.ndarray:
    return (x + 180.0) % 360.0 - 180.0
