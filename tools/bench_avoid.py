"""Avoidance bench: the per-cycle cost of ODA + OAA (``Avoider.update``) in CPython.

    python tools/bench_avoid.py [--cycles 20000] [--seed 1]

Per-cycle cost, for 10, 100 and 1,000 obstacles scattered around a vehicle flying north at 5 m/s (goal: <= 100 us
at 100): median and p99 in microseconds of
  * clear   - static obstacles, none in the detection box (the common cycle: detect finds nothing);
  * active  - static obstacles, one dead ahead in the box (detect, the side check against all the others, the
              avoidance waypoint and the forces);
  * movers  - the same with every obstacle moving (a box per obstacle in its relative frame, extrapolation);
and, for reference, ``detect`` alone on the active picture; then the same pictures through every OA_ALGO
(steering, apf, orca) and the cost of building ORCA's RVO2 simulator from a new picture.

main() runs the SECTIONS in order; a section is a function (args) -> None that prints its own table.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections.abc import Callable

import numpy as np

from fcc.avoidance import (
    KNOWN,
    TRAFFIC,
    AvoidanceParams,
    Avoider,
    ObstacleSet,
    OrcaAvoider,
    PotentialFieldAvoider,
    detect,
)

POSITION = (0.0, 0.0)
VELOCITY = (5.0, 0.0)  # north at 5 m/s
COUNTS = (10, 100, 1000)


def field(n: int, seed: int, ahead: bool, moving: bool) -> ObstacleSet:
    """n obstacles of 0.5-3 m radius in a 200 m square around the vehicle, outside its 25 m box; with ``ahead``
    the first one sits 15 m dead ahead."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(-100.0, 100.0, (n, 2))
    near_box = (c[:, 0] > -5.0) & (c[:, 0] < 40.0) & (np.abs(c[:, 1]) < 12.0)
    c[near_box, 1] += np.sign(c[near_box, 1] + 1e-9) * 15.0  # keep the box clear
    r = rng.uniform(0.5, 3.0, n)
    if ahead:
        c[0] = (15.0, 0.0)
    v = rng.uniform(-2.0, 2.0, (n, 2)) if moving else None
    if ahead and moving:
        v[0] = (0.0, 0.0)  # type: ignore[index]
    return ObstacleSet.build(c, r, v, TRAFFIC if moving else KNOWN, 0, None, 0)


def time_us(fn: Callable[[int], object], cycles: int) -> tuple[float, float]:
    """Median and p99 of one call, microseconds (the call gets the cycle's time in usec)."""
    for i in range(200):
        fn(i * 4000)
    samples = []
    gc.disable()
    try:
        for i in range(cycles):
            t0 = time.perf_counter_ns()
            fn(i * 4000)
            samples.append((time.perf_counter_ns() - t0) * 1e-3)
    finally:
        gc.enable()
    samples.sort()
    return statistics.median(samples), samples[min(len(samples) - 1, int(0.99 * len(samples)))]


def cost_section(args: argparse.Namespace) -> None:
    params = AvoidanceParams()
    print("Per-cycle cost of ODA + OAA (Avoider.update), microseconds; goal <= 100 us at 100 obstacles")
    print(f"{'obstacles':>9} | {'clear med':>9} {'p99':>7} | {'active med':>10} {'p99':>7} | "
          f"{'movers med':>10} {'p99':>7} | {'detect med':>10} {'p99':>7}")  # fmt: skip
    for n in COUNTS:
        row = []
        for ahead, moving in ((False, False), (True, False), (True, True)):
            obs = field(n, args.seed, ahead, moving)
            avoider = Avoider(params)
            if ahead:
                out = avoider.update(POSITION, VELOCITY, VELOCITY, obs, 0)
                assert out.active, "the obstacle ahead must be engaged"
            else:
                assert detect(POSITION, VELOCITY, obs, params) is None, "the box must be clear"

            def cycle(t_usec: int, avoider: Avoider = avoider, obs: ObstacleSet = obs) -> object:
                return avoider.update(POSITION, VELOCITY, VELOCITY, obs, t_usec)

            row.append(time_us(cycle, args.cycles))
        obs = field(n, args.seed, True, False)
        row.append(time_us(lambda t_usec, obs=obs: detect(POSITION, VELOCITY, obs, params, VELOCITY, -1, t_usec),
                           args.cycles))  # fmt: skip
        print(f"{n:>9} | " + " | ".join(f"{m:>9.1f} {p:>7.1f}" + (" " if i else "") for i, (m, p) in enumerate(row)))
    print()


def algorithms_section(args: argparse.Namespace) -> None:
    """Every OA_ALGO's update on the same pictures (one obstacle 15 m ahead among the others, unchanged between
    cycles), and ORCA's simulator built from a new picture of static circles (what a changed fence or scan costs)."""
    print("Per-cycle cost of each avoider's update (OA_ALGO), microseconds, median / p99")
    print(f"{'obstacles':>9} | {'static: steering':>16} {'apf':>13} {'orca':>13} | {'movers: steering':>16} "
          f"{'apf':>13} {'orca':>13} | {'orca build':>10}")  # fmt: skip
    goal = (80.0, 0.0)
    for n in (10, 100):
        cells = []
        for moving in (False, True):
            obs = field(n, args.seed, True, moving)
            for make in (lambda: Avoider(AvoidanceParams()), PotentialFieldAvoider, OrcaAvoider):
                avoider = make()

                def cycle(t_usec: int, avoider=avoider, obs: ObstacleSet = obs) -> object:  # noqa: ANN001
                    return avoider.update(POSITION, VELOCITY, VELOCITY, obs, t_usec, 5.0, goal)

                m, p99 = time_us(cycle, args.cycles // 4)
                cells.append(f"{m:>7.1f} / {p99:>5.0f}")
        obs = field(n, args.seed, True, False)
        build = time_us(lambda t, obs=obs: OrcaAvoider().update(POSITION, VELOCITY, VELOCITY, obs, t, 5.0, goal),
                        20)[0]  # fmt: skip
        print(f"{n:>9} | {cells[0]:>16} {cells[1]:>13} {cells[2]:>13} | {cells[3]:>16} {cells[4]:>13} {cells[5]:>13} "
              f"| {build:>10.0f}")  # fmt: skip
    print()


def scenario_section(args: argparse.Namespace) -> None:
    """Every shipped scenario through ruav-sim (processes over ptys, lockstep): the run's figures, one table."""
    import tempfile
    from pathlib import Path

    from ruav_sim.runner import SimOptions, run

    scenarios = sorted(Path(__file__).resolve().parent.parent.joinpath("scenarios").glob("*.toml"))
    print()
    print("Scenarios (ruav-sim, lockstep; clearance to obstacle surfaces and other vehicles, radii subtracted)")
    print(f"{'scenario':<16} {'veh':>3} {'complete':>8} {'coll':>4} {'min clear m':>11} {'path/plan':>9} "
          f"{'flight s':>8} | {'sim s':>6} {'wall s':>6} {'RTF':>5}")  # fmt: skip
    for path in scenarios:
        with tempfile.TemporaryDirectory() as out:
            summary = run(path, Path(out), SimOptions(quiet=True))
        for i, v in enumerate(summary["vehicles"]):
            clearance = "-" if v["min_clearance_m"] is None else f"{v['min_clearance_m']:.2f}"
            ratio = v["path_length_m"] / v["planned_length_m"] if v["planned_length_m"] else float("nan")
            run_cols = (f"{summary['sim_time_s']:6.0f} {summary['wall_time_s']:6.0f} {summary['real_time_factor']:5.2f}"
                        if i == 0 else "")  # fmt: skip
            print(f"{path.stem if i == 0 else '':<16} {v['sysid']:>3} {str(v['mission_complete']):>8} "
                  f"{v['collisions']:>4} {clearance:>11} {ratio:>9.3f} {v['flight_time_s']:>8.0f} | {run_cols}")


SECTIONS: list[Callable[[argparse.Namespace], None]] = [cost_section, algorithms_section, scenario_section]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=20000, help="timed calls per case")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    for section in SECTIONS:
        section(args)


if __name__ == "__main__":
    main()
