"""``ruav-plant``: the world served to FCCs over serial lines (docs/cli.md).

One virtual serial line per vehicle, its FCC end linked at ``DIR/veh<sysid>``. Lockstep (the default): the sensors
of step k go to every FCC, the plant waits (bounded) for each connected FCC's answer, then integrates to k+1. An FCC
that has not answered yet is freewheeling: it is sent sensors, time advancing at the wall-clock rate, until it
answers. ``--realtime`` paces every step by the wall clock and uses the latest actuators that arrived.
SIGINT/SIGTERM stop it cleanly with a one-line summary.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import signal
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.contract import ActuatorCommand, GpsFix
from hil_bridge.endpoint import MavEndpoint
from hil_bridge.lockstep import LockstepServer
from hil_bridge.rates import DEFAULT_HIL_RATE_HZ, MAX_HIL_RATE_HZ, MIN_HIL_RATE_HZ, hil_rate_problem
from hil_bridge.realtime_sched import apply_realtime_priority, realtime_flag_problem
from hil_bridge.runtime import prepare_hot_loop
from hil_bridge.serial_line import FaultPhase, LinkClosed, VirtualSerialLine, checked_schedule, parse_fault_phase
from plant.flightgear.cli import add_flightgear_arguments, flightgear_config
from plant.flightgear.sender import FlightGearConfig, FlightGearSender
from plant.scenario import Scenario, ScenarioError, default_scenario, load_scenario, with_wind_flags
from plant.simulation import Simulation
from plant.truth_log import TruthLog

PLANT_COMPONENT_ID = mavlink.MAV_COMP_ID_USER1  # the simulator is not an autopilot
LATE_LOG_EVERY_S = 5.0  # at most one "late" log line per vehicle this often (wall clock)
# A vehicle whose link is lost flies on its last actuators this long (simulated time), then its rotor stops: the
# FCC's outputs have stopped, and an ESC or a governor stops the motor on signal loss (a loss of about a second is
# their usual failsafe delay). A link that comes back powers it again with the FCC's answers.
SIGNAL_LOSS_ROTOR_STOP_S = 1.0


@dataclass(frozen=True, slots=True)
class PlantOptions:
    pty_dir: Path
    lockstep: bool = True
    rate_hz: float = DEFAULT_HIL_RATE_HZ
    baud: int = 921600
    paced: bool = False
    seed: int = 0
    duration_s: float | None = None  # simulated seconds; None runs until stopped
    answer_timeout_s: float = 0.5
    truth_log: Path | None = None
    truth_log_rate_hz: float = 50.0
    pause_at_s: float | None = None  # hold simulated time at this instant until SIGUSR1
    summary_json: Path | None = None  # the run's clearances, collisions and paths, written on exit
    flightgear: FlightGearConfig | None = None  # live FlightGear output (docs/flightgear.md)
    gps_outage_s: tuple[float, float] | None = None  # (start, duration) in simulated seconds: no HIL_GPS sent
    hil_faults: tuple[FaultPhase, ...] = ()  # on every HIL line, both directions, in simulated seconds
    realtime_priority: int | None = None  # SCHED_FIFO for the steps (--realtime only; hil_bridge.realtime_sched)


class PlantNode:
    """Owns the lines, the lockstep server and the simulation; ``run`` loops until stopped."""

    def __init__(self, sim: Simulation, options: PlantOptions) -> None:
        self.sim = sim
        self.options = options
        self.lines: dict[int, VirtualSerialLine] = {}
        endpoints: dict[int, MavEndpoint] = {}
        self._restarted = False
        for v in sim.vehicles:
            line = VirtualSerialLine(baud=options.baud, paced=options.paced, link_path=self.link_path(v.sysid),
                                     fault_schedule=options.hil_faults, fault_clock_s=self._fault_clock_s,
                                     fault_seed=(options.seed, v.sysid))  # fmt: skip
            self.lines[v.sysid] = line
            endpoints[v.sysid] = MavEndpoint(line.open_owner_end(), v.sysid, PLANT_COMPONENT_ID)
        self.server = LockstepServer(endpoints, answer_timeout_s=options.answer_timeout_s, step_usec=sim.step_usec)
        self.stop_requested = False
        self.resume_requested = False
        self.missed_cycles: dict[int, int] = {}  # real time: the answer to the previous step was not there
        self.missed_deadlines: dict[int, int] = {}  # real time: steps that started late or lacked that answer
        self.late_start_steps = 0  # real time: steps that started more than one period after they were due
        self.flight_started_wall_s: float | None = None  # when the run proper began (the end of a set-up pause)
        self.flight_started_sim_s = 0.0
        self.flight_started_cpu_s = 0.0
        self._last_late_log: dict[int, float] = {}
        self.log = TruthLog(options.truth_log, options.truth_log_rate_hz) if options.truth_log else None
        self.flightgear = (FlightGearSender(options.flightgear, sim.frame, [v.sysid for v in sim.vehicles])
                           if options.flightgear else None)  # fmt: skip
        self.lost_links: dict[int, float] = {}  # sysid -> simulated time its link was lost
        self.rotor_stopped: set[int] = set()  # lost for SIGNAL_LOSS_ROTOR_STOP_S: the rotor stopped until it is back
        self.ground_contacts: list[tuple[int, float, float]] = []  # (sysid, t_s, vertical speed m/s down)
        self._on_ground: dict[int, tuple[bool, float]] = {}  # sysid -> (on the ground, vertical speed)
        self.realtime_priority: int | None = None  # the SCHED_FIFO priority obtained (None: normal priority)

    def _outgoing(self, sim: Simulation) -> dict[int, list]:
        """This step's messages to each FCC; no HIL_GPS inside the GPS outage (``--gps-outage``)."""
        out = sim.outputs()
        outage = self.options.gps_outage_s
        if outage is not None and outage[0] <= sim.time_s < outage[0] + outage[1]:
            out = {vid: [m for m in values if not isinstance(m, GpsFix)] for vid, values in out.items()}
        return out

    def _fault_clock_s(self) -> float:
        """The lines' fault clock (``--hil-fault``): simulated time of the run proper. Read by the relay threads
        when they take bytes: in lockstep the plant does not advance until the answer to the step's sensors has
        crossed the line, so a step's bytes in both directions meet the same instant. Before the restart (FCCs
        still connecting, in either mode) no phase applies."""
        if not self._restarted:
            return -math.inf
        return self.sim.time_s

    def link_path(self, sysid: int) -> Path:
        return self.options.pty_dir / f"veh{sysid}"

    def request_stop(self, *_: object) -> None:
        self.stop_requested = True

    def run(self) -> None:
        prepare_hot_loop()
        if self.options.realtime_priority is not None:  # here, not at start-up: see hil_bridge.realtime_sched
            outcome = apply_realtime_priority(self.options.realtime_priority)
            self.realtime_priority = outcome.priority
            if outcome.warning is not None:
                print(f"ruav-plant: {outcome.warning}", file=sys.stderr, flush=True)
        sim, server, opt = self.sim, self.server, self.options
        end_usec = None if opt.duration_s is None else round(opt.duration_s * 1e6)
        pause_usec = None if opt.pause_at_s is None else round(opt.pause_at_s * 1e6)
        t0 = time.monotonic()
        wall_step = sim.dt_s
        self.flight_started_wall_s, self.flight_started_cpu_s = t0, time.process_time()  # until a set-up pause
        while not self.stop_requested and (end_usec is None or sim.time_usec <= end_usec):
            # The pause is an instant of the run proper (after the restart): a start that reaches it first (slow
            # FCCs on a loaded machine) must not use it up.
            if pause_usec is not None and sim.time_usec >= pause_usec and self._restarted:
                pause_usec = None
                self._pause()
                t0 = time.monotonic() - sim.step_count * wall_step
                self.flight_started_wall_s, self.flight_started_sim_s = time.monotonic(), sim.time_s
                self.flight_started_cpu_s = time.process_time()
            # Until every FCC answers, real time waits for them as lockstep does: a process still starting (its
            # compiled kernels loading) must not find the world seconds ahead of it.
            lockstep = (opt.lockstep or not self._restarted) and bool(server.connected)
            started_late = False
            if not lockstep:  # real time or freewheeling: step k is due at t0 + k dt
                delay = t0 + sim.step_count * wall_step - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                started_late = delay < -wall_step
            else:
                t0 = time.monotonic() - sim.step_count * wall_step  # so freewheeling later resumes from now
            report = server.step(sim.time_usec, self._outgoing(sim), wait=lockstep)
            if not self._restarted and len(server.connected) == len(server.endpoints):
                sim = self._restart()  # every FCC answers: the run proper starts at t = 0, deterministically
                t0 = time.monotonic()  # and in real time, now
                continue
            if not opt.lockstep and self._restarted:
                self._count_missed(sim.time_usec - sim.step_usec, started_late)
            commands = dict(report.answers)
            if not lockstep:  # the freshest answer that arrived, whatever step it answered
                for vid, state in server.vehicles.items():
                    if vid not in commands and state.last_answer is not None and vid not in self.rotor_stopped:
                        commands[vid] = state.last_answer
            for vid in report.late:
                self._log_late(vid)
            for vid in report.closed:
                print(f"ruav-plant: veh{vid}: link closed", file=sys.stderr)
            self._watch_links_and_ground(sim)
            if self.log is not None:
                self.log.record(sim.truth())
            if self.flightgear is not None and self.flightgear.wants_snapshot:
                self.flightgear.offer(sim.truth())  # the sender's thread does the I/O, at its own rate
            sim.run_step(commands)

    def _restart(self) -> Simulation:
        """A fresh world from the same scenario and seed, its first samples flagged as a reset.

        Freewheeling before every FCC answered depends on when each process opened its end; restarting once all
        are there makes a lockstep run depend on the seed alone.
        """
        old = self.sim
        self.sim = Simulation(old.scenario, rate_hz=old.rate_hz, seed=old.seed, model=old.model,
                              sensor_params=old.sensor_params)  # fmt: skip
        self.sim.announce_reset = True
        self._restarted = True
        start_up_late = 0
        for state in self.server.vehicles.values():
            state.last_answer = None  # an answer to the old world's clock is no answer to this one's
            # Late answers to the thrown-away world's freewheeling samples (FCCs still starting) are not the run's.
            start_up_late += state.late_answers
            state.late_answers = 0
        if self.log is not None:
            self.log = TruthLog(self.log.path, self.options.truth_log_rate_hz)
        mode = "in lockstep" if self.options.lockstep else "in real time"
        print(f"ruav-plant: every FCC answers: restarted at t=0 {mode} ({start_up_late} late answers while the FCCs "
              "started, not counted)", flush=True)  # fmt: skip
        return self.sim

    def resume(self, *_: object) -> None:
        self.resume_requested = True

    def _pause(self) -> None:
        """Hold simulated time still (a GCS can set the vehicles up meanwhile) until SIGUSR1 or a stop."""
        print(f"ruav-plant: paused at t={self.sim.time_s:.3f} s; SIGUSR1 resumes", flush=True)
        while not (self.resume_requested or self.stop_requested):
            for ep in self.server.endpoints.values():
                with contextlib.suppress(LinkClosed):
                    ep.poll(0.0)  # drain what the FCCs send meanwhile (heartbeats)
            time.sleep(0.01)
        print(f"ruav-plant: resumed at t={self.sim.time_s:.3f} s", flush=True)

    def _count_missed(self, previous_step_usec: int, started_late: bool) -> None:
        """Real time: a connected FCC whose answer to the previous step was not there by this step missed a cycle;
        it missed this step's deadline then, or when the step itself started more than one period late."""
        if started_late and self.server.connected:  # not while waiting for the FCCs to start
            self.late_start_steps += 1
        for vid, state in self.server.vehicles.items():
            if state.connected and not state.closed and previous_step_usec > 0:
                last = state.last_answer
                missed = last is None or last.time_usec < previous_step_usec
                if missed:
                    self.missed_cycles[vid] = self.missed_cycles.get(vid, 0) + 1
                if missed or started_late:
                    self.missed_deadlines[vid] = self.missed_deadlines.get(vid, 0) + 1

    def _watch_links_and_ground(self, sim: Simulation) -> None:
        """Log a link lost (its FCC fell out of lockstep or hung up, after it had answered) and every ground
        contact with its vertical speed, so a dead FCC's vehicle is seen to fall and hit (docs/reliability.md)."""
        for vid, state in self.server.vehicles.items():
            lost = state.closed or (state.last_answer is not None and not state.connected)
            if lost and vid not in self.lost_links:
                self.lost_links[vid] = sim.time_s
                print(f"ruav-plant: veh{vid}: link lost at t={sim.time_s:.3f} s (no answers; holding its last "
                      f"actuators)", file=sys.stderr, flush=True)  # fmt: skip
            elif not lost and vid in self.lost_links and state.connected:
                del self.lost_links[vid]
                self.rotor_stopped.discard(vid)
                print(f"ruav-plant: veh{vid}: link back at t={sim.time_s:.3f} s", file=sys.stderr, flush=True)
            elif (lost and vid not in self.rotor_stopped
                  and sim.time_s - self.lost_links[vid] >= SIGNAL_LOSS_ROTOR_STOP_S):  # fmt: skip
                # No actuator signal for that long: an ESC or governor stops the motor on signal loss.
                sim.apply(vid, ActuatorCommand(sim.time_usec, armed=False))
                self.rotor_stopped.add(vid)
                print(f"ruav-plant: veh{vid}: no actuator signal for {SIGNAL_LOSS_ROTOR_STOP_S:g} s: rotor stopped "
                      f"at t={sim.time_s:.3f} s", file=sys.stderr, flush=True)  # fmt: skip
        for v in sim.vehicles:
            was, vd_before = self._on_ground.get(v.sysid, (True, 0.0))
            if v.state.on_ground and not was:  # the speed it hit with is the one of the step before
                self.ground_contacts.append((v.sysid, sim.time_s, vd_before))
                print(f"ruav-plant: veh{v.sysid}: ground contact at t={sim.time_s:.3f} s, {vd_before:.2f} m/s down",
                      file=sys.stderr, flush=True)  # fmt: skip
            self._on_ground[v.sysid] = (v.state.on_ground, v.state.velocity_ned_m_s[2])

    def _log_late(self, vid: int) -> None:
        now = time.monotonic()
        if now - self._last_late_log.get(vid, -1e9) >= LATE_LOG_EVERY_S:
            self._last_late_log[vid] = now
            s = self.server.vehicles[vid]
            print(
                f"ruav-plant: veh{vid} late at t={self.sim.time_s:.3f} s (no answer in {self.options.answer_timeout_s}"
                f" s; {s.late_steps} late steps so far; holding its last actuators)",
                file=sys.stderr,
            )

    def summary(self, wall_s: float) -> str:
        sim = self.sim
        rtf = sim.time_s / wall_s if wall_s > 0 else 0.0
        parts = [f"ruav-plant: {sim.step_count} steps, sim {sim.time_s:.2f} s, wall {wall_s:.2f} s, RTF {rtf:.2f}"]
        for vid, ep in self.server.endpoints.items():
            st = ep.stats
            vs = self.server.vehicles[vid]
            v = sim.vehicles[sim.index_of[vid]]
            parts.append(
                f"veh{vid} rx {st.frames_rx} tx {st.frames_tx} crc {st.crc_errors} gaps {st.seq_gaps} "
                f"junk {st.junk_bytes}B late {vs.late_steps} fixed {v.fixed_inputs} "
                + (f"stale {vs.stale_answers}" if self.options.lockstep else
                   f"missed {self.missed_cycles.get(vid, 0)} deadlines {self.missed_deadlines.get(vid, 0)} "
                   f"late answers {vs.late_answers}")
            )
        if not self.options.lockstep:
            parts.append(f"late-started steps {self.late_start_steps}")
        if self.options.realtime_priority is not None:
            parts.append(f"SCHED_FIFO priority {self.realtime_priority}" if self.realtime_priority is not None
                         else "normal priority (SCHED_FIFO refused)")  # fmt: skip
        return "; ".join(parts)

    def summary_dict(self, wall_s: float) -> dict[str, object]:
        """The plant's part of docs/cli.md's summary.json (mission completion is the FCCs' to say)."""
        sim = self.sim
        clear = sim.clearance.summary().to_dict()
        by_sysid = {v["sysid"]: v for v in clear["vehicles"]}  # type: ignore[index, union-attr]
        vehicles = []
        for v, spec in zip(sim.vehicles, sim.scenario.vehicles, strict=True):
            c = by_sysid[v.sysid]
            vehicles.append({
                "sysid": v.sysid,
                "collisions": c["collisions"],
                "min_clearance_m": c["min_clearance_m"],
                "path_length_m": round(v.path_length_m, 3),
                "planned_length_m": round(spec.planned_length_m, 3),
                "flight_time_s": round(v.airborne_s, 3),
                "link": self.server.endpoints[v.sysid].stats.as_dict(),
                "late_steps": self.server.vehicles[v.sysid].late_steps,
                "late_answers": self.server.vehicles[v.sysid].late_answers,
                "missed_deadlines": self.missed_deadlines.get(v.sysid, 0),
                "link_lost_at_s": None if v.sysid not in self.lost_links else round(self.lost_links[v.sysid], 3),
                "ground_contacts": [{"t_s": round(t, 3), "down_m_s": round(vd, 3)}
                                    for sid, t, vd in self.ground_contacts if sid == v.sysid],
                "fixed_inputs": v.fixed_inputs,
                "line_faults": self._line_faults(v.sysid),
            })
        return {
            "scenario": sim.scenario.name,
            "vehicles": vehicles,
            "collisions": clear["collisions"],
            "min_separation_m": clear["min_separation_m"],
            "sim_time_s": round(sim.time_s, 3),
            "hil_rate_hz": sim.rate_hz,
            "wall_time_s": round(wall_s, 3),
            "real_time_factor": round(sim.time_s / wall_s, 3) if wall_s > 0 else None,
            "late_steps": sum(v["late_steps"] for v in vehicles),  # type: ignore[misc]
            "late_start_steps": self.late_start_steps,
            "missed_deadlines": sum(self.missed_deadlines.values()),
            "flight_real_time_factor": self._flight_rtf(),
            "cpu_s": round(time.process_time(), 3),
            "flight_cpu_s": round(time.process_time() - self.flight_started_cpu_s, 3),  # from the end of set-up
            "flight_sim_s": round(sim.time_s - self.flight_started_sim_s, 3),
            "realtime_priority": self.realtime_priority,  # SCHED_FIFO obtained, None: normal priority
        }

    def _line_faults(self, sysid: int) -> dict[str, dict[str, int]]:
        """What the line's faults did, by direction (zeros without faults)."""
        to_fcc, from_fcc = self.lines[sysid].fault_counters
        return {"to_fcc": asdict(to_fcc), "from_fcc": asdict(from_fcc)}

    def _flight_rtf(self) -> float | None:
        """Simulated over wall time from the end of the set-up pause (without one, from the start) to now."""
        if self.flight_started_wall_s is None:
            return None
        wall = time.monotonic() - self.flight_started_wall_s
        return round((self.sim.time_s - self.flight_started_sim_s) / wall, 3) if wall > 0 else None

    def close(self) -> None:
        if self.flightgear is not None:
            self.flightgear.close()
        if self.log is not None:
            self.log.close()
        for line in self.lines.values():
            line.close()


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="ruav-plant", description=__doc__.splitlines()[0])
    p.add_argument("--vehicles", type=int, help="number of vehicles (default: the scenario's, or 1)")
    p.add_argument("--pty-dir", type=Path, required=True, help="where to link the FCC ends: DIR/veh1 .. DIR/vehN")
    p.add_argument("--model", choices=["heli", "jsbsim"], default="heli", help="the dynamics model (default: heli)")
    p.add_argument("--scenario", type=Path, help="a scenario TOML file (docs/plant-world.md)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="lockstep", action="store_true", default=True, help="(default)")
    mode.add_argument("--realtime", dest="lockstep", action="store_false", help="pace steps by the wall clock")
    p.add_argument("--rate-hz", type=float, default=DEFAULT_HIL_RATE_HZ,
                   help=f"simulation and HIL_SENSOR rate, {MIN_HIL_RATE_HZ:g}..{MAX_HIL_RATE_HZ:g} "
                   f"(default {DEFAULT_HIL_RATE_HZ:g})")
    p.add_argument("--baud", type=int, default=921600)
    p.add_argument("--paced", action="store_true", help="pace each line at baud/10 bytes per second like RS232")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's, or 0)")
    p.add_argument("--duration-s", type=float, help="stop after this much simulated time")
    p.add_argument("--answer-timeout-s", type=float, default=0.5, help="lockstep wait for an FCC (default 0.5)")
    p.add_argument("--truth-log", type=Path, help="write the truth log here (.npz, or .csv)")
    p.add_argument("--summary-json", type=Path, help="write the run's clearances, collisions and paths here on exit")
    p.add_argument("--pause-at-s", type=float, help="hold simulated time at this instant until SIGUSR1 (for a GCS "
                   "to set up missions at a deterministic instant)")
    add_flightgear_arguments(p)
    # --- wind (issue 14; docs/plant-world.md): override the scenario's [world] wind
    p.add_argument("--wind", metavar="SPEED@FROM_DEG", help="steady wind, m/s from a direction (e.g. 5@270)")
    p.add_argument("--turbulence", metavar="LEVEL", help="Dryden turbulence: none, light, moderate or severe")
    p.add_argument("--gps-outage", type=float, nargs=2, metavar=("START_S", "DURATION_S"),
                   help="send no HIL_GPS from START_S for DURATION_S of simulated time (a GPS loss)")
    p.add_argument("--hil-fault", action="append", default=[], metavar="START_S:DURATION_S:drop=R|bitflip=R",
                   help="faults on every HIL line, both directions, from START_S for DURATION_S of simulated time: "
                        "drop=R loses each byte with probability R, bitflip=R flips one bit of each byte with "
                        "probability R (e.g. 10:1:drop=1); repeatable, phases must not overlap")
    p.add_argument("--realtime-priority", type=int, metavar="PRIO",
                   help="with --realtime: step under SCHED_FIFO at this priority, 1..99 (needs root or CAP_SYS_NICE; "
                        "without, a warning and normal priority; docs/scale.md)")
    return p.parse_args(argv)


def hil_fault_schedule(texts: list[str]) -> tuple[FaultPhase, ...]:
    """The ``--hil-fault`` phases; ValueError naming the flag and the bad value."""
    phases = []
    for text in texts:
        try:
            phases.append(parse_fault_phase(text))
        except ValueError as exc:
            raise ValueError(f"--hil-fault {text}: {exc}") from None
    try:
        return checked_schedule(phases)
    except ValueError as exc:
        raise ValueError(f"--hil-fault: {exc}") from None


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if (problem := hil_rate_problem(args.rate_hz)) is not None:
        print(f"ruav-plant: --rate-hz: {problem}", file=sys.stderr)
        return 2
    if args.realtime_priority is not None and (
        problem := realtime_flag_problem(args.realtime_priority, realtime=not args.lockstep)
    ):
        print(f"ruav-plant: --realtime-priority: {problem}", file=sys.stderr)
        return 2
    try:
        scenario: Scenario = load_scenario(args.scenario) if args.scenario else default_scenario(args.vehicles or 1)
        scenario = with_wind_flags(scenario, args.wind, args.turbulence)
    except ScenarioError as exc:
        print(f"ruav-plant: {exc}", file=sys.stderr)
        return 2
    if args.vehicles is not None and args.vehicles != len(scenario.vehicles):
        print(f"ruav-plant: --vehicles {args.vehicles} but {args.scenario} has {len(scenario.vehicles)}",
              file=sys.stderr)
        return 2
    try:
        hil_faults = hil_fault_schedule(args.hil_fault)
    except ValueError as exc:
        print(f"ruav-plant: {exc}", file=sys.stderr)
        return 2
    seed = args.seed if args.seed is not None else scenario.seed
    if args.model == "jsbsim":
        from plant.dynamics.jsbsim_model import JSBSimHelicopter, JSBSimModelError

        try:
            model = JSBSimHelicopter(turbulence=scenario.world.wind.turbulence, seed=seed)  # JSBSim's own Dryden
            sim = Simulation(scenario, rate_hz=args.rate_hz, seed=seed, model=model)
        except JSBSimModelError as exc:
            print(f"ruav-plant: {exc}", file=sys.stderr)
            return 2
    else:
        sim = Simulation(scenario, rate_hz=args.rate_hz, seed=seed)
    options = PlantOptions(
        pty_dir=args.pty_dir, lockstep=args.lockstep, rate_hz=args.rate_hz, baud=args.baud, paced=args.paced,
        seed=seed, duration_s=args.duration_s, answer_timeout_s=args.answer_timeout_s, truth_log=args.truth_log,
        pause_at_s=args.pause_at_s, summary_json=args.summary_json, flightgear=flightgear_config(args),
        gps_outage_s=tuple(args.gps_outage) if args.gps_outage else None, hil_faults=hil_faults,
        realtime_priority=args.realtime_priority,
    )  # fmt: skip
    try:
        node = PlantNode(sim, options)
    except OSError as exc:
        print(f"ruav-plant: cannot make the lines in {args.pty_dir}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGINT, node.request_stop)
    signal.signal(signal.SIGTERM, node.request_stop)
    signal.signal(signal.SIGUSR1, node.resume)
    links = ", ".join(str(node.link_path(v.sysid)) for v in sim.vehicles)
    print(f"ruav-plant: {len(sim.vehicles)} vehicle(s) at {args.rate_hz:g} Hz, "
          f"{'lockstep' if args.lockstep else 'real time'}; FCC ends: {links}", flush=True)
    t0 = time.monotonic()
    try:
        node.run()
    finally:
        wall = time.monotonic() - t0
        node.close()
        if options.summary_json is not None:
            options.summary_json.parent.mkdir(parents=True, exist_ok=True)
            options.summary_json.write_text(json.dumps(node.summary_dict(wall), indent=2) + "\n")
    print(node.summary(wall), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
