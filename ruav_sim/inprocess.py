"""A scenario flown in one process: the plant's ``Simulation`` and one ``FlightComputer`` per vehicle, no ptys.

The sweep's fast lane (docs/sweep.md). It does what ``ruav-sim`` does, in the same order and at the same simulated
instants: every vehicle gets the mission and fence ``ruav_sim.plan`` builds for ruav-sim (stored as the mission
protocol would store them, ``plan.as_stored``), OA_ALGO and OA_ENABLE as ruav-sim's parameter file sets them, is
armed and started at ``SETUP_AT_S``; the run ends when every vehicle has landed and disarmed or at
``duration_s``. It answers with the summary ruav-sim writes (``runner._summary``'s keys) and the truth log's
columns, so both lanes are scored by the same code (``ruav_sim.metrics``). It also times every call of each
vehicle's avoider (the cost column of a sweep).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from fcc.avoidance import AvoiderProtocol, algorithm_code
from fcc.commander import CommandResult
from fcc.core import FlightComputer
from fcc.mission import MissionItem
from hil_bridge.contract import ActuatorCommand
from hil_bridge.geo import LocalFrame
from hil_bridge.rates import DEFAULT_HIL_RATE_HZ
from plant.scenario import Scenario
from plant.simulation import Simulation
from plant.truth_log import TruthLog
from ruav_sim.plan import as_stored, fence_for, mission_for
from ruav_sim.runner import SETUP_AT_S, _summary


class TimedAvoider:
    """An avoider with the wall time of each ``update`` recorded (nanoseconds), for the sweep's cost column."""

    def __init__(self, inner: AvoiderProtocol, sink: list[int]) -> None:
        self.inner = inner
        self._sink = sink

    @property
    def params(self) -> object:
        return self.inner.params

    @params.setter
    def params(self, value: object) -> None:
        self.inner.params = value

    def update(self, *args, **kwargs):  # noqa: ANN002, ANN003 - the Protocol's signature, passed through
        t0 = time.perf_counter_ns()
        out = self.inner.update(*args, **kwargs)
        self._sink.append(time.perf_counter_ns() - t0)
        return out

    def reset(self) -> None:
        self.inner.reset()


@dataclass(frozen=True, slots=True)
class InProcessResult:
    summary: dict  # ruav-sim's summary.json keys
    truth: dict[str, np.ndarray]  # the truth log's columns at truth_rate_hz
    avoider_ns: np.ndarray  # every avoider call's wall time


def fly(scenario: Scenario, avoider: str = "steering", avoidance: bool = True, duration_s: float = 400.0,
        truth_rate_hz: float = 10.0, hil_rate_hz: float = DEFAULT_HIL_RATE_HZ) -> InProcessResult:  # fmt: skip
    """Fly ``scenario`` as ruav-sim would, in this process (``hil_rate_hz``: the plant's step and HIL_SENSOR rate)."""
    wall0 = time.monotonic()
    sim = Simulation(scenario, rate_hz=hil_rate_hz, seed=scenario.seed)
    frame = LocalFrame(scenario.home)
    code = algorithm_code(avoider)
    costs: list[int] = []
    fcs: dict[int, FlightComputer] = {}
    for v in scenario.vehicles:
        fc = FlightComputer()
        fc.params.set("OA_ENABLE", 1 if avoidance else 0)
        fc.params.set("OA_ALGO", code)
        fc.apply_params()
        fcs[v.sysid] = fc
    log = TruthLog(None, truth_rate_hz)  # in memory: the lane reads it back, never writes it
    missions = {s.sysid: as_stored(mission_for(s, frame), mavlink.MAV_MISSION_TYPE_MISSION) for s in scenario.vehicles}
    fence = as_stored(fence_for(scenario, frame), mavlink.MAV_MISSION_TYPE_FENCE)
    last_seq = {s: len(items) - 1 for s, items in missions.items()}
    reached = {s: -1 for s in fcs}
    started = False
    setup_usec = round(SETUP_AT_S * 1e6)
    every = max(1, round(sim.rate_hz / truth_rate_hz))  # steps between truth samples
    end_usec = round(duration_s * 1e6)
    while sim.time_usec < end_usec:
        commands: dict[int, ActuatorCommand] = {}
        for sysid, values in sim.outputs().items():
            fc = fcs[sysid]
            for value in values:
                answer = fc.deliver(value)
                if answer is not None:
                    commands[sysid] = answer
        if not started and sim.time_usec >= setup_usec:
            started = True
            for sysid, fc in fcs.items():
                _setup(fc, missions[sysid], fence, costs)
        sim.run_step(commands)
        if sim.step_count % every == 0:
            log.record(sim.truth())
        if started:
            done = True
            for sysid, fc in fcs.items():
                q = fc.commander.reached
                while q:
                    reached[sysid] = max(reached[sysid], q.popleft())
                done &= reached[sysid] == last_seq[sysid] and not fc.commander.armed
            if done:
                break
    complete = {s: reached[s] == last_seq[s] and not fcs[s].commander.armed for s in fcs}
    summary = _summary(_plant_summary(sim), complete, time.monotonic() - wall0)
    return InProcessResult(summary, log.as_arrays(), np.array(costs, dtype=np.int64))


def _setup(fc: FlightComputer, mission: tuple[MissionItem, ...], fence: tuple[MissionItem, ...],
           costs: list[int]) -> None:  # fmt: skip
    """What ruav-sim's ground station does at the set-up instant: mission, fence, arm, start."""
    fc.commander.set_mission(mission)
    fc.set_fence(fence)
    if fc.commander.avoider is not None:
        fc.commander.avoider = TimedAvoider(fc.commander.avoider, costs)
    if fc.arm() != CommandResult.ACCEPTED:
        raise RuntimeError(f"refused to arm: {fc.commander.prearm_failure() or 'estimator not converged'}")
    if fc.commander.start_mission() != CommandResult.ACCEPTED:
        raise RuntimeError("refused the mission")


def _plant_summary(sim: Simulation) -> dict:
    """The plant's summary.json part (ruav-plant's ``summary_dict`` keys that the runner's summary reads)."""
    clear = sim.clearance.summary().to_dict()
    by_sysid = {v["sysid"]: v for v in clear["vehicles"]}  # type: ignore[index, union-attr]
    vehicles = []
    for v, spec in zip(sim.vehicles, sim.scenario.vehicles, strict=True):
        c = by_sysid[v.sysid]
        vehicles.append({"sysid": v.sysid, "collisions": c["collisions"], "min_clearance_m": c["min_clearance_m"],
                         "path_length_m": round(v.path_length_m, 3),
                         "planned_length_m": round(spec.planned_length_m, 3),
                         "flight_time_s": round(v.airborne_s, 3)})  # fmt: skip
    return {"scenario": sim.scenario.name, "vehicles": vehicles, "collisions": clear["collisions"],
            "min_separation_m": clear["min_separation_m"], "sim_time_s": round(sim.time_s, 3),
            "hil_rate_hz": sim.rate_hz}  # fmt: skip
