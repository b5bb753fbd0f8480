"""The virtual serial line as a tty: raw mode, opened by pyserial and pymavlink like a real port, clear errors."""

from __future__ import annotations

import contextlib
import math
import os
import termios
import time
from pathlib import Path

import numpy as np
import pytest
import serial
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.endpoint import MavEndpoint
from hil_bridge.serial_line import (
    DeviceError,
    FaultPhase,
    LineFaults,
    LinkClosed,
    VirtualSerialLine,
    _Direction,
    bytes_per_second,
    checked_schedule,
    open_serial_device,
    parse_fault_phase,
)


def read_exactly(end, n: int, timeout_s: float = 2.0) -> bytes:
    out = b""
    deadline = time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        if end.wait_readable(0.05):
            out += end.read_available()
    return out


@pytest.mark.parametrize("paced", [False, True])
def test_both_ends_are_raw_ttys(tmp_path: Path, paced: bool) -> None:
    """Every byte value crosses unchanged both ways: no echo, no CR/LF translation, no flow control bytes eaten."""
    with VirtualSerialLine(paced=paced, baud=921600, link_path=tmp_path / "veh1") as line:
        assert os.path.realpath(tmp_path / "veh1") == line.peer_path
        payload = bytes(range(256)) * 4  # includes \r \n, XON/XOFF, ^C, ^D
        with line.open_owner_end() as owner, open_serial_device(tmp_path / "veh1") as peer:
            attrs = termios.tcgetattr(peer.fileno())
            assert not attrs[3] & (termios.ECHO | termios.ICANON | termios.ISIG)
            assert not attrs[1] & termios.OPOST and not attrs[0] & (termios.ICRNL | termios.IXON)
            owner.write(payload)
            assert read_exactly(peer, len(payload)) == payload
            peer.write(payload)
            assert read_exactly(owner, len(payload)) == payload
            assert read_exactly(owner, 1, timeout_s=0.1) == b"", "no echo of what the owner sent"
    assert not (tmp_path / "veh1").exists(), "the link is removed on close"


def test_pymavlink_and_pyserial_open_the_peer_end_like_a_real_port(tmp_path: Path) -> None:
    with VirtualSerialLine(link_path=tmp_path / "veh1") as line, line.open_owner_end() as owner:
        ep = MavEndpoint(owner, 1, 1)
        conn = mavutil.mavlink_connection(str(tmp_path / "veh1"), baud=921600, source_system=255)
        try:
            ep.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_GENERIC,
                                                      0, 0, 0, 3))
            msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=2)
            assert msg is not None and msg.type == mavlink.MAV_TYPE_HELICOPTER
            conn.mav.ping_send(42, 7, 0, 0)
            got = []
            deadline = time.monotonic() + 2
            while not got and time.monotonic() < deadline:
                got = [m for m in ep.poll(0.05) if m.get_type() == "PING"]
            assert got and got[0].seq == 7 and got[0].get_srcSystem() == 255
        finally:
            conn.close()
        port = serial.Serial(line.peer_path, 57600, timeout=1)
        try:
            owner.write(b"\r\nplain bytes\x00")
            assert port.read(14) == b"\r\nplain bytes\x00"
        finally:
            port.close()


def test_peer_may_close_and_reopen_its_end(tmp_path: Path) -> None:
    """Like a cable staying plugged in: the FCC restarting does not hang the owner's end up."""
    with VirtualSerialLine(link_path=tmp_path / "veh1") as line, line.open_owner_end() as owner:
        open_serial_device(tmp_path / "veh1").close()
        owner.write(b"x")  # no one listening: buffered, not an error
        with open_serial_device(tmp_path / "veh1") as peer:
            peer.write(b"hello")
            assert read_exactly(owner, 5) == b"hello"


def test_missing_device_is_one_line_error_naming_it(tmp_path: Path) -> None:
    missing = tmp_path / "nope" / "ttyUSB9"
    with pytest.raises(DeviceError) as err:
        open_serial_device(missing)
    assert str(missing) in str(err.value) and "\n" not in str(err.value)


def test_regular_file_is_not_a_tty(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(DeviceError, match="not a tty"):
        open_serial_device(f)


def test_hang_up_is_link_closed_on_both_ends(tmp_path: Path) -> None:
    for paced in (False, True):
        line = VirtualSerialLine(paced=paced, link_path=tmp_path / "veh1")
        owner = line.open_owner_end()
        peer = open_serial_device(tmp_path / "veh1")
        line.hang_up()
        with pytest.raises(LinkClosed):
            for _ in range(10):
                peer.wait_readable(0.2)
                peer.read_available()
        with pytest.raises(LinkClosed):
            owner.read_available()
        peer.close()
        line.close()


def test_injected_hang_up_after_time(tmp_path: Path) -> None:
    t0 = time.monotonic()  # the hang-up is counted from when the line is made
    with VirtualSerialLine(faults_a_to_b=LineFaults(hang_up_after_s=0.2)) as line:
        peer = open_serial_device(line.peer_path)
        with pytest.raises(LinkClosed):
            while time.monotonic() - t0 < 3.0:
                peer.wait_readable(0.1)
                peer.read_available()
        assert time.monotonic() - t0 >= 0.2
        peer.close()


def test_drop_faults_are_seeded_and_counted() -> None:
    def run() -> tuple[bytes, int]:
        faults = LineFaults(drop_rate=0.1, seed=7)
        with VirtualSerialLine(faults_a_to_b=faults) as line, line.open_owner_end() as owner:
            with open_serial_device(line.peer_path) as peer:
                owner.write(bytes(range(256)) * 8)
                got = read_exactly(peer, 2048, timeout_s=2.0)  # fewer arrive: it waits it out
                return got, line.fault_counters[0].bytes_dropped
    a, dropped = run()
    b, _ = run()
    assert a == b, "the same seed drops the same bytes"
    assert len(a) == 2048 - dropped and 100 < dropped < 320


def test_bad_fault_rates_are_refused() -> None:
    with pytest.raises(ValueError, match="drop_rate"):
        LineFaults(drop_rate=1.5)


def test_bytes_per_second_is_8n1() -> None:
    assert bytes_per_second(57600) == 5760.0


def test_added_latency_delays_every_byte() -> None:
    with VirtualSerialLine(faults_a_to_b=LineFaults(latency_s=0.15)) as line, line.open_owner_end() as owner:
        with open_serial_device(line.peer_path) as peer:
            t0 = time.monotonic()
            owner.write(b"late")
            assert read_exactly(peer, 4, timeout_s=2.0) == b"late"
            assert time.monotonic() - t0 >= 0.15
            peer.write(b"back")  # the other direction is unaffected
            assert read_exactly(owner, 4) == b"back"


def test_the_pacing_law_on_a_given_clock() -> None:
    """A UART at B/10 bytes per second: what has left by time t is rate x t after it started; an idle UART earns
    no credit. Real writes to a real pipe, times passed in."""
    rate = bytes_per_second(57600)  # 5760 B/s
    r, w = os.pipe()
    try:
        os.set_blocking(r, False)
        d = _Direction(-1, w, rate, LineFaults(), 0)

        def arrived() -> int:
            try:
                return len(os.read(r, 65536))
            except BlockingIOError:
                return 0

        d.accept(bytes(2000), now=0.0)  # times exact in binary: 0.125 s is 720 bytes
        assert d.pump(0.0) is not None and arrived() == 0, "nothing leaves at once"
        d.pump(0.125)
        assert arrived() == 720, "0.125 s of line"
        d.pump(0.25)
        assert arrived() == 720, "0.125 s more"
        d.pump(100.0)  # long after: the rest, and nothing more
        assert arrived() == 2000 - 2 * 720
        d.accept(bytes(1000), now=500.0)  # idle since 0.35 s: no credit saved up
        d.pump(500.125)
        assert arrived() == 720
        assert d.pump(500.125) is not None and arrived() == 0, "the rest waits for the line"
        d.pump(501.0)
        assert arrived() == 280 and d.pump(501.0) is None
    finally:
        os.close(r)
        os.close(w)


# --- time-varying faults: FaultPhase schedules on a given clock (docs/reliability.md) ---------------------------


def pipe_direction(schedule: tuple[FaultPhase, ...], seed: tuple[int, ...] = (0,)) -> tuple[_Direction, int, int]:
    r, w = os.pipe()
    os.set_blocking(r, False)
    os.set_blocking(w, False)
    return _Direction(-1, w, None, LineFaults(), 0, schedule, seed), r, w


def through(d: _Direction, r: int, data: bytes, t_s: float, chunks: int = 1) -> bytes:
    """``data`` taken by the relay at fault-clock time ``t_s`` in ``chunks`` reads; what reached the far end."""
    cuts = np.linspace(0, len(data), chunks + 1).astype(int)
    got = b""
    for a, b in zip(cuts, cuts[1:], strict=False):
        d.accept(data[a:b], now=0.0, fault_t_s=t_s)
        while d.queue:
            d.pump(0.0)
            with contextlib.suppress(BlockingIOError):
                got += os.read(r, 1 << 20)
    return got


def test_fault_phases_act_on_their_interval_of_the_clock_only() -> None:
    """Before, between and after the phases bytes cross untouched; in a drop=1 phase none do; in a bitflip=1 phase
    every byte arrives with exactly one bit changed. Counted, exactly."""
    schedule = checked_schedule([FaultPhase(2.0, 1.0, bit_flip_rate=1.0), FaultPhase(1.0, 1.0, drop_rate=1.0)])
    d, r, w = pipe_direction(schedule)
    try:
        data = bytes(range(256)) * 4
        assert through(d, r, data, 0.999999) == data
        assert through(d, r, data, 1.0) == b"" and through(d, r, data, 1.999) == b""
        flipped = through(d, r, data, 2.5)
        assert len(flipped) == len(data)
        assert all(bin(a ^ b).count("1") == 1 for a, b in zip(data, flipped, strict=True))
        assert through(d, r, data, 3.0) == data, "a phase ends at start + duration, exclusive"
        c = d.counters
        assert (c.bytes_in, c.bytes_dropped, c.bits_flipped, c.bytes_in_phases) == (5 * 1024, 2048, 1024, 3072)
    finally:
        os.close(r)
        os.close(w)


def test_phase_fates_depend_on_seed_and_instant_not_on_chunking() -> None:
    """The law: a byte's fate is a function of the seed, the direction, the clock's instant and the byte's index
    among those taken at it; so a lockstep plant's bytes meet the same fates whatever the machine's load."""
    schedule = (FaultPhase(0.0, 10.0, drop_rate=0.1, bit_flip_rate=0.05),)
    data = np.random.default_rng(5).integers(0, 256, 100_000, dtype=np.uint8).tobytes()
    runs = {}
    for name, seed, t_s, chunks in [("one read", (1, 1), 3.0, 1), ("many reads", (1, 1), 3.0, 37),
                                    ("other instant", (1, 1), 3.004, 1), ("other seed", (2, 1), 3.0, 1)]:
        d, r, w = pipe_direction(schedule, seed)
        try:
            runs[name] = (through(d, r, data, t_s, chunks), d.counters)
        finally:
            os.close(r)
            os.close(w)
    assert runs["one read"] == runs["many reads"]
    assert runs["other instant"][0] != runs["one read"][0] and runs["other seed"][0] != runs["one read"][0]
    got, c = runs["one read"]
    n = len(data)
    assert len(got) == n - c.bytes_dropped
    for count, rate in [(c.bytes_dropped, 0.1), (c.bits_flipped, 0.05)]:  # binomial: within 5 sigma
        assert abs(count - n * rate) < 5 * math.sqrt(n * rate * (1 - rate)), (count, rate)


def test_a_line_applies_its_schedule_on_the_clock_it_is_given() -> None:
    clock = {"t_s": 0.0}
    with VirtualSerialLine(fault_schedule=(FaultPhase(5.0, 1.0, drop_rate=1.0),),
                           fault_clock_s=lambda: clock["t_s"]) as line, line.open_owner_end() as owner:  # fmt: skip
        with open_serial_device(line.peer_path) as peer:
            owner.write(b"before")
            assert read_exactly(peer, 6) == b"before"
            clock["t_s"] = 5.5
            owner.write(b"lost")
            peer.write(b"lost too")
            assert read_exactly(peer, 1, timeout_s=0.3) == b"" and read_exactly(owner, 1, timeout_s=0.3) == b""
            clock["t_s"] = 6.0
            owner.write(b"after")
            assert read_exactly(peer, 5) == b"after"
            down, up = line.fault_counters
            assert (down.bytes_dropped, up.bytes_dropped, down.bytes_in) == (4, 8, 15)


@pytest.mark.parametrize(("text", "phase"), [
    ("10:1:drop=1", FaultPhase(10.0, 1.0, drop_rate=1.0)),
    ("11:60:bitflip=0.05", FaultPhase(11.0, 60.0, bit_flip_rate=0.05)),
    ("0:2.5:drop=0.1,bitflip=0.001", FaultPhase(0.0, 2.5, drop_rate=0.1, bit_flip_rate=0.001)),
])  # fmt: skip
def test_fault_phases_parse(text: str, phase: FaultPhase) -> None:
    assert parse_fault_phase(text) == phase


@pytest.mark.parametrize(("text", "why"), [
    ("10:1", "expected START_S:DURATION_S"), ("a:1:drop=1", "must be numbers"), ("10:0:drop=1", "duration"),
    ("-1:1:drop=1", "start"), ("10:1:drop=2", "drop_rate must be in"), ("10:1:flip=0.1", "expected drop=RATE"),
    ("10:1:drop=x", "must be a number"), ("nan:1:drop=1", "start"),
])  # fmt: skip
def test_bad_fault_phases_are_refused_with_the_reason(text: str, why: str) -> None:
    with pytest.raises(ValueError, match=why):
        parse_fault_phase(text)


def test_overlapping_phases_are_refused() -> None:
    with pytest.raises(ValueError, match="overlap"):
        checked_schedule([FaultPhase(10.0, 2.0, drop_rate=1.0), FaultPhase(11.0, 5.0, bit_flip_rate=0.1)])
    assert len(checked_schedule([FaultPhase(10.0, 1.0, drop_rate=1.0), FaultPhase(11.0, 5.0)])) == 2


def test_ruav_plant_refuses_a_bad_hil_fault_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from plant.node import main

    for bad in (["10:1:drop=2"], ["10:2:drop=1", "11:5:bitflip=0.1"]):
        assert main(["--pty-dir", str(tmp_path), *(a for b in bad for a in ("--hil-fault", b))]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("ruav-plant: --hil-fault"), err
    assert not any(tmp_path.iterdir()), "nothing was started"
