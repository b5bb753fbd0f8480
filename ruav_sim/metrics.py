"""One sweep row from one run: the same scoring for both lanes (the summary ruav-sim writes and the truth log).

* ``success``: every vehicle completed its mission (landed and disarmed after the last item) and the run had no
  collision;
* ``collisions``: contact events in the run (the plant's count: a vehicle pair counts once);
* ``min_clearance_m``: the smallest clearance of any vehicle (to an obstacle surface or another vehicle, radii
  subtracted), empty when no vehicle flew;
* ``path_ratio``: flown / planned horizontal length, mean over the vehicles;
* ``time_ratio``: airborne time / (planned length / speed), mean over the vehicles (take-off and landing included,
  so even a perfect run is above 1);
* ``smoothness``: **mean absolute yaw rate in deg/s** (the body yaw rate r of the truth, over every airborne sample
  of every vehicle): the lower, the smoother;
* ``loops``: full turns of heading beyond the plan's, summed over the vehicles: floor(|net heading change flown -
  net heading change planned| / 360), the plan's being the signed turns from the start heading along its legs;
* ``cycle_us_p99``: the 99th percentile of the avoider's wall time per call (in-process lane only);
* ``cpu_s``: the CPU seconds the run took in its worker (the whole run in-process; in --hil only the driver's share):
  it grows less than ``wall_s`` when other processes share the cores.
"""

from __future__ import annotations

import math

import numpy as np

from plant.scenario import Scenario

COLUMNS = ("case", "family", "avoider", "lane", "success", "collisions", "min_clearance_m", "path_ratio",
           "time_ratio", "smoothness", "loops", "cycle_us_p99", "sim_s", "wall_s", "cpu_s", "vehicles", "obstacles",
           "wind", "turbulence", "error", "scenario")  # fmt: skip


def _yaw_deg(truth: dict[str, np.ndarray], sel: np.ndarray) -> np.ndarray:
    w, x, y, z = (truth[k][sel] for k in ("qw", "qx", "qy", "qz"))
    return np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def planned_turn_deg(start_heading_deg: float, points_ne: list[tuple[float, float]]) -> float:
    """The net signed heading change of a plan: from the start heading onto each leg in turn (deg, right +)."""
    total, prev = 0.0, start_heading_deg
    for (n0, e0), (n1, e1) in zip(points_ne, points_ne[1:], strict=False):
        if math.hypot(n1 - n0, e1 - e0) < 1e-6:
            continue
        h = math.degrees(math.atan2(e1 - e0, n1 - n0))
        total += math.remainder(h - prev, 360.0)
        prev = h
    return total


def loops(truth: dict[str, np.ndarray], scenario: Scenario) -> int:
    out = 0
    for spec in scenario.vehicles:
        sel = truth["sysid"] == spec.sysid
        if np.count_nonzero(sel) < 2:
            continue
        yaw = np.unwrap(np.radians(_yaw_deg(truth, sel)))
        flown = math.degrees(yaw[-1] - yaw[0])
        pts = [spec.start_ne_m, *[w[:2] for w in spec.waypoints_ne_alt_m]]
        out += int(abs(flown - planned_turn_deg(spec.start_heading_deg, pts)) // 360.0)
    return out


def smoothness_deg_s(truth: dict[str, np.ndarray]) -> float:
    air = truth["on_ground"] == 0.0
    if not np.count_nonzero(air):
        return math.nan
    return float(np.degrees(np.mean(np.abs(truth["r_rad_s"][air]))))


def row(summary: dict, truth: dict[str, np.ndarray], scenario: Scenario, avoider_ns: np.ndarray | None) -> dict:
    """The row's measured columns (the caller adds case, family, avoider, lane, wall_s, error)."""
    vs = summary["vehicles"]
    speeds = {v.sysid: v.speed_m_s for v in scenario.vehicles}
    clear = [v["min_clearance_m"] for v in vs if v["min_clearance_m"] is not None]
    path = [v["path_length_m"] / v["planned_length_m"] for v in vs if v["planned_length_m"] > 0]
    timer = [v["flight_time_s"] / (v["planned_length_m"] / speeds[v["sysid"]]) for v in vs if v["planned_length_m"] > 0]
    ok = all(v["mission_complete"] for v in vs) and summary["collisions"] == 0
    cost = float(np.percentile(avoider_ns, 99)) / 1e3 if avoider_ns is not None and avoider_ns.size else math.nan
    return {
        "success": int(ok),
        "collisions": int(summary["collisions"]),
        "min_clearance_m": min(clear) if clear else math.nan,
        "path_ratio": float(np.mean(path)) if path else math.nan,
        "time_ratio": float(np.mean(timer)) if timer else math.nan,
        "smoothness": smoothness_deg_s(truth),
        "loops": loops(truth, scenario),
        "cycle_us_p99": cost,
        "sim_s": float(summary["sim_time_s"]),
        "vehicles": len(scenario.vehicles),
        "obstacles": len(scenario.obstacles),
    }
