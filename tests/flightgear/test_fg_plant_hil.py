"""ruav-plant --flightgear as a real process: the FDM packets that reach a stand-in FlightGear on loopback carry
the truth log's states (decoded by flightgear-python), and a host that does not resolve costs one warning line."""

from __future__ import annotations

import math
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from flightgear_python.fdm_v24 import fdm_struct
from pymavlink.dialects.v20 import common as mavlink
from scipy.spatial.transform import Rotation

from hil_bridge.contract import ActuatorCommand
from hil_bridge.endpoint import MavEndpoint
from hil_bridge.geo import LocalFrame
from hil_bridge.serial_line import open_serial_device
from plant.scenario import DEFAULT_HOME
from plant.truth_log import load_truth_log
from tests.plant.test_plant_hil import fcc_answers, wait_for_link

pytestmark = pytest.mark.hil


def test_live_packets_are_the_truth_logs_states(tmp_path: Path, listeners) -> None:
    fg = listeners(1)
    truth_path = tmp_path / "truth.npz"
    # at 50 Hz every step is logged (the log's rate), so each packet's state is one of the log's rows
    plant = subprocess.Popen([sys.executable, "-m", "plant", "--pty-dir", str(tmp_path), "--vehicles", "1",
                              "--rate-hz", "50", "--duration-s", "4", "--truth-log", str(truth_path),
                              "--flightgear", f"127.0.0.1:{fg.base}"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    packets: list[bytes] = []
    done = threading.Event()

    def collect() -> None:
        while not done.is_set():
            packets.extend(fg.receive(0))
            done.wait(0.005)

    reader = threading.Thread(target=collect)
    reader.start()
    try:
        wait_for_link(tmp_path / "veh1", plant)
        with open_serial_device(tmp_path / "veh1") as line:
            ep = MavEndpoint(line, 1, mavlink.MAV_COMP_ID_AUTOPILOT1)
            # armed, collective up: it lifts off and (no tail rotor input) turns
            fcc_answers(ep, 150, lambda s: ActuatorCommand(s.time_usec, collective=0.4, armed=True))
        _, err = plant.communicate(timeout=60)
    finally:
        if plant.poll() is None:
            plant.kill()
        done.set()
        reader.join()
    assert plant.returncode == 0, err
    assert "flightgear" not in err  # nothing to warn about
    truth = load_truth_log(truth_path)
    frame = LocalFrame(DEFAULT_HOME)
    geo = [frame.to_geodetic(n, e, d) for n, e, d in zip(truth["north_m"], truth["east_m"], truth["down_m"],
                                                          strict=True)]  # fmt: skip
    alts = np.array([g.alt_msl_m for g in geo])
    assert packets
    matched = set()
    for p in packets:
        f = fdm_struct.parse(p)
        rows = [r for r in np.flatnonzero(alts == f.alt_m)
                if math.radians(geo[r].lat_deg) == f.lat_rad and math.radians(geo[r].lon_deg) == f.lon_rad]
        assert rows, f"a packet at {f.alt_m} m that is no state of the truth log"
        r = rows[0]
        q = [truth["qx"][r], truth["qy"][r], truth["qz"][r], truth["qw"][r]]
        yaw, pitch, roll = Rotation.from_quat(q).as_euler("ZYX")
        assert (f.phi_rad, f.theta_rad, f.psi_rad) == pytest.approx((roll, pitch, yaw), abs=1e-6)
        matched.add(round(float(alts[r]), 6))
    assert len(matched) >= 2, "the packets followed the climb"
    assert max(matched) > DEFAULT_HOME.alt_msl_m + 0.5


def test_an_unresolvable_host_is_one_warning_and_the_run_goes_on(tmp_path: Path) -> None:
    plant = subprocess.run([sys.executable, "-m", "plant", "--pty-dir", str(tmp_path), "--vehicles", "2",
                            "--duration-s", "1", "--flightgear", "no-such-host.invalid:5500"],
                           capture_output=True, text=True, timeout=60)  # fmt: skip
    assert plant.returncode == 0, plant.stderr
    warnings = [line for line in plant.stderr.splitlines() if "flightgear" in line]
    assert len(warnings) == 1 and "cannot resolve 'no-such-host.invalid'" in warnings[0], plant.stderr
    assert "250 steps" in plant.stdout  # the run went on to its end: 1 s at 250 Hz


def test_a_malformed_destination_is_refused_before_the_run(tmp_path: Path) -> None:
    plant = subprocess.run([sys.executable, "-m", "plant", "--pty-dir", str(tmp_path), "--flightgear", "5500"],
                           capture_output=True, text=True, timeout=60)  # fmt: skip
    assert plant.returncode == 2
    assert "--flightgear: '5500': expected HOST:PORT" in plant.stderr
