"""How the bench scales with the number of RUAVs (docs/scale.md).

N RUAVs on a circle swap to their antipodes through the shared centre, avoidance on, flown by ruav-sim's own
processes (one plant, one FCC per vehicle, MAVLink 2 over ptys). First in lockstep for each N, one table: the
whole-run and flight real-time factors, the CPU microseconds per vehicle-step on the plant side and on the FCC side
(process CPU time over the steps flown), and the raw pty round-trip bound measured in the same run (a bare
HIL_SENSOR/HIL_ACTUATOR_CONTROLS echo between two processes, as tools/bench_link.py does). Then N = 8 and 16 with
--realtime for 60 s of flight: missed deadlines, late FCC answers and missions complete.

    python tools/bench_scale.py                       # everything (about half an hour on two cores)
    python tools/bench_scale.py --n 1,2 --no-realtime # a quick look
    python tools/bench_scale.py --write-scenario scenarios/sixteen_swap.toml --n 16 --no-lockstep --no-realtime
    python tools/bench_scale.py --inprocess --n 8 --duration-s 60   # the in-process lane's CPU per vehicle-step
    python tools/bench_scale.py --inprocess --scenario scenarios/paper_case3.toml --duration-s 60
    python tools/bench_scale.py --n 8,16 --hil-rate-hz 250,100   # each N at both HIL rates (ruav-sim --hil-rate-hz)
    python tools/bench_scale.py --no-lockstep --realtime-n 8 --hil-rate-hz 100 --realtime-priority none,10 \
        --realtime-repeats 2    # real time at normal priority and under SCHED_FIFO 10, interleaved (as root)

With --inprocess the same circle swaps (or --scenario's file) are flown in this process instead (the sweep's lane,
``ruav_sim.inprocess.fly``: plant ``Simulation`` and one ``FlightComputer`` per vehicle, no ptys), and the table
gives the process CPU time of the flight over its vehicle-steps: the pure compute of a vehicle-step, both sides.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hil_bridge.rates import DEFAULT_HIL_RATE_HZ, hil_rate_problem
from hil_bridge.realtime_sched import parse_realtime_priority
from plant.scenario import load_scenario
from ruav_sim.inprocess import fly as fly_inprocess
from ruav_sim.runner import SimOptions, run


def circle_swap_toml(n: int, radius_m: float | None = None, speed_m_s: float = 4.0, seed: int = 16) -> str:
    """N RUAVs evenly on a circle, each flying through the centre to the opposite side (the issue's circle swap)."""
    r = radius_m if radius_m is not None else {1: 20.0, 2: 20.0, 4: 30.0, 8: 40.0}.get(n, 60.0)
    lines = [
        f"# {n} RUAVs on a circle of {r:g} m radius swap to their antipodes through the shared centre, all at 10 m:",
        "# every one reaches the centre at about the same time (tools/bench_scale.py writes this file).",
        f'description = "{n} RUAVs swapping to their antipodes across a {2 * r:g} m circle, through its centre"',
        "",
        "[home]\nlat_deg = 47.397742\nlon_deg = 8.545594\nalt_m = 488.0",
        "",
        f"[world]\nseed = {seed}",
    ]
    for i in range(n):
        a = 2.0 * math.pi * i / n
        n0, e0 = round(-r * math.cos(a), 3) + 0.0, round(-r * math.sin(a), 3) + 0.0  # + 0.0: no "-0.000"
        heading = math.degrees(a) % 360.0
        lines += ["", "[[vehicle]]", f"sysid = {i + 1}", f"start_ne_m = [{n0:.3f}, {e0:.3f}]",
                  f"start_heading_deg = {heading:.1f}", f"speed_m_s = {speed_m_s}",
                  f"waypoints_ne_alt_m = [[{-n0 + 0.0:.3f}, {-e0 + 0.0:.3f}, 10.0]]"]  # fmt: skip
    return "\n".join(lines) + "\n"


def pty_bound_hz(steps: int = 3000) -> float:
    """Round trips per second of a bare lockstep echo between two processes over one pty (hil_bridge.demo)."""
    out = subprocess.run([sys.executable, "-m", "hil_bridge.demo", "--steps", str(steps), "--json"],
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    return float(json.loads(out.stdout.strip().splitlines()[-1])["round_trips_per_s"])


def fcc_cpu_s(out: Path) -> float:
    """The FCCs' CPU seconds since they armed (at the end of set-up), from the summary line each prints on exit."""
    total = 0.0
    for log in out.glob("fcc*.log"):
        m = re.search(r"since armed ([0-9.]+) s", log.read_text())
        if m:
            total += float(m.group(1))
    return total


def fly(n: int, lockstep: bool, duration_s: float, workdir: Path, rate_hz: float = DEFAULT_HIL_RATE_HZ,
        realtime_priority: int | None = None) -> dict:  # fmt: skip
    scenario = workdir / f"swap{n}.toml"
    scenario.write_text(circle_swap_toml(n))
    out = workdir / f"out{n}{'' if lockstep else 'rt'}_{rate_hz:g}_{realtime_priority}"
    options = SimOptions(lockstep=lockstep, duration_s=duration_s, quiet=True, figures=False, hil_rate_hz=rate_hz,
                         realtime_priority=realtime_priority)  # fmt: skip
    summary = run(scenario, out, options)
    plant = json.loads((out / "plant_summary.json").read_text())
    steps = plant["flight_sim_s"] * rate_hz * n  # the flight: from the end of set-up, when the FCCs have armed
    summary["plant_cpu_us_per_vehicle_step"] = 1e6 * plant["flight_cpu_s"] / max(steps, 1.0)
    summary["fcc_cpu_us_per_vehicle_step"] = 1e6 * fcc_cpu_s(out) / max(steps, 1.0)
    return summary


def inprocess_table(scenarios: list[Path], duration_s: float, rates_hz: list[float]) -> None:
    """Each scenario flown in this process: CPU microseconds per vehicle-step (process time over the steps)."""
    print(f"in process, avoidance on (machine: {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f})")
    print(f"{'scenario':>24} {'N':>3} {'Hz':>4} {'sim s':>6} {'CPU s':>7} {'us/veh-step':>11} {'CPU s/sim s':>11} "
          f"{'complete':>8} {'collisions':>10}")  # fmt: skip
    for path in scenarios:
        scenario = load_scenario(path)
        n = len(scenario.vehicles)
        for rate in rates_hz:
            t0 = time.process_time()
            s = fly_inprocess(scenario, duration_s=duration_s, hil_rate_hz=rate).summary
            cpu = time.process_time() - t0
            steps = s["sim_time_s"] * rate * n
            done = sum(v["mission_complete"] for v in s["vehicles"])
            print(f"{path.stem:>24} {n:>3} {rate:>4g} {s['sim_time_s']:>6.0f} {cpu:>7.2f} "
                  f"{1e6 * cpu / max(steps, 1.0):>11.0f} {cpu / max(s['sim_time_s'], 1e-9):>11.3f} "
                  f"{done:>5}/{n:<2} {s['collisions']:>10}", flush=True)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", default="1,2,4,8,16", help="numbers of RUAVs for the lockstep table (default 1,2,4,8,16)")
    p.add_argument("--realtime-n", default="8,16", help="numbers of RUAVs for the --realtime runs (default 8,16)")
    p.add_argument("--no-lockstep", action="store_true", help="skip the lockstep table")
    p.add_argument("--no-realtime", action="store_true", help="skip the --realtime runs")
    p.add_argument("--duration-s", type=float, default=400.0, help="lockstep runs: simulated seconds at most")
    p.add_argument("--realtime-flight-s", type=float, default=60.0, help="--realtime runs: seconds of flight")
    p.add_argument("--write-scenario", type=Path, help="write the circle swap of the first --n here and go on")
    p.add_argument("--inprocess", action="store_true", help="fly in this process instead (CPU per vehicle-step)")
    p.add_argument("--scenario", type=Path, action="append", help="with --inprocess: fly this file (repeatable) "
                   "instead of the circle swaps of --n")  # fmt: skip
    p.add_argument("--hil-rate-hz", default=f"{DEFAULT_HIL_RATE_HZ:g}",
                   help="HIL step rates to fly each N at, e.g. 250,100 (default 250)")  # fmt: skip
    p.add_argument("--realtime-priority", default="none", metavar="LIST",
                   help="--realtime runs: SCHED_FIFO priorities of the plant (the FCCs one below; ruav-sim "
                   "--realtime-priority), 'none' for normal priority; e.g. none,10 flies each run both ways "
                   "(default none)")  # fmt: skip
    p.add_argument("--realtime-repeats", type=int, default=1, help="--realtime runs: fly each this many times, "
                   "interleaved with the other priorities (default 1)")  # fmt: skip
    args = p.parse_args(argv)
    priorities: list[int | None] = []
    for x in args.realtime_priority.split(","):
        try:
            priorities.append(None if x == "none" else parse_realtime_priority(x))
        except ValueError as exc:
            print(f"bench_scale: --realtime-priority: {exc} (give 'none' or 1..99)", file=sys.stderr)
            return 2
    ns = [int(x) for x in args.n.split(",") if x]
    rates = [float(x) for x in args.hil_rate_hz.split(",") if x]
    for rate in rates:
        if (problem := hil_rate_problem(rate)) is not None:
            print(f"bench_scale: --hil-rate-hz: {problem}", file=sys.stderr)
            return 2
    if args.write_scenario is not None:
        args.write_scenario.write_text(circle_swap_toml(ns[0]))
        print(f"wrote {args.write_scenario}")
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        work = Path(tmp)
        if args.inprocess:
            if args.scenario:
                inprocess_table(args.scenario, args.duration_s, rates)
                return 0
            paths = []
            for n in ns:
                paths.append(work / f"swap{n}.toml")
                paths[-1].write_text(circle_swap_toml(n))
            inprocess_table(paths, args.duration_s, rates)
            return 0
        if not args.no_lockstep:
            print("lockstep, circle swap, avoidance on (machine: "
                  f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f})")  # fmt: skip
            print(f"{'N':>3} {'Hz':>4} {'sim s':>6} {'RTF':>6} {'flight RTF':>10} {'plant us/veh-step':>17} "
                  f"{'FCC us/veh-step':>15} {'pty bound RTF':>13} {'complete':>8} {'collisions':>10}")  # fmt: skip
            for n in ns:
                for rate in rates:
                    s = fly(n, True, args.duration_s, work, rate)
                    bound = pty_bound_hz() / rate
                    done = sum(v["mission_complete"] for v in s["vehicles"])
                    print(f"{n:>3} {rate:>4g} {s['sim_time_s']:>6.0f} {s['real_time_factor']:>6.2f} "
                          f"{s['flight_real_time_factor']:>10.2f} {s['plant_cpu_us_per_vehicle_step']:>17.0f} "
                          f"{s['fcc_cpu_us_per_vehicle_step']:>15.0f} {bound:>13.1f} {done:>5}/{n:<2} "
                          f"{s['collisions']:>10}", flush=True)  # fmt: skip
        if not args.no_realtime:
            print(f"--realtime, {args.realtime_flight_s:g} s of flight (priority: the plant's SCHED_FIFO priority "
                  "obtained / the FCCs', '-' for normal)")  # fmt: skip
            print(f"{'N':>3} {'Hz':>4} {'priority':>8} {'missed deadlines':>16} {'late steps':>10} "
                  f"{'late answers':>12} {'complete':>8} {'collisions':>10} {'flight RTF':>10} {'load':>5}")
            for _ in range(args.realtime_repeats):
                for n in [int(x) for x in args.realtime_n.split(",") if x]:
                    for rate in rates:
                        for prio in priorities:
                            load = os.getloadavg()[0]
                            s = fly(n, False, args.realtime_flight_s + 6.0, work, rate, prio)
                            done = sum(v["mission_complete"] for v in s["vehicles"])
                            late_answers = sum(v.get("late_answers", 0) for v in s["vehicles"])
                            got = f"{s['realtime_priority'] or '-'}/{s['fcc_realtime_priority'] or '-'}"
                            print(f"{n:>3} {rate:>4g} {got:>8} {s['missed_deadlines']:>16} {s['late_steps']:>10} "
                                  f"{late_answers:>12} {done:>5}/{n:<2} {s['collisions']:>10} "
                                  f"{s['flight_real_time_factor']:>10} {load:>5.1f}", flush=True)  # fmt: skip
                            per_vehicle = {v["sysid"]: v["missed_deadlines"] for v in s["vehicles"]}
                            print(f"    missed deadlines per vehicle: {per_vehicle}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
