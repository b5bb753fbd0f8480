"""A fast path for the two messages of every lockstep step: HIL_SENSOR (plant -> FCC) and HIL_ACTUATOR_CONTROLS;
and for ADSB_VEHICLE, whose count grows as the square of the vehicles' (each RUAV is every other one's traffic).

Each vehicle-step packs and parses one of each on both sides; through pymavlink that is about a quarter of each
process's CPU (docs/scale.md, "Where the time goes"), most of it in pymavlink's per-byte CRC and per-byte parser.
Here a frame is packed with the message's own ``struct`` (pymavlink's ``unpacker``), framed as MAVLink 2 does
(trailing zeros of the payload trimmed) and checksummed in C (``binascii.crc_hqx`` over bit-reversed bytes is
MAVLink's reflected X.25 CRC). pymavlink stays the reference: a frame packed here equals pymavlink's byte for
byte, and a frame parsed here gives the values pymavlink's parser gives (tests/hil_bridge/test_hil_codec.py, on
random values, the reset bit, NaN, infinities and every field's extremes).

Only unsigned MAVLink 2 frames of these three ids, whole and with a good CRC, take the fast path; ``MavEndpoint``
hands everything else to pymavlink's parser (``hil_bridge/endpoint.py``).
"""

from __future__ import annotations

import binascii
import struct
from collections.abc import Callable
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.contract import (
    ACTUATOR_FLAG_LOCKSTEP,
    FIELD_RESET,
    MODE_FLAG_ARMED,
    ActuatorCommand,
    SensorSample,
    TrafficReport,
    _f32,
)
from hil_bridge.runtime import slots_constructor

MAGIC_V2 = 0xFD
HEADER_LEN = 10  # magic, len, incompat, compat, seq, sysid, compid, msgid (3 bytes)
FRAME_OVERHEAD = HEADER_LEN + 2  # header and CRC
IFLAG_SIGNED = mavlink.MAVLINK_IFLAG_SIGNED
SIGNATURE_LEN = 13

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_REV8 = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))

_SENSOR = mavlink.MAVLink_hil_sensor_message
_ACTUATOR = mavlink.MAVLink_hil_actuator_controls_message
# The wire order these functions are written for; a dialect that changed it must fail here, not mis-pack.
assert _SENSOR.unpacker.format == "<QfffffffffffffIB", _SENSOR.unpacker.format
assert _ACTUATOR.unpacker.format == "<QQ16fB", _ACTUATOR.unpacker.format
_SENSOR_SIZE = _SENSOR.unpacker.size
_ACTUATOR_SIZE = _ACTUATOR.unpacker.size
_ADSB = mavlink.MAVLink_adsb_vehicle_message
assert _ADSB.unpacker.format == "<IiiiHHhHHB9sBB", _ADSB.unpacker.format
assert _ADSB.fieldnames == ["ICAO_address", "lat", "lon", "altitude_type", "altitude", "heading", "hor_velocity",
                            "ver_velocity", "callsign", "emitter_type", "tslc", "flags", "squawk"], _ADSB.fieldnames


def x25_crc(data: bytes | bytearray, crc: int = 0xFFFF) -> int:
    """MAVLink's checksum (CRC-16/MCRF4XX: the X.25 CRC, reflected) of ``data``, continuing from ``crc``."""
    c = binascii.crc_hqx(data.translate(_REV8), _REV8[crc & 0xFF] << 8 | _REV8[crc >> 8])
    return _REV8[c & 0xFF] << 8 | _REV8[c >> 8]


def frame(msg_id: int, crc_extra: int, payload: bytes, seq: int, sysid: int, compid: int) -> bytes:
    """An unsigned MAVLink 2 frame of a packed payload, its trailing zeros trimmed (one byte at least)."""
    body = payload.rstrip(b"\x00") or payload[:1]
    header = _HEADER.pack(MAGIC_V2, len(body), 0, 0, seq, sysid, compid, msg_id & 0xFFFF, msg_id >> 16)
    crc = x25_crc(header[1:] + body + bytes((crc_extra,)))
    return header + body + _CRC.pack(crc)


def encode_sensor(s: SensorSample, seq: int, sysid: int, compid: int) -> bytes:
    """HIL_SENSOR as ``SensorSample.to_message().pack()`` packs it."""
    flags = (s.fields_updated & ~FIELD_RESET) | (FIELD_RESET if s.reset else 0)
    ax, ay, az = s.accel_frd_m_s2
    gx, gy, gz = s.gyro_frd_rad_s
    mx, my, mz = s.mag_frd_gauss
    payload = _SENSOR.unpacker.pack(
        s.time_usec, _f32(ax), _f32(ay), _f32(az), _f32(gx), _f32(gy), _f32(gz), _f32(mx), _f32(my), _f32(mz),
        _f32(s.abs_pressure_hpa), _f32(s.diff_pressure_hpa), _f32(s.pressure_alt_m), _f32(s.temperature_degc),
        flags, s.sensor_id,
    )  # fmt: skip
    return frame(_SENSOR.id, _SENSOR.crc_extra, payload, seq, sysid, compid)


def encode_actuator(c: ActuatorCommand, seq: int, sysid: int, compid: int) -> bytes:
    """HIL_ACTUATOR_CONTROLS as ``ActuatorCommand.to_message().pack()`` packs it (channels 4-15 zero)."""
    payload = _ACTUATOR.unpacker.pack(
        c.time_usec, ACTUATOR_FLAG_LOCKSTEP if c.lockstep else 0,
        _f32(c.lateral_cyclic), _f32(c.longitudinal_cyclic), _f32(c.tail_pitch), _f32(c.collective),
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        MODE_FLAG_ARMED if c.armed else 0,
    )  # fmt: skip
    return frame(_ACTUATOR.id, _ACTUATOR.crc_extra, payload, seq, sysid, compid)


def encode_traffic(r: TrafficReport, seq: int, sysid: int, compid: int) -> bytes:
    """ADSB_VEHICLE as ``TrafficReport.to_message().pack()`` packs it (the same fields, in wire order)."""
    icao, lat, lon, alt_type, alt, heading, hor_v, ver_v, callsign, emitter, tslc, flags, squawk = r.wire_fields()
    payload = _ADSB.unpacker.pack(icao, lat, lon, alt, heading, hor_v, ver_v, flags, squawk, alt_type, callsign,
                                  emitter, tslc)  # fmt: skip
    return frame(_ADSB.id, _ADSB.crc_extra, payload, seq, sysid, compid)


# Built through their slots (hil_bridge.runtime.slots_constructor): a frozen dataclass's __init__ was half the cost
# of a decode at 250 Hz a vehicle. The values are the same (tests compare them with from_message's).
_new_sensor = slots_constructor(SensorSample)
_new_actuator = slots_constructor(ActuatorCommand)


def _decode_sensor(payload: bytes) -> SensorSample:
    (t, ax, ay, az, gx, gy, gz, mx, my, mz, abs_p, diff_p, p_alt, temp, flags,
     sensor_id) = _SENSOR.unpacker.unpack(payload)  # fmt: skip
    return _new_sensor(t, (ax, ay, az), (gx, gy, gz), (mx, my, mz), abs_p, p_alt, temp, diff_p, flags & ~FIELD_RESET,
                       bool(flags & FIELD_RESET), sensor_id)  # fmt: skip


def _decode_actuator(payload: bytes) -> ActuatorCommand:
    t, flags, c0, c1, c2, c3, *_, mode = _ACTUATOR.unpacker.unpack(payload)
    return _new_actuator(t, c0, c1, c2, c3, bool(mode & MODE_FLAG_ARMED), bool(flags & ACTUATOR_FLAG_LOCKSTEP))


def _decode_traffic(payload: bytes) -> TrafficReport:
    icao, lat, lon, alt, heading, hor_v, ver_v, flags, squawk, _, callsign, emitter, tslc = _ADSB.unpacker.unpack(
        payload)  # fmt: skip
    text = callsign.split(b"\x00", 1)[0].decode("ascii", errors="replace")  # as pymavlink's message __init__ does
    return TrafficReport.from_wire(icao, lat, lon, alt, heading, hor_v, ver_v, text, emitter, tslc, flags, squawk)


FastValue = SensorSample | ActuatorCommand | TrafficReport
# msg id -> (CRC extra as one byte, full payload size, decoder)
FAST_DECODERS: dict[int, tuple[bytes, int, Callable[[bytes], FastValue]]] = {
    _SENSOR.id: (bytes((_SENSOR.crc_extra,)), _SENSOR_SIZE, _decode_sensor),
    _ACTUATOR.id: (bytes((_ACTUATOR.crc_extra,)), _ACTUATOR_SIZE, _decode_actuator),
    _ADSB.id: (bytes((_ADSB.crc_extra,)), _ADSB.unpacker.size, _decode_traffic),
}


class FastFrame(NamedTuple):
    """A frame the fast path parsed: its value, and its sender and sequence number (for the link's counters)."""

    value: FastValue
    sysid: int
    compid: int
    seq: int


def decode_frame(buf: bytes | bytearray, start: int) -> FastFrame | None:
    """The fast message whose whole, unsigned, CRC-valid MAVLink 2 frame starts at ``buf[start]``; None when the
    frame there is anything else (pymavlink's to parse)."""
    if len(buf) - start < FRAME_OVERHEAD or buf[start] != MAGIC_V2 or buf[start + 2] != 0:
        return None
    fast = FAST_DECODERS.get(buf[start + 7] | buf[start + 8] << 8 | buf[start + 9] << 16)
    if fast is None:
        return None
    plen = buf[start + 1]
    end = start + HEADER_LEN + plen
    if end + 2 > len(buf):
        return None
    crc_extra, size, decode = fast
    if x25_crc(buf[start + 1:end] + crc_extra) != buf[end] | buf[end + 1] << 8:
        return None
    payload = buf[start + HEADER_LEN:end]
    if plen != size:  # MAVLink 2 trimmed its trailing zeros (or a longer payload: only the known fields count)
        payload = bytes(payload[:size]) + bytes(max(0, size - plen))
    return FastFrame(decode(payload), buf[start + 5], buf[start + 6], buf[start + 4])


def frame_length(buf: bytes | bytearray, start: int) -> int | None:
    """The length of the MAVLink 2 frame whose header starts at ``buf[start]`` (None: the header is not all there)."""
    if len(buf) - start < HEADER_LEN:
        return None
    return FRAME_OVERHEAD + buf[start + 1] + (SIGNATURE_LEN if buf[start + 2] & IFLAG_SIGNED else 0)
