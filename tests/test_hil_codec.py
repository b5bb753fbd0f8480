"""The fast path of the two per-step HIL messages and of ADSB_VEHICLE equals pymavlink: byte for byte when
packing, value for value when parsing, and on any byte stream the endpoint's fast parse gives what pymavlink's parser
alone gives."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterator

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge import hil_codec
from hil_bridge.contract import (
    FIELDS_ALL,
    ActuatorCommand,
    GpsFix,
    ObstacleScan,
    ScanFrame,
    SensorSample,
    TrafficReport,
)
from hil_bridge.endpoint import CONTRACT_DECODERS, MavEndpoint
from hil_bridge.serial_line import SerialEnd

F32_MAX = 3.4028234663852886e38
FLOATS = [0.0, -0.0, 1.0, -1.0, math.nan, math.inf, -math.inf, F32_MAX, -F32_MAX, 3.4e38, 1e39, -1e39, 1e-45,
          -1e-40, 9.81, 1013.25]  # fmt: skip
TIMES = [0, 1, 4000, 2**32, 2**64 - 1]


def _mav(seq: int, sysid: int, compid: int) -> mavlink.MAVLink:
    mav = mavlink.MAVLink(None, sysid, compid)
    mav.seq = seq
    return mav


def _sensors(rng: np.random.Generator) -> Iterator[SensorSample]:
    for i in range(400):  # random values, scaled over many decades
        v = [float(x) for x in rng.standard_normal(13) * 10.0 ** rng.integers(-6, 6, 13)]
        t, flags, sensor_id = int(rng.integers(0, 2**63)), int(rng.integers(0, 2**31)), int(rng.integers(0, 256))
        yield SensorSample(t, tuple(v[0:3]), tuple(v[3:6]), tuple(v[6:9]), v[9], v[10], v[11], v[12], flags,
                           bool(i % 2), sensor_id)  # fmt: skip
    for x in FLOATS:  # every float field at every extreme
        yield SensorSample(4000, (x, 0.0, -x), (x, x, x), (0.0, x, 0.0), x, x, x, x)
    for t in TIMES:
        for flags in (0, 1, FIELDS_ALL, 0x7FFFFFFF):
            for reset in (False, True):
                yield SensorSample(t, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, 0.0, 0.0, 0.0, 0.0, flags, reset, 255)


def _commands(rng: np.random.Generator) -> Iterator[ActuatorCommand]:
    for i in range(400):
        c = [float(x) for x in rng.uniform(-1.5, 1.5, 4)]
        yield ActuatorCommand(int(rng.integers(0, 2**63)), *c, armed=bool(i % 2), lockstep=bool(i % 3))
    for x in FLOATS:
        for armed in (False, True):
            yield ActuatorCommand(TIMES[i % len(TIMES)], x, -x, x, x, armed=armed, lockstep=not armed)
    yield ActuatorCommand(0, 0.0, 0.0, 0.0, 0.0, armed=False, lockstep=False)  # an all-zero payload: one byte kept


def _traffic(rng: np.random.Generator) -> Iterator[TrafficReport]:
    for _ in range(400):  # random places, courses and speeds (some out of the wire's range: clamped), flags
        lat, lon = float(rng.uniform(-90.0, 90.0)), float(rng.uniform(-180.0, 180.0))
        course, speed, climb = float(rng.uniform(-7.0, 7.0)), float(rng.uniform(0.0, 800.0)), float(rng.normal(0, 400))
        flags = [bool(b) for b in rng.integers(0, 2, 5)]
        yield TrafficReport(int(rng.integers(0, 2**33)), lat, lon, float(rng.uniform(-500.0, 3e6)), course, speed,
                            climb, "".join(chr(int(c)) for c in rng.integers(32, 127, int(rng.integers(0, 12)))),
                            int(rng.integers(0, 20)), int(rng.integers(-5, 300)), int(rng.integers(0, 2**17)),
                            *flags)  # fmt: skip
    for x in FLOATS:  # NaN and the infinities where the conversions allow them
        if math.isfinite(x) and abs(x) < 1e9:
            yield TrafficReport(7, x % 90.0, -x % 180.0, x, x, abs(x), x)
    yield TrafficReport(0, 0.0, 0.0, 0.0, 0.0, 0.0, callsign="", heading_valid=False, velocity_valid=False,
                        coords_valid=False, altitude_valid=False, callsign_valid=False)  # an all-zero payload
    yield TrafficReport(2**32 - 1, 90.0, -180.0, 9000.0, math.pi, 4.0, callsign="RUAV16\x00x", emitter_type=255)


def _same(a: object, b: object) -> bool:
    """Equal, NaN equal to NaN (dataclass equality would say NaN != NaN)."""
    return repr(a) == repr(b)


def _pymavlink_parse(frame: bytes) -> mavlink.MAVLink_message:
    mav = mavlink.MAVLink(None, 255, 0)
    (m,) = mav.parse_buffer(frame)
    return m


@pytest.mark.parametrize("kind", ["sensor", "actuator", "traffic"])
def test_packed_frames_equal_pymavlinks_and_parse_to_the_same_values(kind: str) -> None:
    rng = np.random.default_rng(7)
    values = list({"sensor": _sensors, "actuator": _commands, "traffic": _traffic}[kind](rng))
    encode = {"sensor": hil_codec.encode_sensor, "actuator": hil_codec.encode_actuator,
              "traffic": hil_codec.encode_traffic}[kind]  # fmt: skip
    for n, value in enumerate(values):
        seq, sysid, compid = n % 256, 1 + n % 250, (1, 51, 190)[n % 3]
        reference = value.to_message().pack(_mav(seq, sysid, compid))
        assert encode(value, seq, sysid, compid) == reference, value
        fast = hil_codec.decode_frame(reference, 0)
        assert fast is not None and (fast.sysid, fast.compid, fast.seq) == (sysid, compid, seq)
        assert _same(fast.value, type(value).from_message(_pymavlink_parse(reference)))
    assert any(v.reset for v in values if isinstance(v, SensorSample)) or kind != "sensor"


def test_a_bad_crc_a_signed_or_a_cut_frame_is_left_to_pymavlink() -> None:
    frame = hil_codec.encode_sensor(SensorSample(4000, (0.0, 0.0, -9.81), (0.0,) * 3, (0.2, 0.0, 0.4), 1013.25,
                                                 0.0, 20.0), 0, 1, 51)  # fmt: skip
    assert hil_codec.decode_frame(frame, 0) is not None
    flipped = bytearray(frame)
    flipped[20] ^= 0x10
    signed = bytearray(frame)
    signed[2] = hil_codec.IFLAG_SIGNED
    for bad in (bytes(flipped), bytes(signed), frame[:-1], b"\x00" + frame):
        assert hil_codec.decode_frame(bad, 0) is None


def test_the_crc_is_mavlinks() -> None:
    """CRC-16/MCRF4XX's check value, and pymavlink's own x25crc on random data."""
    assert hil_codec.x25_crc(b"123456789") == 0x6F91
    rng = np.random.default_rng(3)
    for size in (0, 1, 7, 64, 281):
        data = rng.integers(0, 256, size, dtype=np.uint8).tobytes()
        assert hil_codec.x25_crc(data) == mavlink.x25crc(data).crc


def _stream(rng: np.random.Generator) -> bytes:
    """Frames of every kind the HIL line carries, junk, corrupted and cut frames, a MAVLink 1 frame."""
    plant = _mav(0, 250, 1)
    parts: list[bytes] = []
    for k in range(600):
        t = 4000 * (k + 1)
        choice = rng.integers(0, 10)
        if choice <= 3:
            value = next(_sensors(rng))
            parts.append(hil_codec.encode_sensor(value, plant.seq, 250, 1))
        elif choice <= 5:
            command = ActuatorCommand(t, 0.1, -0.2, 0.0, 0.3, armed=True)
            parts.append(hil_codec.encode_actuator(command, plant.seq, 1, 1))
        elif choice == 6:
            parts.append(GpsFix(t, 36.1, 127.2, 50.0, (1.0, -2.0, 0.1)).to_message().pack(plant))
        elif choice == 7:
            scan = ObstacleScan(t, (10.0,) * 36 + (math.inf,) * 36, frame=ScanFrame.BODY)
            parts.append(scan.to_message().pack(plant))
        elif choice == 8:
            if rng.random() < 0.5:
                parts.append(mavlink.MAVLink_heartbeat_message(2, 0, 0, 0, 4, 3).pack(plant))
            else:
                parts.append(next(_traffic(rng)).to_message().pack(plant))
        else:
            junk = rng.integers(0, 256, int(rng.integers(1, 40)), dtype=np.uint8).tobytes()
            parts.append(junk + b"\xfd" * int(rng.integers(0, 2)))
        plant.seq = (plant.seq + 1) % 256
        if rng.random() < 0.08:  # a bit flipped somewhere in the last frame
            last = bytearray(parts[-1])
            last[int(rng.integers(0, len(last)))] ^= 1 << int(rng.integers(0, 8))
            parts[-1] = bytes(last)
        if rng.random() < 0.03:  # a frame cut short
            parts[-1] = parts[-1][: int(rng.integers(1, len(parts[-1])))]
        if rng.random() < 0.02:
            v1 = mavlink.MAVLink(None, 9, 9)
            v1.WIRE_PROTOCOL_VERSION = "1.0"
            parts.append(mavlink.MAVLink_heartbeat_message(2, 0, 0, 0, 4, 3).pack(v1, force_mavlink1=True))
    return b"".join(parts)


def _endpoint() -> tuple[MavEndpoint, int]:
    r, w = os.pipe()
    os.close(w)
    return MavEndpoint(SerialEnd(r, "test"), 1, 1), r


def _canon(x: object) -> str:
    if dataclasses.is_dataclass(x):
        return repr(x)
    return f"{x.get_type()} {sorted(x.to_dict().items())!r}"  # type: ignore[attr-defined]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_any_byte_stream_parses_as_pymavlink_alone_parses_it(seed: int) -> None:
    """Random chunking, corrupt and cut frames, junk: the same values in the same order, the same counters."""
    rng = np.random.default_rng(seed)
    data = _stream(rng)
    fast, slow = _endpoint()[0], _endpoint()[0]
    got: list[object] = []
    want: list[object] = []
    i = 0
    while i < len(data):
        n = int(rng.integers(1, 300))
        got += fast.feed_values(data[i:i + n])
        want += [CONTRACT_DECODERS.get(m.get_type(), lambda m: m)(m) for m in slow.feed(data[i:i + n])]
        i += n
    assert [_canon(x) for x in got] == [_canon(x) for x in want]
    assert fast.stats == slow.stats
    kinds = {type(x).__name__ for x in got}
    assert {"SensorSample", "ActuatorCommand", "GpsFix", "ObstacleScan", "TrafficReport"} <= kinds
    assert slow.stats.crc_errors > 0 and slow.stats.junk_bytes > 0, "the stream tried the parser's error paths"


def test_sending_writes_what_pymavlink_would_in_one_write() -> None:
    """Through a pipe: send_values writes the frames pymavlink packs, in order, sequence numbers counting on."""
    r, w = os.pipe()
    sender = MavEndpoint(SerialEnd(w, "w"), 250, 1)
    values = [SensorSample(4000, (0.0, 0.0, -9.81), (0.0,) * 3, (0.2, 0.0, 0.4), 1013.25, 0.0, 20.0, reset=True),
              GpsFix(4000, 36.1, 127.2, 50.0, (1.0, -2.0, 0.1)), ActuatorCommand(4000, 0.5, armed=True),
              TrafficReport(2, 36.1, 127.2, 60.0, 1.0, 4.0, callsign="RUAV2")]  # fmt: skip
    assert sender.send_values(values) and sender.send_value(values[0])
    data = os.read(r, 4096)
    assert data == b"".join(v.to_message().pack(_mav(seq, 250, 1)) for seq, v in enumerate([*values, values[0]]))
    assert sender.stats.frames_tx == 5 and sender.stats.bytes_tx == len(data)
    os.close(r)
    os.close(w)
