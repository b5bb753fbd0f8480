"""ruav-replay: a truth log played into FlightGear (decoded by flightgear-python, matched against the log's rows)
and drawn as a top-down video with detection boxes; a folder without a truth log is a one-line error."""

from __future__ import annotations

import math
import sys
import threading

import numpy as np
import pytest
from flightgear_python.fdm_v24 import fdm_struct
from scipy.spatial.transform import Rotation

from hil_bridge.geo import LocalFrame
from plant.dynamics.state import RotorControls, RotorcraftState
from plant.dynamics.trim import quat_from_euler
from plant.flightgear.sender import Endpoint, FlightGearConfig
from plant.scenario import load_scenario
from plant.simulation import TruthSample
from plant.truth_log import TruthLog
from ruav_sim import replay

SCENARIO = """
[home]
lat_deg = 47.397742
lon_deg = 8.545594
alt_m = 488.0

[[vehicle]]
sysid = 1
start_ne_m = [0.0, -20.0]
speed_m_s = 5.0
waypoints_ne_alt_m = [[0.0, 20.0, 10.0]]

[[vehicle]]
sysid = 2
start_ne_m = [30.0, 0.0]
speed_m_s = 5.0
waypoints_ne_alt_m = [[30.0, 0.0, 10.0]]

[[obstacle]]
center_ne_m = [8.0, 0.0]
radius_m = 2.0

[[obstacle]]
path_ne_m = [[-30.0, -30.0], [-30.0, 30.0]]
speed_m_s = 2.0
radius_m = 1.5
"""
DURATION_S = 4.0
RATE_HZ = 50.0


def _truth(t_s: float) -> list[TruthSample]:
    """Vehicle 1 flies east along north = 0 at 5 m/s, 10 m up, turning and banking; vehicle 2 hovers."""
    t_us = round(t_s * 1e6)
    yaw = 1.2 + 0.3 * t_s
    s1 = RotorcraftState(position_ned_m=(0.0, -10.0 + 5.0 * t_s, -10.0), velocity_ned_m_s=(0.0, 5.0, 0.0),
                         attitude_q=quat_from_euler(0.1 * math.sin(t_s), -0.05, yaw),
                         body_rates_frd_rad_s=(0.0, 0.0, 0.3), on_ground=False)  # fmt: skip
    s2 = RotorcraftState(position_ned_m=(30.0, 0.0, -10.0), attitude_q=quat_from_euler(0.0, 0.0, math.pi),
                         on_ground=False)  # fmt: skip
    return [TruthSample(t_us, 1, s1, RotorControls(), True), TruthSample(t_us, 2, s2, RotorControls(), True)]


@pytest.fixture
def run_dir(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "scenario.toml").write_text(SCENARIO)
    log = TruthLog(out / "truth.npz", RATE_HZ)
    for k in range(int(DURATION_S * RATE_HZ) + 1):
        log.record(_truth(k / RATE_HZ))
    log.close()
    return out


def test_replay_into_flightgear_matches_the_truth_log_row_by_row(run_dir, listeners):
    fg = listeners(2)
    rec = replay.load_recording(run_dir)
    assert rec.sysids == (1, 2) and rec.scenario_known and len(rec.snapshots) == DURATION_S * RATE_HZ + 1
    packets: list[list[bytes]] = [[], []]
    done = threading.Event()

    def collect() -> None:
        while not done.is_set():
            for i in range(2):
                packets[i] += fg.receive(i)
            done.wait(0.005)

    reader = threading.Thread(target=collect)
    reader.start()
    try:
        sent = replay.play(rec, FlightGearConfig(native=Endpoint("127.0.0.1", fg.base), rate_hz=50.0), speed=8.0,
                           progress=False)  # fmt: skip
    finally:
        done.set()
        reader.join()
        for i in range(2):
            packets[i] += fg.receive(i)
    assert sent == len(packets[0]) + len(packets[1])
    frame = LocalFrame(load_scenario(run_dir / "scenario.toml").home)
    truth = replay.load_truth_log(run_dir / "truth.npz")
    for i, sysid in enumerate((1, 2)):
        rows = np.flatnonzero(truth["sysid"] == sysid)
        geo = [frame.to_geodetic(truth["north_m"][r], truth["east_m"][r], truth["down_m"][r]) for r in rows]
        lons = np.radians([g.lon_deg for g in geo])
        matched = []
        for p in packets[i]:
            f = fdm_struct.parse(p)
            # the instant: the log row this packet carries (longitudes are doubles, and unique for vehicle 1)
            hits = np.flatnonzero(lons == f.lon_rad)
            assert hits.size, "every packet carries one of the log's rows"
            k = int(hits[-1] if sysid == 2 else hits[0])
            r = rows[k]
            assert f.lat_rad == pytest.approx(math.radians(geo[k].lat_deg), abs=1e-12)
            assert f.alt_m == pytest.approx(geo[k].alt_msl_m, abs=1e-9)
            q = [truth["qx"][r], truth["qy"][r], truth["qz"][r], truth["qw"][r]]
            yaw, pitch, roll = Rotation.from_quat(q).as_euler("ZYX")
            assert (f.phi_rad, f.theta_rad, f.psi_rad) == pytest.approx((roll, pitch, yaw), abs=1e-6)
            matched.append(truth["time_s"][r])
        if sysid == 1:
            assert matched == sorted(matched), "played forward in time"
            assert matched[-1] == pytest.approx(DURATION_S), "the last state is sent"
            assert len(set(matched)) >= 2


def test_replay_of_a_folder_without_a_truth_log_is_a_one_line_error(tmp_path, capsys):
    assert replay.main([str(tmp_path), "--flightgear", "127.0.0.1:5500"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no truth log" in err and str(tmp_path) in err
    assert replay.main([str(tmp_path / "absent"), "--video", str(tmp_path / "v.gif")]) == 2
    assert "no such directory" in capsys.readouterr().err


def test_replay_needs_something_to_do(run_dir):
    with pytest.raises(SystemExit) as stop:
        replay.main([str(run_dir)])
    assert stop.value.code == 2


def test_detections_box_what_the_range_scan_hits(run_dir):
    rec = replay.load_recording(run_dir)
    world = replay.World(rec.scenario)
    k = rec.index_at(2.0)  # vehicle 1 at (0, 0): the obstacle at (8, 0) r 2 is 6 m north; vehicle 2 30 m north
    (points1, seen1), (points2, seen2) = replay.detections(rec, k, world)
    assert (8.0, 0.0, 2.0) in seen1
    # each hit point lies on the surface of something it boxes
    for n, e in points1:
        assert min(abs(math.hypot(n - cn, e - ce) - r) for cn, ce, r in seen1) < 1e-6
    assert seen2 and all(math.hypot(cn - 30.0, ce) > 5.0 for cn, ce, _ in seen2)  # not itself


def test_video_gif(run_dir, tmp_path):
    path = tmp_path / "replay.gif"
    rec = replay.load_recording(run_dir)
    frames = replay.render_video(rec, path, speed=4.0, fps=2.0, progress=False)
    assert frames == 3  # 0, 2 and 4 s of the log at 4x and 2 frames/s
    data = path.read_bytes()
    assert data[:6] in (b"GIF89a", b"GIF87a")


def test_video_wants_gif_or_mp4(run_dir, tmp_path, capsys):
    assert replay.main([str(run_dir), "--video", str(tmp_path / "v.avi")]) == 2
    assert "must end in .mp4 or .gif" in capsys.readouterr().err


def test_replay_to_an_unresolvable_host_warns_and_ends_at_once(run_dir, capsys):
    assert replay.main([str(run_dir), "--flightgear", "no-such-host.invalid:5500", "--speed", "0.01"]) == 1
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if "cannot resolve" in line] == [err.strip()]


def test_an_unreadable_truth_log_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "truth.csv").write_text("time_s,sysid\n0.0,1\n")  # a CSV, but not a truth log's columns
    assert replay.main([str(tmp_path), "--video", str(tmp_path / "v.gif")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read the truth log" in err and "columns" in err
    assert not (tmp_path / "v.gif").exists()


def test_a_video_that_cannot_be_written_is_a_one_line_error(run_dir, tmp_path, capsys):
    (tmp_path / "a_file").write_text("")
    assert replay.main([str(run_dir), "--video", str(tmp_path / "a_file" / "v.gif")]) == 2
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if "cannot write the video" in line] == [err.strip()]


def test_a_video_without_matplotlib_is_a_one_line_error(run_dir, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as where the sim extra is not installed
    assert replay.main([str(run_dir), "--video", str(tmp_path / "v.gif")]) == 2
    err = capsys.readouterr().err
    assert err.strip().endswith("a video needs matplotlib: pip install 'ruav-hil[sim]'") and err.count("\n") == 1
