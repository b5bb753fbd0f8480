"""ruav-plant as a real process over real ptys, with the test as a stand-in FCC."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.contract import ActuatorCommand, SensorSample
from hil_bridge.endpoint import MavEndpoint
from hil_bridge.serial_line import LinkClosed, open_serial_device
from plant.truth_log import load_truth_log

pytestmark = pytest.mark.hil

STEP_USEC = 4000


def start_plant(tmp_path: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "plant", "--pty-dir", str(tmp_path), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def wait_for_link(path: Path, plant: subprocess.Popen[str], timeout_s: float = 60.0) -> None:
    # generous: a plant starting beside other work (numba's cache loads, JSBSim) took over 20 s once
    deadline = time.monotonic() + timeout_s
    while not path.exists():
        assert plant.poll() is None, plant.communicate()[1]
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.05)


def fcc_answers(ep: MavEndpoint, n: int, command_for) -> list[int]:
    """Answer ``n`` HIL_SENSOR samples; return the time stamps of every sample received."""
    times: list[int] = []
    answered = 0
    deadline = time.monotonic() + 60
    while answered < n and time.monotonic() < deadline:
        for m in ep.poll(0.5):
            if m.get_type() == "HIL_SENSOR":
                s = SensorSample.from_message(m)
                times.append(s.time_usec)
                ep.send_value(command_for(s))
                answered += 1
    return times


def test_sim_time_advances_one_step_per_answer(tmp_path: Path) -> None:
    plant = start_plant(tmp_path, "--vehicles", "1", "--truth-log", str(tmp_path / "truth.npz"))
    try:
        wait_for_link(tmp_path / "veh1", plant)
        with open_serial_device(tmp_path / "veh1") as line:
            ep = MavEndpoint(line, 1, mavlink.MAV_COMP_ID_AUTOPILOT1)
            times = fcc_answers(ep, 1500, lambda s: ActuatorCommand(s.time_usec, armed=False))
            assert len(times) >= 1500
            # Freewheeling until we answered; then the plant restarts the run at t = 0 (HIL_SENSOR's reset bit)
            # and from there on it is lockstep: one step per answer, exactly.
            restart = times.index(STEP_USEC, 1)
            steps = np.diff(times[restart:])
            assert set(steps.tolist()) == {STEP_USEC}, f"time advanced by {sorted(set(steps.tolist()))} us"
            assert len(steps) > 1000
            plant.send_signal(signal.SIGINT)
            out, err = plant.communicate(timeout=20)
    finally:
        if plant.poll() is None:
            plant.kill()
    assert plant.returncode == 0, err
    assert "Traceback" not in err
    summary = out.strip().splitlines()[-1]
    assert summary.startswith("ruav-plant:") and "steps" in summary and "RTF" in summary and "veh1 rx" in summary
    assert not (tmp_path / "veh1").exists()
    truth = load_truth_log(tmp_path / "truth.npz")
    assert truth["time_s"].size > 10 and np.all(truth["down_m"] == 0.0), "disarmed, it sat on the ground"


def test_nan_and_junk_from_the_fcc_are_counted_not_integrated(tmp_path: Path) -> None:
    plant = start_plant(tmp_path, "--vehicles", "1", "--duration-s", "3", "--truth-log", str(tmp_path / "t.csv"))
    try:
        wait_for_link(tmp_path / "veh1", plant)
        with open_serial_device(tmp_path / "veh1") as line:
            ep = MavEndpoint(line, 1, mavlink.MAV_COMP_ID_AUTOPILOT1)

            def bad(s: SensorSample) -> ActuatorCommand:
                line.write(b"not mavlink at all\r\n")
                return ActuatorCommand(s.time_usec, float("nan"), 7.0, -float("inf"), float("nan"), armed=True)

            try:
                fcc_answers(ep, 600, bad)
                while True:  # answer until the plant ends its run
                    fcc_answers(ep, 100, lambda s: ActuatorCommand(s.time_usec, armed=False))
            except LinkClosed:
                pass
        out, err = plant.communicate(timeout=20)
    finally:
        if plant.poll() is None:
            plant.kill()
    assert plant.returncode == 0 and "Traceback" not in err, err
    summary = out.strip().splitlines()[-1]
    fixed = int(summary.split("fixed ")[1].split()[0])
    junk = int(summary.split("junk ")[1].split("B")[0])
    assert fixed >= 4 * 500 and junk >= 20 * 500
    truth = load_truth_log(tmp_path / "t.csv")
    for column in truth.values():
        assert np.all(np.isfinite(column))
    assert np.all(np.abs(truth["collective"]) <= 1.0)


def test_missing_scenario_is_a_one_line_error(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "plant", "--pty-dir", str(tmp_path), "--scenario",
                          str(tmp_path / "nope.toml")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "nope.toml" in out.stderr and "Traceback" not in out.stderr


def test_realtime_counts_the_deadlines_an_fcc_misses_and_its_late_answers(tmp_path: Path) -> None:
    summary = tmp_path / "summary.json"
    plant = start_plant(tmp_path, "--vehicles", "1", "--realtime", "--summary-json", str(summary))
    try:
        wait_for_link(tmp_path / "veh1", plant, timeout_s=120.0)
        with open_serial_device(tmp_path / "veh1") as line:
            ep = MavEndpoint(line, 1, mavlink.MAV_COMP_ID_AUTOPILOT1)
            hover = lambda s: ActuatorCommand(s.time_usec, 0.0, 0.0, 0.0, -1.0)  # noqa: E731
            fcc_answers(ep, 250, hover)  # on time (as far as the machine lets it)
            held: list[SensorSample] = []
            deadline = time.monotonic() + 1.0  # then silent for a second: every step of it misses its deadline
            while time.monotonic() < deadline:
                held += [SensorSample.from_message(m) for m in ep.poll(0.05) if m.get_type() == "HIL_SENSOR"]
            for s in held:  # and those answers come far too late to be used
                ep.send_value(hover(s))
            fcc_answers(ep, 100, hover)
        plant.send_signal(signal.SIGINT)
        out, err = plant.communicate(timeout=20)
    finally:
        if plant.poll() is None:
            plant.kill()
    s = json.loads(summary.read_text())
    v = s["vehicles"][0]
    assert len(held) >= 5, "the plant went on sending while the FCC was silent"
    # however fast this machine let the plant step: each held sample's step was followed by one without its answer
    assert v["missed_deadlines"] >= len(held) - 2 and s["missed_deadlines"] == v["missed_deadlines"], (v, out)
    assert v["late_answers"] >= len(held) - 2, v
    assert "deadlines" in out and "late answers" in out
