"""ruav-plant and ruav-fcc as real processes over real ptys, driven over MAVLink/UDP as a GCS would."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from plant.truth_log import load_truth_log  # noqa: E402

pytestmark = pytest.mark.hil


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Rig:
    """A plant and one FCC process, and a MAVLink client on the FCC's GCS port."""

    def __init__(self, tmp: Path, *plant_args: str) -> None:
        self.tmp = tmp
        self.truth = tmp / "truth.npz"
        self.plant = subprocess.Popen(
            [sys.executable, "-m", "plant", "--pty-dir", str(tmp), "--vehicles", "1", "--truth-log",
             str(self.truth), *plant_args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        self.plant_lines: list[str] = []
        self.plant_errors: list[str] = []
        for stream, sink in ((self.plant.stdout, self.plant_lines), (self.plant.stderr, self.plant_errors)):
            threading.Thread(target=lambda st=stream, sk=sink: sk.extend(iter(st.readline, "")), daemon=True).start()
        deadline = time.monotonic() + 20
        while not (tmp / "veh1").exists():
            assert self.plant.poll() is None and time.monotonic() < deadline, "the plant never made its pty"
            time.sleep(0.05)
        port = free_udp_port()
        self.fcc = subprocess.Popen([sys.executable, "-m", "fcc", "--hil", str(tmp / "veh1"), "--gcs",
                                     f"udpout:127.0.0.1:{port}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True)  # fmt: skip
        self.gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190,
                                              dialect="common")  # fmt: skip
        assert self.gcs.wait_heartbeat(timeout=30) is not None, "no HEARTBEAT from the FCC"

    def command(self, command: int, *params: float, timeout_s: float = 3.0) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        self.gcs.mav.command_long_send(1, 1, command, 0, *p)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            ack = self.gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
            if ack is not None and ack.command == command:
                return ack.result
        raise AssertionError(f"no COMMAND_ACK for {command}")

    def arm(self, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        while self.command(400, 1) != 0:
            assert time.monotonic() < deadline, "arming was never accepted"
            time.sleep(0.3)

    def wait(self, predicate, timeout_s: float, kinds: tuple[str, ...] = ("HEARTBEAT", "GLOBAL_POSITION_INT")):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = self.gcs.recv_match(type=list(kinds), blocking=True, timeout=0.5)
            if m is not None and predicate(m):
                return m
        raise AssertionError("timed out waiting")

    def plant_paused(self) -> bool:
        time.sleep(0.05)
        return any("paused at" in line for line in self.plant_lines)

    def stop(self) -> str:
        """Stop the plant (the FCC then sees its HIL link hang up and exits); the FCC's summary line."""
        if self.plant.poll() is None:
            self.plant.send_signal(signal.SIGINT)
        self.plant.wait(timeout=30)
        fcc_out, fcc_err = self.fcc.communicate(timeout=30)
        self.gcs.close()
        time.sleep(0.1)  # let the readers drain
        plant_err = "".join(self.plant_errors)
        assert "Traceback" not in plant_err + fcc_err, plant_err + fcc_err
        return fcc_out

    def kill(self) -> None:
        for p in (self.plant, self.fcc):
            if p.poll() is None:
                p.kill()


def test_take_off_hold_land_disarm_over_ptys(tmp_path: Path) -> None:
    rig = Rig(tmp_path)
    try:
        rig.arm()
        assert rig.command(22, 0, 0, 0, 0, 0, 0, 10.0) == 0
        rig.wait(lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == 4, 120)  # HOLD: take-off complete
        hold_start = rig.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT", 10).time_boot_ms
        rig.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT" and m.time_boot_ms > hold_start + 33_000, 120)
        assert rig.command(21) == 0
        rig.wait(lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & 128, 120)  # disarmed on touchdown
        rig.stop()
    finally:
        rig.kill()
    truth = load_truth_log(rig.truth)
    t, height = truth["time_s"], -truth["down_m"]
    hold = (t > hold_start / 1000 + 3.0) & (t < hold_start / 1000 + 33.0)
    assert hold.sum() > 1000
    assert np.abs(height[hold] - 10.0).max() < 0.5, "held within 0.5 m for 30 s of sim time"
    assert height[-1] == 0.0 and truth["armed"][-1] == 0.0, "landed and disarmed"


@pytest.mark.slow  # tests/test_determinism_hil.py holds the same for two RUAVs by default
def test_two_lockstep_runs_with_one_seed_fly_the_same(tmp_path: Path) -> None:
    def run(tmp: Path) -> dict[str, np.ndarray]:
        tmp.mkdir()
        rig = Rig(tmp, "--seed", "7", "--pause-at-s", "6", "--duration-s", "20")
        try:
            # While simulated time stands still at 6 s, arm and command the take-off: the FCC acts on both at
            # the same simulated instant in every run, however long the GCS took in wall time.
            deadline = time.monotonic() + 60
            while not rig.plant_paused():
                assert time.monotonic() < deadline
            rig.arm(timeout_s=10)
            assert rig.command(22, 0, 0, 0, 0, 0, 0, 8.0) == 0
            rig.plant.send_signal(signal.SIGUSR1)
            rig.plant.wait(timeout=120)  # runs to --duration-s
            rig.stop()
        finally:
            rig.kill()
        return load_truth_log(rig.truth)

    a, b = run(tmp_path / "a"), run(tmp_path / "b")
    assert a["time_s"].size == b["time_s"].size and a["time_s"].size > 500
    assert -a["down_m"].min() > 5.0, "it did take off"
    for column in ("north_m", "east_m", "down_m", "qw", "collective"):
        assert np.array_equal(a[column], b[column]), f"{column} differs between the runs"
