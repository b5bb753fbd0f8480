"""FlightGear's multiplayer position message (FlightGear's ``src/MultiPlayer/mpmessages.hxx``), XDR-encoded.

A ``T_MsgHdr`` (32 bytes) then a ``T_PositionMsg`` (200 bytes) then properties, big-endian as XDR wants:

    header   magic 0x46474653 "FGFS", version 0x00010001, msg id 7 (POS_DATA_ID), total length,
             reply address 0, reply port 0, callsign (8 bytes, NUL-padded)
    position model path (96 bytes, NUL-padded), time and lag (doubles, s), ECEF position (3 doubles, m),
             orientation (3 floats: the body-to-ECEF rotation as angle times axis, rad), linear velocity (body
             axes, m/s), angular velocity (body axes, rad/s), linear and angular acceleration (3 floats each,
             sent as 0 as FlightGear itself does), pad (uint32 0: version-1 properties follow)
    property id 800 "rotors/main/rpm" (uint32) then its value (float)

FlightGear draws each callsign as one multiplayer aircraft with the model at that path under its FG_ROOT.
"""

from __future__ import annotations

import math
import struct

from plant.dynamics.state import Quat
from plant.flightgear.pose import FlightGearPose

MSG_MAGIC = 0x46474653  # "FGFS"
PROTO_VER = 0x00010001  # 1.1
POS_DATA_ID = 7
MAX_CALLSIGN_LEN = 8  # with its NUL
MAX_MODEL_NAME_LEN = 96  # with its NUL
PROP_ROTOR_MAIN_RPM = 800  # "rotors/main/rpm" in FlightGear's property id list

HEADER_STRUCT = struct.Struct(">6I8s")  # 32 bytes
POSITION_STRUCT = struct.Struct(">96s2d3d3f3f3f3f3fI")  # 200 bytes
FLOAT_PROPERTY_STRUCT = struct.Struct(">If")

WGS84_A_M = 6_378_137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def geodetic_to_ecef(lat_rad: float, lon_rad: float, alt_m: float) -> tuple[float, float, float]:
    """WGS-84 earth-centred, earth-fixed coordinates (m) of a geodetic point."""
    sl, cl = math.sin(lat_rad), math.cos(lat_rad)
    n = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * sl * sl)
    return ((n + alt_m) * cl * math.cos(lon_rad), (n + alt_m) * cl * math.sin(lon_rad),
            (n * (1.0 - WGS84_E2) + alt_m) * sl)  # fmt: skip


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product a * b (scalar first): the rotation b, then a."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)  # fmt: skip


def ned_to_ecef_quat(lat_rad: float, lon_rad: float) -> Quat:
    """The rotation taking the local NED axes at (lat, lon) onto ECEF axes: about z by lon, then y by -(lat + 90 deg).

    The same rotation as SimGear's SGQuat::fromLonLatRad, which FlightGear composes with the body attitude.
    """
    hz = 0.5 * lon_rad
    hy = -0.25 * math.pi - 0.5 * lat_rad
    cz, sz, cy, sy = math.cos(hz), math.sin(hz), math.cos(hy), math.sin(hy)
    return (cz * cy, -sz * sy, cz * sy, sz * cy)


def angle_axis(q: Quat) -> tuple[float, float, float]:
    """A rotation quaternion as its axis scaled by its angle (rad), as SimGear's getAngleAxis gives it."""
    norm = math.sqrt(sum(c * c for c in q))
    if norm <= 1e-30:
        return (0.0, 0.0, 0.0)
    w, x, y, z = (c / norm for c in q)
    half = math.acos(max(-1.0, min(1.0, w)))
    s = math.sin(half)
    if abs(s) <= 1e-30:
        return (0.0, 0.0, 0.0)
    k = 2.0 * half / s
    return (k * x, k * y, k * z)


def orientation_ecef(pose: FlightGearPose) -> tuple[float, float, float]:
    """The body-to-ECEF orientation of a pose as angle-axis."""
    return angle_axis(quat_multiply(ned_to_ecef_quat(pose.lat_rad, pose.lon_rad), pose.attitude_q))


def _fixed_ascii(text: str, size: int, what: str) -> bytes:
    raw = text.encode("ascii")  # UnicodeEncodeError (a ValueError) for non-ASCII
    if len(raw) >= size or b"\0" in raw:
        raise ValueError(f"{what} {text!r}: at most {size - 1} ASCII characters")
    return raw.ljust(size, b"\0")


def check_model_path(path: str) -> str:
    """The path if it fits the message's Model field, else a ValueError with a one-line message."""
    if not (path and path.isascii() and len(path) < MAX_MODEL_NAME_LEN and "\0" not in path):
        raise ValueError(f"{path!r}: the model path must be 1-{MAX_MODEL_NAME_LEN - 1} ASCII characters")
    return path


def callsign_for(sysid: int) -> str:
    return f"RUAV{sysid}"


def pack_position(pose: FlightGearPose, callsign: str, model_path: str, time_s: float, lag_s: float) -> bytes:
    """The multiplayer position message of one vehicle; `time_s` is the sender's clock (it must keep advancing)."""
    body = POSITION_STRUCT.pack(
        _fixed_ascii(model_path, MAX_MODEL_NAME_LEN, "model path"),
        time_s, lag_s,
        *geodetic_to_ecef(pose.lat_rad, pose.lon_rad, pose.alt_msl_m),
        *orientation_ecef(pose),
        *pose.velocity_body_frd_m_s,
        *pose.body_rates_frd_rad_s,
        0.0, 0.0, 0.0,
        0.0, 0.0, 0.0,
        0,
    )  # fmt: skip
    props = FLOAT_PROPERTY_STRUCT.pack(PROP_ROTOR_MAIN_RPM, pose.rotor_rpm)
    length = HEADER_STRUCT.size + len(body) + len(props)
    header = HEADER_STRUCT.pack(MSG_MAGIC, PROTO_VER, POS_DATA_ID, length, 0, 0,
                                _fixed_ascii(callsign, MAX_CALLSIGN_LEN, "callsign"))  # fmt: skip
    return header + body + props
