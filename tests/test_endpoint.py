"""The endpoint's one reader: valid messages handed on in order, everything else counted and skipped."""

from __future__ import annotations

import struct
import time

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.contract import ObstacleScan, SensorSample
from hil_bridge.endpoint import MavEndpoint
from hil_bridge.lockstep import HilClock
from hil_bridge.loopback import synthetic_sample
from hil_bridge.serial_line import VirtualSerialLine, open_serial_device


def frame(msg: mavlink.MAVLink_message, seq: int = 0) -> bytes:
    mav = mavlink.MAVLink(None, 1, 1)
    mav.seq = seq
    return msg.pack(mav)


def unknown_id_frame() -> bytes:
    """A well-formed MAVLink 2 frame of message id 0x0ABCDE, which no dialect defines."""
    payload = b"\x01\x02\x03"
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, 5, 1, 1, 0xBCDE, 0x0A)
    return header + payload + b"\x00\x00"


def receive_all(ep: MavEndpoint, n: int, timeout_s: float = 2.0) -> list[mavlink.MAVLink_message]:
    out: list[mavlink.MAVLink_message] = []
    deadline = time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        out += ep.poll(0.05)
    return out


def test_every_type_arrives_and_garbage_is_counted() -> None:
    sample = synthetic_sample(3)
    good = [frame(sample.to_message(), 0), frame(mavlink.MAVLink_heartbeat_message(13, 0, 0, 0, 0, 3), 1)]
    corrupt = bytearray(frame(synthetic_sample(4).to_message(), 2))
    corrupt[20] ^= 0x40  # one flipped bit in the payload
    truncated = frame(synthetic_sample(5).to_message(), 3)[:30]
    stream = b"junk!" + good[0] + bytes(corrupt) + unknown_id_frame() + good[1] + truncated
    with VirtualSerialLine() as line, line.open_owner_end() as owner, open_serial_device(line.peer_path) as peer:
        ep = MavEndpoint(peer, 2, 1)
        owner.write(stream)
        owner.write(frame(synthetic_sample(6).to_message(), 4))  # the truncated frame swallows the start of this
        owner.write(frame(synthetic_sample(7).to_message(), 5))
        got = receive_all(ep, 3, timeout_s=1.0)
        types = [m.get_type() for m in got]
        assert types[:2] == ["HIL_SENSOR", "HEARTBEAT"], "a HEARTBEAT among sensors is not lost"
        assert SensorSample.from_message(got[0]).time_usec == sample.time_usec
        assert got[-1].get_type() == "HIL_SENSOR" and got[-1].time_usec == synthetic_sample(7).time_usec
        s = ep.stats
        assert s.junk_bytes >= 5 and s.crc_errors >= 1 and s.unknown_msgids == 1
        assert s.seq_gaps >= 2, "the corrupt and the swallowed frames show as sequence gaps"
        # and the endpoint keeps working afterwards
        owner.write(frame(synthetic_sample(8).to_message(), 6))
        assert [m.time_usec for m in receive_all(ep, 1)] == [synthetic_sample(8).time_usec]


def test_clock_refuses_time_that_does_not_advance() -> None:
    clock = HilClock()
    assert clock.update(4000) and clock.update(8000)
    assert not clock.update(8000) and not clock.update(4000)
    assert clock.rejected == 2 and clock.time_usec == 8000 and clock.now_s == 0.008
    assert clock.update(0, reset=True) and clock.time_usec == 0 and clock.resets == 1


def test_clock_counts_the_samples_missing_between_two() -> None:
    clock = HilClock()
    for t in (4000, 8000, 12000, 24000, 28000, 30000):  # 16000 and 20000 missing; 30000 is early, not missing
        assert clock.update(t)
    assert clock.skipped == 2 and clock.period_usec == 2000
    assert clock.update(0, reset=True) and clock.skipped == 2


def test_a_step_sent_in_one_write_is_the_frames_pymavlink_packs() -> None:
    values = [synthetic_sample(k) for k in range(3)] + [ObstacleScan(time_usec=5, distances_m=(1.5,) * 72)]
    with VirtualSerialLine() as line:
        ep = MavEndpoint(line.open_owner_end(), 1, 1)
        peer = open_serial_device(line.peer_path)
        assert ep.send_values(values)
        expected = b"".join(frame(v.to_message(), seq) for seq, v in enumerate(values))
        got = b""
        deadline = time.monotonic() + 2.0
        while len(got) < len(expected) and time.monotonic() < deadline:
            if peer.wait_readable(0.05):
                got += peer.read_available()
        peer.close()
    assert got == expected, "the same MAVLink 2 bytes as one pymavlink pack per value, sequence numbers in order"
    assert ep.stats.frames_tx == 4 and ep.stats.bytes_tx == len(expected)
