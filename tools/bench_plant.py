"""Plant bench: CPU cost of one step of the custom helicopter model (goal < 100 us per vehicle step).

    python tools/bench_plant.py [--steps 5000] [--seconds 2] [--reference]

--reference times the pure-Python model the numba kernels were written from (plant/dynamics/heli_reference.py)
in place of the compiled one, for a before/after pair from one tree.

(a) one vehicle, from hover trim with small control wiggles: per-step cost (time.perf_counter around each
    `step` of 4 ms), median and p99, and the cost of `specific_force_frd_m_s2` (the sensor model calls it per step);
(b) N = 1, 4, 16 vehicles stepped in a plain loop: vehicle steps per second and world steps per second, and the
    real-time factor that leaves at 250 Hz.
(c) wind (issue 14): the steps of (a) calm and in 5 m/s with light Dryden turbulence in one run, the cost of
    WindField.advance alone; JSBSim calm and with its own Milspec turbulence.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

try:
    import plant  # noqa: F401
except ModuleNotFoundError:  # run from a clone without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from plant.dynamics import RotorControls, RotorcraftState, SmallHelicopter  # noqa: E402
from plant.dynamics.trim import hover_trim  # noqa: E402

DT_S = 0.004


def wiggle(trim: RotorControls, k: int) -> RotorControls:
    """Small, different-frequency inputs on every channel so the inflow iteration and flapping do real work."""
    t = k * DT_S
    return RotorControls(
        trim.lateral_cyclic + 0.02 * math.sin(2.1 * t),
        trim.longitudinal_cyclic + 0.02 * math.sin(1.7 * t + 1.0),
        trim.tail_pitch + 0.03 * math.sin(2.9 * t + 2.0),
        trim.collective + 0.03 * math.sin(1.3 * t + 3.0),
    )


def percentile(sorted_values: list[float], fraction: float) -> float:
    return sorted_values[min(len(sorted_values) - 1, int(fraction * len(sorted_values)))]


def bench_single(model: SmallHelicopter, trim: RotorControls, start: RotorcraftState, steps: int) -> None:
    clock = time.perf_counter
    costs, sensor_costs = [], []
    state = start
    cpu0 = time.process_time()
    for k in range(steps):
        if k % 500 == 0:
            state = start  # open loop drifts; keep it in flight so every step is a flying step
        controls = wiggle(trim, k)
        t0 = clock()
        state = model.step(state, controls, DT_S)
        t1 = clock()
        model.specific_force_frd_m_s2(state, controls)
        t2 = clock()
        costs.append((t1 - t0) * 1e6)
        sensor_costs.append((t2 - t1) * 1e6)
    cpu_us = (time.process_time() - cpu0) * 1e6 / steps
    costs.sort()
    sensor_costs.sort()
    print(f"(a) one vehicle, {steps} steps of {DT_S * 1e3:.0f} ms from hover trim with control wiggles")
    print(f"    step:           median {statistics.median(costs):6.1f} us   p99 {percentile(costs, 0.99):6.1f} us")
    print(
        f"    specific force: median {statistics.median(sensor_costs):6.1f} us   "
        f"p99 {percentile(sensor_costs, 0.99):6.1f} us"
    )
    print(f"    CPU (process_time) per loop iteration incl. both: {cpu_us:.1f} us")


def bench_fleet(model: SmallHelicopter, trim: RotorControls, start: RotorcraftState, seconds: float) -> None:
    print(f"(b) N vehicles stepped in a loop for ~{seconds:g} s each")
    for n in (1, 4, 16):
        fleet = [replace(start, position_ned_m=(5.0 * i, 0.0, -10.0)) for i in range(n)]
        world_steps = 0
        t_end = time.perf_counter() + seconds
        t0 = time.perf_counter()
        cpu0 = time.process_time()
        while time.perf_counter() < t_end:
            for _ in range(50):
                controls = wiggle(trim, world_steps)
                fleet = [model.step(s, controls, DT_S) for s in fleet]
                world_steps += 1
            if world_steps % 500 == 0:
                fleet = [replace(start, position_ned_m=(5.0 * i, 0.0, -10.0)) for i in range(n)]
        wall = time.perf_counter() - t0
        cpu = time.process_time() - cpu0
        vps = n * world_steps / wall
        wps = world_steps / wall
        print(
            f"    N={n:2d}: {vps:8.0f} vehicle steps/s  {wps:7.0f} world steps/s  "
            f"{cpu / (n * world_steps) * 1e6:5.1f} us CPU/vehicle step  {wps * DT_S:5.1f}x real time at 250 Hz"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--reference", action="store_true", help="the pure-Python reference model, not the kernels")
    args = parser.parse_args()
    if args.reference:
        from plant.dynamics.heli_reference import ReferenceHelicopter

        model: SmallHelicopter = ReferenceHelicopter()  # type: ignore[assignment]
    else:
        model = SmallHelicopter()
    kind = "pure-Python reference" if args.reference else "numba kernels"
    print(f"Python {sys.version.split()[0]}, custom model (RK4, one 4 ms sub-step), {kind}")
    trim, start = hover_trim()
    for k in range(200):  # warm up
        model.step(start, wiggle(trim, k), DT_S)
    bench_single(model, trim, start, args.steps)
    bench_fleet(model, trim, start, args.seconds)
    print("JSBSim backend (rigid body and skids in JSBSim at 2 ms, rotor loads from the same equations)")
    from plant.dynamics.jsbsim_model import JSBSimHelicopter

    bench_single(JSBSimHelicopter(), trim, start, max(1, args.steps // 5))  # type: ignore[arg-type]
    bench_wind(model, trim, start, args.steps)


def bench_wind(model: SmallHelicopter, trim: RotorControls, start: RotorcraftState, steps: int) -> None:
    """(c) the step cost with turbulence on: the same wiggled steps as (a), calm and in 5 m/s with light
    turbulence (the wind field advanced every step), in one run."""
    from dataclasses import replace as dc_replace

    import numpy as np

    from plant.dynamics.jsbsim_model import JSBSimHelicopter
    from plant.wind import WindConfig, WindField

    clock = time.perf_counter
    field = WindField(WindConfig(5.0, 270.0, "light"), np.random.default_rng(0))
    calm_costs, field_costs, step_costs = [], [], []
    calm = windy = start
    for k in range(steps):
        if k % 500 == 0:
            calm = windy = start
        controls = wiggle(trim, k)
        t0 = clock()
        calm = model.step(calm, controls, DT_S)
        t1 = clock()
        wind = field.advance(DT_S, -windy.position_ned_m[2], windy.velocity_ned_m_s)
        t2 = clock()
        windy = model.step(windy, controls, DT_S, wind)
        t3 = clock()
        calm_costs.append((t1 - t0) * 1e6)
        field_costs.append((t2 - t1) * 1e6)
        step_costs.append((t3 - t2) * 1e6)
    print(f"(c) wind: {steps} steps as (a), calm against 5 m/s from 270 with light Dryden turbulence")
    for name, costs in (("calm step", calm_costs), ("WindField.advance", field_costs), ("step in wind", step_costs)):
        costs.sort()
        print(f"    {name:18s} median {statistics.median(costs):6.1f} us   p99 {percentile(costs, 0.99):6.1f} us")
    jsb = (("JSBSim calm", JSBSimHelicopter()), ("JSBSim Milspec light", JSBSimHelicopter(turbulence="light")))
    for name, m in jsb:
        s, t0 = dc_replace(start), clock()
        for k in range(steps // 5):
            s = m.step(s, wiggle(trim, k), DT_S, (0.0, 5.0, 0.0))
        print(f"    {name:20s} {(clock() - t0) * 1e6 / (steps // 5):6.1f} us per step (mean of {steps // 5})")


if __name__ == "__main__":
    main()
