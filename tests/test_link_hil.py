"""The HIL link between real OS processes over ptys: lockstep, pacing, bit errors, hang-ups."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.contract import SensorSample
from hil_bridge.demo import start_answerer
from hil_bridge.endpoint import MavEndpoint
from hil_bridge.lockstep import LockstepServer
from hil_bridge.loopback import run_lockstep, synthetic_sample
from hil_bridge.serial_line import LineFaults, VirtualSerialLine, open_serial_device

pytestmark = pytest.mark.hil


def as_on_the_wire(sample: SensorSample) -> SensorSample:
    """The sample as a receiver decodes it (float32 fields)."""
    mav = mavlink.MAVLink(None, 1, 1)
    (m,) = mavlink.MAVLink(None, 2, 1).parse_buffer(sample.to_message().pack(mav))
    return SensorSample.from_message(m)


def test_two_processes_10000_lockstep_steps_without_loss() -> None:
    # A late step here would mean a lost frame, not a slow machine: each answer may take up to 30 s.
    out = subprocess.run([sys.executable, "-m", "hil_bridge.demo", "--steps", "10000", "--json",
                          "--answer-timeout-s", "30"], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr + out.stdout
    r = json.loads(out.stdout)
    assert r["answered"] == 10_000 and r["mismatched"] == 0 and r["late_steps"] == 0
    assert r["time_strictly_increasing"]
    s = r["stats"]
    assert s["seq_gaps"] == 0 and s["crc_errors"] == 0 and s["tx_dropped"] == 0
    assert s["frames_tx"] >= 10_000 and s["frames_rx"] >= 10_000
    assert r["fcc_exit_code"] == 0, "the stand-in FCC saw time strictly increase and exited cleanly on hang-up"
    assert "Traceback" not in r["fcc_stderr"]


def test_paced_57600_line_delivers_every_byte_in_order_with_the_sender_backlogged() -> None:
    """Counts and order over the real relay; the rate itself is the pacing law's (next test, on a given clock) and
    tools/bench_link.py's figure."""
    chunk = bytes(range(256))
    sent = bytearray()
    got = bytearray()
    with VirtualSerialLine(baud=57600, paced=True) as line, line.open_owner_end() as owner:
        with open_serial_device(line.peer_path, 57600) as peer:
            while len(sent) < 8 * 1024:  # 1.4 s of line time, more than the relay's and the kernel's buffers
                if owner.backlog_bytes < 4096 and owner.write(chunk):
                    sent += chunk  # keep the sender backlogged: the line, not the writer, sets the pace
                owner.flush()
                if peer.wait_readable(0.01):
                    got += peer.read_available()
            deadline = time.monotonic() + 60  # a bound on waiting for the rest, not a pass/fail on speed
            while len(got) < len(sent) and time.monotonic() < deadline:
                owner.flush()
                if peer.wait_readable(0.05):
                    got += peer.read_available()
    assert bytes(got) == bytes(sent), f"{len(got)} of {len(sent)} bytes, in order"


def test_bit_flips_are_counted_and_never_handed_on() -> None:
    faults = LineFaults(bit_flip_rate=0.01, seed=3)
    sent = {synthetic_sample(k).time_usec: synthetic_sample(k) for k in range(3000)}
    got: list[SensorSample] = []
    with VirtualSerialLine(faults_a_to_b=faults) as line, line.open_owner_end() as owner:
        with open_serial_device(line.peer_path) as peer:
            tx = MavEndpoint(owner, 1, 1)
            rx = MavEndpoint(peer, 2, 1)
            for sample in sent.values():
                tx.send_value(sample)
                owner.drain(1.0)  # a sender that waits for the line, so every frame goes out
                got += [SensorSample.from_message(m) for m in rx.poll(0.0) if m.get_type() == "HIL_SENSOR"]
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline:
                got += [SensorSample.from_message(m) for m in rx.poll(0.05) if m.get_type() == "HIL_SENSOR"]
            flipped = line.fault_counters[0].bits_flipped
    assert flipped > 1000 and tx.stats.tx_dropped == 0
    assert rx.stats.crc_errors > 100, "corrupt frames were seen and counted"
    assert len(got) > 1000, "the parser kept going after every error"
    for s in got:
        assert s == as_on_the_wire(sent[s.time_usec]), f"a corrupted message was handed on at {s.time_usec}"
    unaccounted = 3000 - len(got) - rx.stats.seq_gaps
    assert 0 <= unaccounted <= 10, "every lost frame shows as a sequence gap, but for a few at the very end"


def test_hang_up_reaches_the_fcc_process_as_a_closed_link(tmp_path: Path) -> None:
    link = tmp_path / "veh1"
    with VirtualSerialLine(link_path=link) as line:
        fcc = start_answerer(link)
        with line.open_owner_end() as owner:
            result = run_lockstep(owner, 200)
            assert result.answered == 200
            line.hang_up()
        _, err = fcc.communicate(timeout=10)
    text = err.decode()
    assert fcc.returncode == 0
    assert "link closed" in text and "hang-up" in text and "Traceback" not in text
    assert len(text.strip().splitlines()) == 1


@pytest.mark.parametrize("device", ["/nonexistent/ttyUSB0", "/etc/hostname"])
def test_bad_device_path_is_a_one_line_error(device: str) -> None:
    out = subprocess.run([sys.executable, "-m", "hil_bridge.loopback", "answer", "--device", device],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 2
    assert device in out.stderr and len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_lockstep_reports_the_late_fcc_and_stops_waiting_for_a_dead_one(tmp_path: Path) -> None:
    live = VirtualSerialLine(link_path=tmp_path / "veh1")
    dead = VirtualSerialLine(link_path=tmp_path / "veh2")
    fcc = start_answerer(tmp_path / "veh1")
    try:
        ep1 = MavEndpoint(live.open_owner_end(), 1, mavlink.MAV_COMP_ID_USER1)
        ep2 = MavEndpoint(dead.open_owner_end(), 1, mavlink.MAV_COMP_ID_USER1)
        server = LockstepServer({1: ep1, 2: ep2}, answer_timeout_s=0.05, max_consecutive_late=3)
        k = 0
        deadline = time.monotonic() + 10
        while 1 not in server.connected and time.monotonic() < deadline:  # freewheel until the FCC answers
            s = synthetic_sample(k)
            server.step(s.time_usec, {1: [s], 2: [s]}, wait=False)
            ep1.line.wait_readable(0.02)
            k += 1
        server.vehicles[2].connected = True  # as if vehicle 2 had answered once and then died
        reports = []
        for step in range(k, k + 6):
            s = synthetic_sample(step)
            reports.append(server.step(s.time_usec, {1: [s], 2: [s]}))
        assert all(1 in r.answers for r in reports), "the live FCC answered every step"
        assert [r.late for r in reports[:3]] == [(2,), (2,), (2,)]
        assert all(r.late == () for r in reports[3:]), "after 3 late steps the dead FCC is not waited for"
        assert server.vehicles[2].late_steps == 3 and server.connected == (1,)
    finally:
        live.close()
        dead.close()
        fcc.communicate(timeout=10)
