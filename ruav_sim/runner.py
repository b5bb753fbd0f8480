"""``ruav-sim SCENARIO``: a whole scenario flown by separate processes, as on the bench (docs/cli.md).

It starts ``ruav-plant`` and one ``ruav-fcc`` per vehicle over ptys, and plays the ground station through the
``gcs`` library over UDP: each vehicle gets its mission (take-off, the scenario's waypoints at its speed, a landing
at the last one) and the known obstacles as its fence (circle exclusions), is armed and started. The plant is held
at ``SETUP_AT_S`` of simulated time while this happens, so in lockstep the run depends on the seed alone. It then
waits until every vehicle has landed (or ``--duration-s`` of simulated time passes), and writes into OUT:
``summary.json`` (docs/cli.md's keys), one tlog per vehicle, the plant's truth log, and the figures
(trajectories, and altitude, yaw rate, pitch and roll against time). It exits 1 when a vehicle collided or did not
complete its mission, 2 on a setup error.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import common as M

import gcs
from fcc.avoidance import ALGORITHMS, DEFAULT_ALGORITHM, algorithm_code
from hil_bridge.geo import LocalFrame
from hil_bridge.rates import DEFAULT_HIL_RATE_HZ, MAX_HIL_RATE_HZ, MIN_HIL_RATE_HZ, hil_rate_problem
from hil_bridge.realtime_sched import SUGGESTED_REALTIME_PRIORITY, obtained_priority, realtime_flag_problem
from plant.flightgear.cli import add_flightgear_arguments, flightgear_argv, flightgear_config
from plant.flightgear.sender import FlightGearConfig
from plant.scenario import ScenarioError, load_scenario, with_wind_flags
from ruav_sim.fcc_fork import ForkedFcc, fork_available, start_server
from ruav_sim.plan import fence_for, mission_for

# Telemetry the orchestrator does not look at, stopped on its own link to each FCC (16 FCCs would otherwise send
# it some 400 messages a second, for nothing; mode, arming, position and mission progress stay).
UNWATCHED_STREAMS = (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_VFR_HUD)
LOCKSTEP_ANSWER_TIMEOUT_S = 5.0  # wall seconds the plant waits for an FCC's answer before holding its actuators
SETUP_AT_S = 6.0  # simulated time at which missions are set up: the estimators have converged by then
FORK_FROM_VEHICLES = 2  # from this many vehicles on, the FCCs are forked from a fork server (ruav_sim.fcc_fork)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass(frozen=True, slots=True)
class SimOptions:
    model: str = "heli"
    lockstep: bool = True
    duration_s: float = 400.0  # simulated seconds at most
    extra_gcs: tuple[str, ...] = ()
    avoidance: bool = True
    avoider: str = DEFAULT_ALGORITHM  # OA_ALGO by name (fcc.avoidance.ALGORITHMS)
    quiet: bool = False
    wall_timeout_s: float = 900.0
    flightgear: FlightGearConfig | None = None  # passed on to the plant (docs/flightgear.md)
    wind: str | None = None  # --wind SPEED@FROM_DEG over the scenario's [world] wind (issue 14)
    turbulence: str | None = None  # --turbulence LEVEL
    # the plant's wait for an FCC's answer (wall s) before it steps past it; None: LOCKSTEP_ANSWER_TIMEOUT_S in
    # lockstep (a loaded machine can hold an FCC up longer than the plant's 0.5 s default), the plant's own in real time
    answer_timeout_s: float | None = None
    figures: bool = True
    hil_rate_hz: float = DEFAULT_HIL_RATE_HZ  # the plant's step and HIL_SENSOR rate (hil_bridge/rates.py)
    realtime_priority: int | None = None  # real time only: the plant's SCHED_FIFO priority, the FCCs' one below
    # the FCCs forked from a fork server that loaded their kernels once (ruav_sim.fcc_fork), not each started as
    # `python -m fcc`; off, with one vehicle, or in a daemonic process (a pool's worker), the latter
    fork_fccs: bool = True


def fcc_priority(plant_priority: int) -> int:
    """The FCCs' SCHED_FIFO priority under a plant at ``plant_priority``: one below, so that the plant, which owns
    the clock and whose late step makes every FCC late, is never queued behind an FCC's cycle (1 stays 1)."""
    return max(plant_priority - 1, 1)


class _Lines:
    """A process's output lines, collected by a thread (so waiting on one never blocks the other)."""

    def __init__(self, stream, echo: tuple[str, ...] = ()) -> None:
        self.lines: list[str] = []
        self._echo = echo
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in iter(stream.readline, ""):
            self.lines.append(line.rstrip("\n"))
            if any(flag in line for flag in self._echo):  # the plant's warnings about these: the user should see them
                print(line, end="", file=sys.stderr, flush=True)

    def has(self, text: str) -> bool:
        return any(text in line for line in self.lines)


def run(scenario_path: Path, out: Path, options: SimOptions = SimOptions()) -> dict:
    """Fly a scenario; the summary (also written to OUT/summary.json)."""
    scenario = with_wind_flags(load_scenario(scenario_path), options.wind, options.turbulence)
    out.mkdir(parents=True, exist_ok=True)
    if not (out / "scenario.toml").exists() or not (out / "scenario.toml").samefile(scenario_path):
        shutil.copyfile(scenario_path, out / "scenario.toml")  # ruav-replay draws its obstacles from it
    frame = LocalFrame(scenario.home)
    sysids = [v.sysid for v in scenario.vehicles]
    wall0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="ruav-sim-") as pty_dir:
        plant_cmd = [sys.executable, "-m", "plant", "--scenario", str(scenario_path), "--pty-dir", pty_dir,
                     "--model", options.model, "--truth-log", str(out / "truth.npz"),
                     "--summary-json", str(out / "plant_summary.json"), "--pause-at-s", str(SETUP_AT_S),
                     "--duration-s", str(options.duration_s), "--rate-hz", str(options.hil_rate_hz)]  # fmt: skip
        if not options.lockstep:
            plant_cmd.append("--realtime")
            if options.realtime_priority is not None:
                plant_cmd += ["--realtime-priority", str(options.realtime_priority)]
        plant_cmd += flightgear_argv(options.flightgear)
        plant_cmd += [f"{flag}={value}" for flag, value in (("--wind", options.wind),
                      ("--turbulence", options.turbulence)) if value is not None]  # fmt: skip
        if options.answer_timeout_s is not None or options.lockstep:
            timeout_s = options.answer_timeout_s if options.answer_timeout_s is not None else LOCKSTEP_ANSWER_TIMEOUT_S
            plant_cmd += ["--answer-timeout-s", str(timeout_s)]
        # One BLAS thread per process: the bench runs many small-array processes on few cores, where OpenBLAS's
        # idle worker threads (one per core, in each process) spin and take CPU from the others.
        env = {**os.environ, "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}
        plant = subprocess.Popen(plant_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        echo = ("--realtime-priority",) + (("--flightgear",) if options.flightgear is not None else ())
        plant_out, plant_err = _Lines(plant.stdout), _Lines(plant.stderr, echo=echo)
        fccs: dict[int, subprocess.Popen[str] | ForkedFcc] = {}
        # one FCC gains nothing by a fork server (it starts as one FCC does, and then imports ruav-sim's modules too)
        fork = options.fork_fccs and len(sysids) >= FORK_FROM_VEHICLES and fork_available()
        if fork:
            start_server(env)  # loading the FCC while the plant starts
        links: dict[int, gcs.Link] = {}
        try:
            _wait(lambda: all((Path(pty_dir) / f"veh{s}").exists() for s in sysids) or plant.poll() is not None,
                  120.0, "the plant's ptys")  # fmt: skip
            if plant.poll() is not None:
                raise SetupError(f"ruav-plant exited: {' '.join(plant_err.lines)[-300:]}")
            params = out / "fcc_params.parm"
            params.write_text(f"OA_ENABLE {1 if options.avoidance else 0}\nOA_ALGO {algorithm_code(options.avoider)}\n")
            for s in sysids:
                port = free_udp_port()
                argv = ["--hil", f"{pty_dir}/veh{s}", "--sysid", str(s), "--gcs", f"udpout:127.0.0.1:{port}",
                        "--tlog", str(out / f"veh{s}.tlog"), "--params", str(params)]  # fmt: skip
                for url in options.extra_gcs:
                    argv += ["--gcs", url]
                if not options.lockstep and options.realtime_priority is not None:
                    argv += ["--realtime-priority", str(fcc_priority(options.realtime_priority))]
                if fork:
                    fccs[s] = ForkedFcc(argv, out / f"fcc{s}.log", env)
                else:
                    log = open(out / f"fcc{s}.log", "w")  # noqa: SIM115 - the process owns it until it exits
                    fccs[s] = subprocess.Popen([sys.executable, "-m", "fcc", *argv], stdout=log,
                                               stderr=subprocess.STDOUT, text=True, env=env)  # fmt: skip
                links[s] = gcs.connect(f"udpin:127.0.0.1:{port}")
            _wait(lambda: plant_out.has("paused at") or plant.poll() is not None, 120.0, "the plant's set-up pause")
            if plant.poll() is not None:
                raise SetupError(f"ruav-plant exited: {' '.join(plant_err.lines)[-300:]}")
            vehicles = {}
            for spec in scenario.vehicles:
                v = gcs.wait_vehicle(links[spec.sysid], spec.sysid, timeout_s=120.0)
                for msg_id in UNWATCHED_STREAMS:  # this link only: a --gcs ground station keeps its own rates
                    v.set_message_interval(msg_id, 0.0)
                v.upload_mission(mission_for(spec, frame))
                v.upload_fence(fence_for(scenario, frame))
                ack = v.arm()
                if not ack.accepted:
                    raise SetupError(f"veh{spec.sysid} refused to arm: {ack.result_name}")
                ack = v.start_mission()
                if not ack.accepted:
                    raise SetupError(f"veh{spec.sysid} refused the mission: {ack.result_name}")
                vehicles[spec.sysid] = v
            # Each FCC set its policy when its cycle loop started, before it answered the set-up above.
            fcc_priorities = [obtained_priority(p.pid) for p in fccs.values()]
            plant.send_signal(signal.SIGUSR1)
            complete = _fly(vehicles, {s.sysid: len(mission_for(s, frame)) for s in scenario.vehicles}, plant,
                            options)  # fmt: skip
        finally:
            if plant.poll() is None:
                plant.send_signal(signal.SIGINT)
            try:
                plant.wait(timeout=30)
            except subprocess.TimeoutExpired:
                plant.kill()
            for p in fccs.values():
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
            for link in links.values():
                link.close()
    wall_s = time.monotonic() - wall0
    plant_summary = json.loads((out / "plant_summary.json").read_text())
    summary = _summary(plant_summary, complete, wall_s)
    summary["realtime_priority_requested"] = None if options.lockstep else options.realtime_priority
    summary["fcc_realtime_priority"] = None if None in fcc_priorities else min(fcc_priorities, default=None)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    from ruav_sim.figures import draw  # matplotlib (the sim extra) only once a run has something to draw

    summary["figures"] = [str(p) for p in draw(out / "truth.npz", scenario, out)] if options.figures else []
    return summary


class SetupError(RuntimeError):
    pass


def _wait(done, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            raise SetupError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _fly(vehicles: dict[int, gcs.Vehicle], n_items: dict[int, int], plant: subprocess.Popen[str],
         options: SimOptions) -> dict[int, bool]:  # fmt: skip
    """Wait until every vehicle has landed after its mission (or the plant's run ends); who completed it."""
    deadline = time.monotonic() + options.wall_timeout_s
    next_print = 0.0
    # A vehicle is done when a HEARTBEAT sent after its last item was reached says it is disarmed. Heartbeats come
    # once a wall-clock second, and a fast lockstep run can fly a whole leg in less: the last one seen before the
    # reach may still be the one from before arming.
    beats_at_reach: dict[int, int] = {}
    done = dict.fromkeys(vehicles, False)
    while time.monotonic() < deadline and plant.poll() is None:
        states = {s: v.state for s, v in vehicles.items()}
        for s, st in states.items():
            if st.mission.last_reached == n_items[s] - 1:
                beats_at_reach.setdefault(s, st.heartbeats)
                done[s] = st.heartbeats > beats_at_reach[s] and not st.armed
        if all(done.values()):
            break
        if not options.quiet and time.monotonic() >= next_print:
            next_print = time.monotonic() + 1.0
            parts = []
            for s, st in states.items():
                pos = st.position
                alt = f"{pos.relative_alt_m:5.1f} m" if pos is not None else "  -  "
                reached = st.mission.last_reached
                parts.append(f"veh{s} {st.mode_name:7s} {alt} "
                             f"item {'-' if reached is None else reached}/{n_items[s] - 1}")  # fmt: skip
            t = max((st.position.time_boot_ms * 1e-3 for st in states.values() if st.position is not None),
                    default=0.0)
            print(f"\r  t={t:6.1f} s  " + "   ".join(parts), end="", flush=True)
        time.sleep(0.1)
    if not options.quiet:
        print()
    return done


def _summary(plant: dict, complete: dict[int, bool], wall_s: float) -> dict:
    vehicles = []
    for v in plant["vehicles"]:
        vehicles.append({
            "sysid": v["sysid"],
            "mission_complete": bool(complete.get(v["sysid"], False)),
            "collisions": v["collisions"],
            "min_clearance_m": v["min_clearance_m"],
            "path_length_m": v["path_length_m"],
            "planned_length_m": v["planned_length_m"],
            "flight_time_s": v["flight_time_s"],
            "late_steps": v.get("late_steps", 0),
            "late_answers": v.get("late_answers", 0),
            "missed_deadlines": v.get("missed_deadlines", 0),
        })
    sim_s = plant["sim_time_s"]
    return {
        "scenario": plant["scenario"],
        "vehicles": vehicles,
        "collisions": plant["collisions"],
        "min_separation_m": plant["min_separation_m"],
        "sim_time_s": sim_s,
        "hil_rate_hz": plant.get("hil_rate_hz", DEFAULT_HIL_RATE_HZ),
        "wall_time_s": round(wall_s, 3),
        "real_time_factor": round(sim_s / wall_s, 3) if wall_s > 0 else None,  # the whole run, set-up included
        "flight_real_time_factor": plant.get("flight_real_time_factor"),  # from the end of set-up to the end
        "late_steps": plant.get("late_steps", 0),
        "missed_deadlines": plant.get("missed_deadlines", 0),
        "realtime_priority": plant.get("realtime_priority"),  # the plant's SCHED_FIFO priority, None: normal
    }


def verdict(summary: dict, margin_m: float = 1.0) -> list[str]:
    """What went wrong in a run ([] when nothing did)."""
    problems = []
    for v in summary["vehicles"]:
        if not v["mission_complete"]:
            problems.append(f"veh{v['sysid']} did not complete its mission")
        if v["collisions"]:
            problems.append(f"veh{v['sysid']} collided {v['collisions']} time(s)")
        clearance = v["min_clearance_m"]
        if clearance is not None and clearance < margin_m:
            problems.append(f"veh{v['sysid']} came within {clearance:.2f} m (margin {margin_m} m)")
    return problems


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ruav-sim", description=__doc__.splitlines()[0])
    p.add_argument("scenario", type=Path, help="a scenario TOML file (scenarios/)")
    p.add_argument("--model", choices=["heli", "jsbsim"], default="heli")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="lockstep", action="store_true", default=True, help="(default)")
    mode.add_argument("--realtime", dest="lockstep", action="store_false")
    p.add_argument("--duration-s", type=float, default=400.0, help="simulated seconds at most (default 400)")
    p.add_argument("--out", type=Path, help="output directory (default out/SCENARIO)")
    p.add_argument("--gcs", action="append", default=[], metavar="URL",
                   help="also send each FCC's telemetry here, e.g. udpout:127.0.0.1:14550 for QGroundControl")
    p.add_argument("--no-avoidance", action="store_true", help="fly with obstacle avoidance off")
    p.add_argument("--avoider", choices=list(ALGORITHMS), default=DEFAULT_ALGORITHM,
                   help=f"the FCCs' avoidance algorithm, OA_ALGO (default {DEFAULT_ALGORITHM})")
    add_flightgear_arguments(p)
    p.add_argument("--wind", metavar="SPEED@FROM_DEG", help="steady wind over the scenario's (e.g. 5@270)")
    p.add_argument("--turbulence", metavar="LEVEL", help="Dryden turbulence: none, light, moderate or severe")
    p.add_argument("--hil-rate-hz", type=float, default=DEFAULT_HIL_RATE_HZ, metavar="HZ",
                   help=f"the HIL step rate, {MIN_HIL_RATE_HZ:g}..{MAX_HIL_RATE_HZ:g} "
                   f"(default {DEFAULT_HIL_RATE_HZ:g}; 100 for many vehicles, docs/scale.md)")
    p.add_argument("--realtime-priority", type=int, metavar="PRIO",
                   help="with --realtime: run the plant under SCHED_FIFO at PRIO (1..99, e.g. "
                   f"{SUGGESTED_REALTIME_PRIORITY}) and the FCCs one below; needs root or CAP_SYS_NICE (without, a "
                   "warning and normal priority); docs/scale.md")
    args = p.parse_args(argv)
    if not args.scenario.exists():
        print(f"ruav-sim: {args.scenario}: no such file", file=sys.stderr)
        return 2
    if (problem := hil_rate_problem(args.hil_rate_hz)) is not None:
        print(f"ruav-sim: --hil-rate-hz: {problem}", file=sys.stderr)
        return 2
    if args.realtime_priority is not None and (
        problem := realtime_flag_problem(args.realtime_priority, realtime=not args.lockstep)
    ):
        print(f"ruav-sim: --realtime-priority: {problem}", file=sys.stderr)
        return 2
    out = args.out or Path("out") / args.scenario.stem
    opts = SimOptions(model=args.model, lockstep=args.lockstep, duration_s=args.duration_s,
                      extra_gcs=tuple(args.gcs), avoidance=not args.no_avoidance, avoider=args.avoider,
                      flightgear=flightgear_config(args), wind=args.wind,
                      turbulence=args.turbulence, hil_rate_hz=args.hil_rate_hz,
                      realtime_priority=args.realtime_priority)  # fmt: skip
    try:
        import ruav_sim.figures  # noqa: F401 - before a minute of flying: the figures need matplotlib
    except ImportError as exc:
        print(f"ruav-sim: {exc}", file=sys.stderr)
        return 2
    print(f"ruav-sim: {args.scenario} -> {out}/", flush=True)
    try:
        summary = run(args.scenario, out, opts)
    except (ScenarioError, SetupError, gcs.GcsError) as exc:
        print(f"ruav-sim: {exc}", file=sys.stderr)
        return 2
    for v in summary["vehicles"]:
        clearance = v["min_clearance_m"]
        print(f"  veh{v['sysid']}: mission {'complete' if v['mission_complete'] else 'NOT complete'}, "
              f"collisions {v['collisions']}, min clearance "
              f"{'-' if clearance is None else f'{clearance:.2f} m'}, path {v['path_length_m']:.0f} m "
              f"(planned {v['planned_length_m']:.0f} m), flight {v['flight_time_s']:.0f} s")  # fmt: skip
    sep = summary["min_separation_m"]
    print(f"  run: collisions {summary['collisions']}, min separation {'-' if sep is None else f'{sep:.2f} m'}, "
          f"sim {summary['sim_time_s']:.0f} s in {summary['wall_time_s']:.0f} s wall "
          f"(RTF {summary['real_time_factor']}, flight RTF {summary['flight_real_time_factor']}); late steps "
          f"{summary['late_steps']}, missed deadlines {summary['missed_deadlines']}")  # fmt: skip
    if summary["realtime_priority_requested"] is not None:
        print(f"  SCHED_FIFO priority obtained: plant {summary['realtime_priority'] or 'none (normal)'}, FCCs "
              f"{summary['fcc_realtime_priority'] or 'none (normal, or not all of them)'}")  # fmt: skip
    print(f"  summary: {out / 'summary.json'}; figures: {', '.join(summary['figures'])}")
    if not args.lockstep and summary["missed_deadlines"]:
        print(f"ruav-sim: warning: the real-time run could not keep up: {summary['missed_deadlines']} missed "
              "deadlines (per vehicle in summary.json)", file=sys.stderr)
    if summary["late_steps"]:
        print(f"ruav-sim: warning: {summary['late_steps']} steps went on without an FCC's answer (holding its last "
              "actuators)", file=sys.stderr)
    problems = verdict(summary)
    for problem in problems:
        print(f"ruav-sim: {problem}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

