"""Antipodal swap bench: N point-mass RUAVs swap to the opposite points of a circle, each flying the FCC's leg
guidance with one avoider, seeing the others as ADS-B traffic (a 2 Hz picture, extrapolated by the avoider).

    python tools/bench_swap.py [--avoiders steering,paper,orca] [--swaps 8:40,16:60] [--speed 4] [--jitter-deg 0]

A fast kinematic check of dense encounters (seconds, where the in-process lane of ruav-sweep takes minutes per
case): per avoider and swap it prints vehicles home, minimum clearance (centre distance - 2 rotor radii), mean and
worst flown path / 2 R, loops (full turns of the velocity's heading) and the time the last one arrives. The point
mass is the one of tests/fcc/test_avoidance.py (speed limit, 3 m/s^2). It is not the helicopter: ruav-sweep
gives the figures that count; this one says quickly whether a change helps.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, replace

import numpy as np

from fcc.avoidance import TRAFFIC, ApfParams, AvoidanceParams, ObstacleSet, OrcaParams, make_avoider
from fcc.guidance import GuidanceParams, leg_guidance

DT_S = 0.02
ACCEL_M_S2 = 3.0
RADIUS_M = 0.775
PICTURE_EVERY = 25  # steps: ADS-B at 2 Hz


@dataclass(frozen=True, slots=True)
class SwapResult:
    home: int
    vehicles: int
    min_clearance_m: float
    path_ratio_mean: float
    path_ratio_worst: float
    loops: int
    last_home_s: float


def params_for(avoider: str, speed_m_s: float) -> object:
    if avoider == "orca":
        return OrcaParams(max_speed_m_s=speed_m_s)
    if avoider == "apf":
        return ApfParams(max_speed_m_s=speed_m_s)
    return replace(AvoidanceParams(max_speed_m_s=speed_m_s), paper=avoider == "paper")


def swap(n: int, radius_m: float, avoider: str, speed_m_s: float = 4.0, jitter_deg: float = 0.0, seed: int = 0,
         seconds: float = 240.0) -> SwapResult:  # fmt: skip
    rng = np.random.default_rng(seed)
    ang = 2 * np.pi * np.arange(n) / n + np.radians(rng.uniform(-jitter_deg, jitter_deg, n))
    start = np.column_stack((radius_m * np.cos(ang), radius_m * np.sin(ang)))
    end = -start
    avoiders = [make_avoider(params_for(avoider, speed_m_s)) for _ in range(n)]
    p, v = start.copy(), np.zeros((n, 2))
    yaw = [math.atan2(*(end[k] - start[k])[::-1]) for k in range(n)]
    path, turn, last_heading = np.zeros(n), np.zeros(n), np.array(yaw)
    home, home_s = np.zeros(n, bool), np.full(n, math.nan)
    clearance = math.inf
    picture = (p.copy(), v.copy(), 0)
    for i in range(int(seconds / DT_S)):
        us = i * 20_000
        if i % PICTURE_EVERY == 0:
            picture = (p.copy(), v.copy(), us)
        pp, vv, t0 = picture
        for k in np.flatnonzero(~home):
            others = [j for j in range(n) if j != k]
            obs = ObstacleSet.build(pp[others], np.full(n - 1, RADIUS_M), vv[others], TRAFFIC, t0, others, t0)
            g = leg_guidance(tuple(start[k]), tuple(end[k]), tuple(p[k]), tuple(v[k]), yaw[k], speed_m_s, speed_m_s,
                             GuidanceParams())  # fmt: skip
            yaw[k] = g.yaw_rad
            cmd = avoiders[k].update(tuple(p[k]), tuple(v[k]), g.velocity_ne_m_s, obs, us, max_speed_m_s=speed_m_s,
                                     goal_ne_m=tuple(end[k])).velocity_ne_m_s  # fmt: skip
            dv = np.subtract(cmd, v[k])
            v[k] += dv * min(1.0, ACCEL_M_S2 * DT_S / max(float(np.hypot(*dv)), 1e-12))
            s = float(np.hypot(*v[k]))
            if s > speed_m_s:
                v[k] *= speed_m_s / s
        v[home] = 0.0
        step = v * DT_S
        p += step
        path += np.hypot(step[:, 0], step[:, 1])
        heading = np.arctan2(v[:, 1], v[:, 0])
        flying = (np.hypot(v[:, 0], v[:, 1]) > 0.5) & ~home
        turn += np.where(flying, (heading - last_heading + np.pi) % (2 * np.pi) - np.pi, 0.0)
        last_heading = np.where(flying, heading, last_heading)
        air = np.flatnonzero(~home)
        if air.size > 1:
            q = p[air]
            d = np.hypot(q[:, None, 0] - q[None, :, 0], q[:, None, 1] - q[None, :, 1]) + np.eye(air.size) * 1e9
            clearance = min(clearance, float(d.min()) - 2 * RADIUS_M)
        arrived = (np.hypot(*(p - end).T) < 1.0) & (np.hypot(*v.T) < 0.3) & ~home
        home_s[arrived] = i * DT_S
        home |= arrived
        if home.all():
            break
    ratio = path / (2 * radius_m)
    loops = int(np.floor(np.abs(turn) / (2 * np.pi)).sum())
    last = float(np.nanmax(home_s)) if home.any() else math.nan
    return SwapResult(int(home.sum()), n, clearance, float(ratio.mean()), float(ratio.max()), loops, last)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--avoiders", default="steering,paper,orca")
    ap.add_argument("--swaps", default="8:40,16:60", help="vehicles:radius_m, comma-separated")
    ap.add_argument("--speed", type=float, default=4.0)
    ap.add_argument("--jitter-deg", type=float, default=0.0, help="random offset of each start on the circle")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    print("| avoider | swap | home | min clearance (m) | path/plan mean | worst | loops | last home (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for spec in a.swaps.split(","):
        n, radius = spec.split(":")
        for name in a.avoiders.split(","):
            r = swap(int(n), float(radius), name, a.speed, a.jitter_deg, a.seed)
            print(f"| {name} | {n} on {radius} m | {r.home}/{r.vehicles} | {r.min_clearance_m:.2f} | "
                  f"{r.path_ratio_mean:.2f} | {r.path_ratio_worst:.2f} | {r.loops} | {r.last_home_s:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
