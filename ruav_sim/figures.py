"""The paper's figures from a run: trajectories with the obstacles to scale (its Fig. 7 and 9) and, per vehicle,
altitude, yaw rate, pitch and roll against time (its Fig. 8 and 10). Drawn from the plant's truth log.

    python -m ruav_sim.figures TRUTH.npz SCENARIO.toml OUT_DIR
"""

from __future__ import annotations

import sys
from pathlib import Path

try:
    import matplotlib
except ImportError as exc:  # the autopilot runs without it; the figures need the sim extra
    raise ImportError("the figures need matplotlib: pip install 'ruav-hil[sim]'") from exc

matplotlib.use("Agg")  # files only: no display on a CI machine
import matplotlib.colors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from plant.scenario import Scenario, load_scenario  # noqa: E402
from plant.truth_log import load_truth_log  # noqa: E402
from plant.world import World  # noqa: E402


def euler_deg(truth: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w, x, y, z = truth["qw"], truth["qx"], truth["qy"], truth["qz"]
    roll = np.degrees(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))
    pitch = np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1)))
    yaw = np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    return roll, pitch, yaw


LEGEND_MAX = 6  # more vehicles than this: no legend box over the plot, each track labelled at its start


def vehicle_colors(n: int) -> list[tuple[float, float, float, float]]:
    """One colour per vehicle from a colour map, all distinct however many (the default cycle repeats after ten)."""
    if n <= 10:
        return [matplotlib.colors.to_rgba(f"C{i}") for i in range(n)]
    cmap = matplotlib.colormaps["turbo"]
    return [cmap(0.05 + 0.9 * i / (n - 1)) for i in range(n)]


def trajectories(truth: dict[str, np.ndarray], scenario: Scenario, path: Path) -> None:
    """x east, y north, as the paper draws them; static obstacles as circles, movers as their path and final disc."""
    fig, ax = plt.subplots(figsize=(7, 7))
    world = World(scenario)
    t_end = float(truth["time_s"].max()) if truth["time_s"].size else 0.0
    for obs in scenario.static_obstacles:
        n, e = obs.center_ne_m
        style = {"color": "tab:gray" if obs.known else "tab:brown", "alpha": 0.5}
        ax.add_patch(plt.Circle((e, n), obs.radius_m, **style))
    for mover in scenario.moving_obstacles:
        p = np.array(mover.path_ne_m)
        ax.plot(p[:, 1], p[:, 0], ":", color="tab:purple", linewidth=1)
    movers = world.obstacles_at(t_end)
    for c, r, moving in zip(movers.centers_ne_m, movers.radii_m, movers.moving, strict=True):
        if moving:
            ax.add_patch(plt.Circle((c[1], c[0]), r, color="tab:purple", alpha=0.4))
    colors = vehicle_colors(len(scenario.vehicles))
    many = len(scenario.vehicles) > LEGEND_MAX
    for spec, color in zip(scenario.vehicles, colors, strict=True):
        sel = truth["sysid"] == spec.sysid
        ax.plot(truth["east_m"][sel], truth["north_m"][sel], label=f"RUAV{spec.sysid}", color=color, linewidth=1.2)
        wps = np.array([spec.start_ne_m, *[w[:2] for w in spec.waypoints_ne_alt_m]])
        ax.plot(wps[:, 1], wps[:, 0], "--", color=color, alpha=0.4, linewidth=1)
        ax.plot(*spec.start_ne_m[::-1], "o", color=color)
        if many:  # the label at the start point, pushed outward from the picture's centre
            ax.annotate(str(spec.sysid), (spec.start_ne_m[1], spec.start_ne_m[0]), textcoords="offset points",
                        xytext=_outward(spec.start_ne_m, scenario), color=color, fontsize=8, ha="center",
                        va="center", fontweight="bold")  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel("x = east (m)")
    ax.set_ylabel("y = north (m)")
    ax.set_title(f"{scenario.name}: trajectories (grey known, brown sensed-only, purple moving)")
    ax.grid(True, alpha=0.3)
    if not many:
        ax.legend(loc="best")
    ax.margins(0.06)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _outward(start_ne_m: tuple[float, float], scenario: Scenario) -> tuple[float, float]:
    """An offset (points, x east y north) of 9 pt from the start, away from the mean start point."""
    starts = np.array([v.start_ne_m for v in scenario.vehicles], dtype=float)
    d = np.asarray(start_ne_m, dtype=float) - starts.mean(axis=0)
    n = float(np.hypot(*d))
    return (0.0, 9.0) if n < 1e-6 else (9.0 * d[1] / n, 9.0 * d[0] / n)


def time_series(truth: dict[str, np.ndarray], scenario: Scenario, path: Path) -> None:
    roll, pitch, _ = euler_deg(truth)
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    colors = vehicle_colors(len(scenario.vehicles))
    for spec, color in zip(scenario.vehicles, colors, strict=True):
        sel = truth["sysid"] == spec.sysid
        t = truth["time_s"][sel]
        series = (-truth["down_m"][sel], np.degrees(truth["r_rad_s"][sel]), pitch[sel], roll[sel])
        for ax, y in zip(axes, series, strict=True):
            ax.plot(t, y, color=color, label=f"RUAV{spec.sysid}", linewidth=1)
    for ax, label in zip(axes, ("altitude (m)", "yaw rate (deg/s)", "pitch (deg)", "roll (deg)"), strict=True):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    if len(scenario.vehicles) > LEGEND_MAX:  # outside the axes, in columns, so it covers no curve
        fig.set_size_inches(10, 9)
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                       ncol=1 + (len(scenario.vehicles) - 1) // 24)  # fmt: skip
    else:
        axes[0].legend(loc="best")
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(f"{scenario.name}: altitude, yaw rate, pitch and roll")
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")  # the legend outside the axes stays in the file
    plt.close(fig)


def draw(truth_path: Path, scenario: Scenario, out: Path) -> list[Path]:
    truth = load_truth_log(truth_path)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "trajectories.png", out / "time_series.png"]
    trajectories(truth, scenario, paths[0])
    time_series(truth, scenario, paths[1])
    return paths


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 3:
        print(__doc__.strip().splitlines()[-1].strip(), file=sys.stderr)
        return 2
    for p in draw(Path(args[0]), load_scenario(args[1]), Path(args[2])):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())

