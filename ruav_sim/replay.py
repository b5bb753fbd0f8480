"""``ruav-replay OUT_DIR``: a finished run played again, into FlightGear or as a top-down video.

    ruav-replay out/paper_case3 --flightgear 127.0.0.1:5500 [--speed 4]
    ruav-replay out/paper_case3 --flightgear-multiplayer 127.0.0.1:5000
    ruav-replay out/paper_case3 --video case3.gif [--speed 4] [--fps 10]

It reads the plant's truth log in OUT_DIR (``truth.npz`` or ``truth.csv``) and the scenario ruav-sim copied there
(``scenario.toml``, or ``--scenario``; without either, the default home and no obstacles). Into FlightGear it
plays the log at K times real time (``--speed K``) through the same sender as ruav-plant's live output, with a
progress line. The video shows, over time: each vehicle with its heading and its trail, the static obstacles
(grey known, brown sensed-only), the moving ones where they are, and detection boxes: each vehicle's range scan is
recomputed (noise-free) from the logged positions, and every obstacle or vehicle that the scan hits gets a dashed
box in the colour of the vehicle that sees it, with the scan's hit points as dots. docs/flightgear.md has more.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hil_bridge.geo import LocalFrame
from plant.dynamics import X_CELL_60
from plant.dynamics.heli import yaw_rad
from plant.dynamics.state import RotorControls, RotorcraftState
from plant.flightgear.cli import add_flightgear_arguments, flightgear_config
from plant.flightgear.sender import FlightGearConfig, FlightGearSender
from plant.scenario import MovingObstacle, Scenario, ScenarioError, default_scenario, load_scenario
from plant.simulation import TruthSample
from plant.truth_log import COLUMNS, load_truth_log
from plant.world import World

PROG = "ruav-replay"
TRUTH_NAMES = ("truth.npz", "truth.csv")
PROGRESS_EVERY_S = 0.5
TRAIL_S = 20.0  # how much of each vehicle's past path the video draws


class ReplayError(RuntimeError):
    """A run that cannot be replayed; the message is one line."""


@dataclass(frozen=True, slots=True)
class Recording:
    """A truth log regrouped by instant: `snapshots[k]` is every vehicle at `times_s[k]`."""

    times_s: np.ndarray
    snapshots: tuple[tuple[TruthSample, ...], ...]
    sysids: tuple[int, ...]
    scenario: Scenario
    scenario_known: bool  # False: no scenario file, the default home and no obstacles
    name: str  # the run's scenario name (summary.json's), else its folder's

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1] - self.times_s[0]) if len(self.times_s) else 0.0

    def index_at(self, t_s: float) -> int:
        """The last snapshot at or before t_s (the first before the log starts)."""
        return max(0, int(np.searchsorted(self.times_s, t_s, side="right")) - 1)


def find_truth_log(out_dir: Path) -> Path:
    if not out_dir.is_dir():
        raise ReplayError(f"{out_dir}: no such directory")
    for name in TRUTH_NAMES:
        if (out_dir / name).is_file():
            return out_dir / name
    raise ReplayError(f"{out_dir}: no truth log ({' or '.join(TRUTH_NAMES)}) to replay")


def load_recording(out_dir: Path, scenario_path: Path | None = None) -> Recording:
    path = find_truth_log(out_dir)
    try:
        truth = load_truth_log(path)
    except (OSError, ValueError, KeyError) as exc:
        raise ReplayError(f"{path}: cannot read the truth log: {exc}") from None
    except IndexError:
        raise ReplayError(f"{path}: cannot read the truth log: fewer than its {len(COLUMNS)} columns") from None
    if not truth["time_s"].size:
        raise ReplayError(f"{path}: the truth log is empty")
    sysids = tuple(int(s) for s in np.unique(truth["sysid"]))
    scenario_path = scenario_path or (out_dir / "scenario.toml")
    known = scenario_path.is_file()
    try:
        scenario = load_scenario(scenario_path) if known else default_scenario(len(sysids))
    except ScenarioError as exc:
        raise ReplayError(str(exc)) from None
    order = np.argsort(truth["time_s"], kind="stable")
    cols = {k: v[order] for k, v in truth.items()}
    times, starts = np.unique(cols["time_s"], return_index=True)
    bounds = [*starts.tolist(), len(order)]
    snapshots = tuple(tuple(_sample(cols, r) for r in range(bounds[k], bounds[k + 1])) for k in range(len(times)))
    return Recording(times, snapshots, sysids, scenario, known, _run_name(out_dir))


def _run_name(out_dir: Path) -> str:
    try:
        return str(json.loads((out_dir / "summary.json").read_text())["scenario"])
    except (OSError, ValueError, KeyError, TypeError):
        return out_dir.resolve().name


def _sample(cols: dict[str, np.ndarray], row: int) -> TruthSample:
    def c(name: str) -> float:
        return float(cols[name][row])

    state = RotorcraftState(
        position_ned_m=(c("north_m"), c("east_m"), c("down_m")),
        velocity_ned_m_s=(c("vn_m_s"), c("ve_m_s"), c("vd_m_s")),
        attitude_q=(c("qw"), c("qx"), c("qy"), c("qz")),
        body_rates_frd_rad_s=(c("p_rad_s"), c("q_rad_s"), c("r_rad_s")),
        on_ground=bool(c("on_ground")),
    )
    controls = RotorControls(c("lateral_cyclic"), c("longitudinal_cyclic"), c("tail_pitch"), c("collective"))
    return TruthSample(round(c("time_s") * 1e6), int(c("sysid")), state, controls, bool(c("armed")))


# --- into FlightGear -------------------------------------------------------------------------------------------


def play(rec: Recording, config: FlightGearConfig, speed: float, *, progress: bool = True) -> int:
    """Play the recording into FlightGear at `speed` times real time; the number of packets sent."""
    sender = FlightGearSender(config, LocalFrame(rec.scenario.home), rec.sysids, prog=PROG)
    t0 = float(rec.times_s[0])
    wall0 = time.monotonic()
    offered = -1
    done_s = 0.0
    next_progress = 0.0
    poll_s = min(0.01, 0.25 / config.rate_hz)
    try:
        while True:
            t = t0 + speed * (time.monotonic() - wall0)
            done_s = min(t, float(rec.times_s[-1])) - t0
            k = rec.index_at(t)
            if sender.wants_snapshot and k != offered:
                sender.offer(rec.snapshots[k])
                offered = k
            if progress and time.monotonic() >= next_progress:
                next_progress = time.monotonic() + PROGRESS_EVERY_S
                _progress(done_s, rec.duration_s, speed, sender.packets_sent)
            if offered == len(rec.snapshots) - 1 and sender.wants_snapshot:
                break  # the last state has been sent
            if not sender.alive:
                break  # no destination could be opened (it said why)
            time.sleep(poll_s)
    finally:
        sender.close()
        if progress:
            _progress(done_s, rec.duration_s, speed, sender.packets_sent)
            print(flush=True)
    return sender.packets_sent


def _progress(done_s: float, total_s: float, speed: float, packets: int) -> None:
    share = 100.0 * done_s / total_s if total_s > 0 else 100.0
    print(f"\r  {PROG}: t={done_s:7.1f} / {total_s:.1f} s ({share:5.1f} %) at x{speed:g}, {packets} packets",
          end="", flush=True)  # fmt: skip


# --- the top-down video ----------------------------------------------------------------------------------------


def detections(rec: Recording, k: int, world: World) -> list[tuple[np.ndarray, list[tuple[float, float, float]]]]:
    """Per vehicle of snapshot k: its range scan's hit points (N, 2 north/east) and the (north, east, radius) of
    each obstacle or other vehicle they land on.

    The scan is the plant's own (World.range_scan), recomputed without noise from the logged positions.
    """
    snap = rec.snapshots[k]
    t_s = snap[0].time_usec * 1e-6
    pos = np.array([s.state.position_ned_m for s in snap])
    obs = world.obstacles_at(t_s)
    radius = X_CELL_60.main_rotor_radius_m
    centers = np.concatenate((obs.centers_ne_m, pos[:, :2]))
    radii = np.concatenate((obs.radii_m, np.full(len(snap), radius)))
    out = []
    for i, s in enumerate(snap):
        yaw = yaw_rad(s.state.attitude_q)
        scan = world.range_scan(s.time_usec, t_s, i, pos, yaw, radius)
        d = np.array(scan.distances_m)
        bearings = yaw + np.radians(np.arange(len(d)) * scan.increment_deg)
        hit = np.isfinite(d)
        points = pos[i, :2] + d[hit, None] * np.column_stack((np.cos(bearings[hit]), np.sin(bearings[hit])))
        seen: list[tuple[float, float, float]] = []
        if len(points):
            gap = np.abs(np.linalg.norm(points[:, None, :] - centers[None, :, :], axis=2) - radii[None, :])
            gap[:, len(obs) + i] = np.inf  # not itself
            for j in np.unique(gap.argmin(axis=1)[gap.min(axis=1) < 0.05]):
                seen.append((float(centers[j, 0]), float(centers[j, 1]), float(radii[j])))
        out.append((points, seen))
    return out


def _extent(rec: Recording, margin_m: float = 5.0) -> tuple[float, float, float, float]:
    """(east_min, east_max, north_min, north_max) holding every vehicle, obstacle and mover path."""
    ne = [np.array([s.state.position_ned_m[:2] for snap in rec.snapshots for s in snap])]
    for obs in rec.scenario.static_obstacles:
        c = np.array(obs.center_ne_m)
        ne.append(np.array([c - obs.radius_m, c + obs.radius_m]))
    for mover in rec.scenario.moving_obstacles:
        ne.append(np.array(mover.path_ne_m) + mover.radius_m)
        ne.append(np.array(mover.path_ne_m) - mover.radius_m)
    every = np.concatenate(ne)
    lo, hi = every.min(axis=0) - margin_m, every.max(axis=0) + margin_m
    return float(lo[1]), float(hi[1]), float(lo[0]), float(hi[0])


def render_video(rec: Recording, path: Path, speed: float = 1.0, fps: float = 10.0, *, progress: bool = True) -> int:
    """Write the top-down animation to `path` (.gif with Pillow, .mp4 with ffmpeg); the number of frames."""
    try:
        import matplotlib
    except ImportError:
        raise ReplayError("a video needs matplotlib: pip install 'ruav-hil[sim]'") from None

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from matplotlib.patches import Circle, Rectangle

    suffix = path.suffix.lower()
    if suffix == ".gif":
        writer = animation.PillowWriter(fps=fps)
    elif suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise ReplayError(f"{path}: an .mp4 needs ffmpeg, which is not installed here; ask for a .gif instead")
        writer = animation.FFMpegWriter(fps=fps)
    else:
        raise ReplayError(f"{path}: the video must end in .mp4 or .gif")
    frame_times = np.arange(float(rec.times_s[0]), float(rec.times_s[-1]) + 1e-9, speed / fps)
    world = World(rec.scenario)
    scenario = rec.scenario
    east_min, east_max, north_min, north_max = _extent(rec)
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    ax.set_xlim(east_min, east_max)
    ax.set_ylim(north_min, north_max)
    ax.set_aspect("equal")
    ax.set_xlabel("x = east (m)")
    ax.set_ylabel("y = north (m)")
    ax.grid(True, alpha=0.3)
    for obs in scenario.static_obstacles:
        ax.add_patch(Circle((obs.center_ne_m[1], obs.center_ne_m[0]), obs.radius_m, alpha=0.5,
                            color="tab:gray" if obs.known else "tab:brown"))  # fmt: skip
    moving_idx = [j for j, o in enumerate(scenario.obstacles) if isinstance(o, MovingObstacle)]
    movers = [ax.add_patch(Circle((0.0, 0.0), scenario.obstacles[j].radius_m, color="tab:purple", alpha=0.4))
              for j in moving_idx]  # fmt: skip
    colors = [f"C{i}" for i in range(len(rec.sysids))]
    trails = [ax.plot([], [], "-", color=c, linewidth=1)[0] for c in colors]
    bodies = [ax.plot([], [], "o", color=c, label=f"RUAV{s}")[0] for c, s in zip(colors, rec.sysids, strict=True)]
    noses = [ax.plot([], [], "-", color=c, linewidth=2)[0] for c in colors]
    hits = [ax.plot([], [], ".", color=c, markersize=3)[0] for c in colors]
    boxes: list[Rectangle] = []
    title = ax.set_title("")
    ax.legend(loc="upper right", fontsize=8)
    index_of = {s: i for i, s in enumerate(rec.sysids)}
    tracks = {v: np.array([(x.time_usec * 1e-6, *x.state.position_ned_m[:2])
                           for snap in rec.snapshots for x in snap if x.sysid == v]) for v in rec.sysids}  # fmt: skip

    def draw(n: int) -> None:
        t = float(frame_times[n])
        k = rec.index_at(t)
        snap = rec.snapshots[k]
        obs = world.obstacles_at(t)
        for patch, j in zip(movers, moving_idx, strict=True):
            patch.center = (obs.centers_ne_m[j, 1], obs.centers_ne_m[j, 0])
        for s in snap:
            i = index_of[s.sysid]
            north, east, _ = s.state.position_ned_m
            yaw = yaw_rad(s.state.attitude_q)
            track = tracks[s.sysid]
            keep = (track[:, 0] >= t - TRAIL_S) & (track[:, 0] <= t)
            trails[i].set_data(track[keep, 2], track[keep, 1])
            bodies[i].set_data([east], [north])
            noses[i].set_data([east, east + 2.0 * math.sin(yaw)], [north, north + 2.0 * math.cos(yaw)])
        for box in boxes:
            box.remove()
        boxes.clear()
        for s, (points, seen) in zip(snap, detections(rec, k, world), strict=True):
            vi = index_of[s.sysid]
            hits[vi].set_data(points[:, 1], points[:, 0])
            pad = 0.4 + 0.25 * vi
            for north, east, r in seen:
                boxes.append(ax.add_patch(Rectangle((east - r - pad, north - r - pad), 2 * (r + pad), 2 * (r + pad),
                                                    fill=False, linestyle="--", edgecolor=colors[vi])))  # fmt: skip
        title.set_text(f"{rec.name}: t = {t - float(rec.times_s[0]):6.1f} s (x{speed:g})")
        if progress:
            print(f"\r  {PROG}: frame {n + 1}/{len(frame_times)}", end="", flush=True)

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with writer.saving(fig, str(path), dpi=100):  # one draw per frame (FuncAnimation.save draws twice)
            for n in range(len(frame_times)):
                draw(n)
                writer.grab_frame()
    except OSError as exc:
        raise ReplayError(f"{path}: cannot write the video ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
        if progress:
            print(flush=True)
    return len(frame_times)


# --- the command line ------------------------------------------------------------------------------------------


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number") from None
    if not (value > 0.0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r}: the speed must be > 0")
    return value


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0].strip("`"))
    p.add_argument("out_dir", type=Path, help="a finished run's output folder (ruav-sim's OUT)")
    p.add_argument("--speed", type=_speed, default=1.0, help="times real time (default 1)")
    p.add_argument("--scenario", type=Path, help="the run's scenario (default OUT_DIR/scenario.toml)")
    p.add_argument("--video", type=Path, metavar="FILE", help="render the top-down animation: FILE.mp4 or FILE.gif")
    p.add_argument("--fps", type=_speed, default=10.0, help="video frames per second (default 10)")
    add_flightgear_arguments(p)
    args = p.parse_args(argv)
    config = flightgear_config(args)
    if config is None and args.video is None:
        p.error("nothing to do: give --flightgear HOST:PORT, --flightgear-multiplayer HOST:PORT or --video FILE")
    try:
        rec = load_recording(args.out_dir, args.scenario)
        if not rec.scenario_known:
            print(f"{PROG}: {args.out_dir}: no scenario.toml: the default home, no obstacles", file=sys.stderr)
        print(f"{PROG}: {find_truth_log(args.out_dir)}: {len(rec.sysids)} vehicle(s), {rec.duration_s:.1f} s",
              flush=True)  # fmt: skip
        if args.video is not None:
            frames = render_video(rec, args.video, args.speed, args.fps)
            print(f"{PROG}: {args.video}: {frames} frames", flush=True)
        if config is not None and play(rec, config, args.speed) == 0:
            return 1  # nothing could be sent (the warning said why)
    except ReplayError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\n{PROG}: stopped", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
