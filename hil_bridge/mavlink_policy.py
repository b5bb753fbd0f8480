"""The MAVLink policy every process shares: dialect, version, signing, the flight-mode table, mission frames.

The FCC and the ``gcs`` library both import this module (docs/architecture.md), so what one side sends the other
reads the same way. It imports pymavlink and the standard library only.

* **Dialect and version.** ``common``, MAVLink 2: ``MAVLINK20`` is set here, once, before anything imports
  ``pymavlink.mavutil`` (which reads it on import): the mission types, signing and the extension fields need v2.
* **Signing.** A key file holds 32 raw bytes, or 64 hexadecimal digits, or a passphrase (any other text; the key
  is its SHA-256, as MAVProxy's ``signing setup PASSPHRASE`` derives it). With a key, what a link sends is signed
  and what arrives unsigned or badly signed is dropped, except HEARTBEAT and RADIO_STATUS (what PX4 and the
  devguide let through, so a GCS without the key still sees the vehicle). pymavlink's ``setup_signing`` does the
  signing; ``install_signing`` replaces its ``check_signature``: pymavlink 2.4.50's records a stream's timestamp
  before it verifies the signature, so one forged frame with a far-future timestamp would lock the real sender out
  of the link. The check here verifies the signature first and only then advances the stream.
* **Modes.** ``FlightMode``: the vehicle's modes as HEARTBEAT.custom_mode carries them (with
  MAV_MODE_FLAG_CUSTOM_MODE_ENABLED in base_mode) and MAV_CMD_DO_SET_MODE's param2 sets them.
* **Mission frames.** Which MAV_FRAMEs carry latitude/longitude, which carry a height above home or above terrain.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import struct
import time
from enum import IntEnum
from pathlib import Path
from types import MethodType
from typing import Any

os.environ["MAVLINK20"] = "1"  # before pymavlink.mavutil is imported anywhere in the process
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

DIALECT = "common"


def mavlink_connection(device: str, **kwargs: Any) -> Any:
    """``pymavlink.mavutil.mavlink_connection`` in this policy's dialect (MAVLink 2): every GCS-facing link of the
    FCC and of the gcs library is opened here."""
    from pymavlink import mavutil  # imported when a link is opened: the mode table's users need no mavutil

    return mavutil.mavlink_connection(device, dialect=DIALECT, **kwargs)

# --- signing ---------------------------------------------------------------------------------------------------

UNSIGNED_ALLOWED = frozenset({mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RADIO_STATUS})
SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01T00:00:00Z; timestamps count 10 us units from here
TICKS_PER_S = 100_000
NEW_STREAM_WINDOW_TICKS = 6000 * 1000  # pymavlink's: a new stream may start at most a minute behind our clock
_STAMP = struct.Struct("<IH")


class SigningKeyError(ValueError):
    """A key file that cannot be read or holds no usable key; the message is one line that names it."""


def load_key(path: Path) -> bytes:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"{path}: cannot read the signing key ({exc.strerror or exc})") from exc
    if len(raw) == 32:
        return raw
    text = raw.decode("utf-8", "replace").strip()
    if not text:
        raise SigningKeyError(f"{path}: the signing key file is empty")
    if len(text) == 64:
        with contextlib.suppress(ValueError):
            return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()


def timestamp_now() -> int:
    """The signing clock: 10 us units since 2015-01-01, from the wall clock."""
    return int((max(time.time(), SIGNING_EPOCH_UNIX_S) - SIGNING_EPOCH_UNIX_S) * TICKS_PER_S)


def allow_unsigned(_mav: Any, msg_id: int) -> bool:
    return msg_id in UNSIGNED_ALLOWED


def check_signature(self: Any, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
    """pymavlink's check (a bound method of a ``MAVLink``), with the signature verified before the stream's
    timestamp may move."""
    signing = self.signing
    h = hashlib.new("sha256")
    h.update(signing.secret_key)
    h.update(msgbuf[:-6])
    if h.digest()[:6] != bytes(msgbuf[-6:]):
        return False
    link_id = msgbuf[-13]
    tlow, thigh = _STAMP.unpack(bytes(msgbuf[-12:-6]))
    stamp = tlow + (thigh << 32)
    key = (link_id, src_system, src_component)
    last = signing.stream_timestamps.get(key)
    if last is not None:
        if stamp <= last:
            return False  # a replay, or a stream that went back in time
    elif stamp + NEW_STREAM_WINDOW_TICKS < signing.timestamp:
        return False  # a new stream that starts too far in the past
    signing.stream_timestamps[key] = stamp
    signing.timestamp = max(signing.timestamp, stamp)
    return True


def install_signing(conn: Any, key: bytes, *, link_id: int | None = None, initial_timestamp: int | None = None,
                    streams: dict[tuple[int, int, int], int] | None = None) -> None:  # fmt: skip
    """Sign what the mavutil connection ``conn`` sends; drop what arrives unsigned (bar UNSIGNED_ALLOWED) or badly
    signed. ``streams``: a table of incoming streams' last timestamps to share (between links, across restarts);
    ``link_id`` and ``initial_timestamp`` default to pymavlink's (a per-process counter, the wall clock)."""
    link = None if link_id is None else link_id & 0xFF
    conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=allow_unsigned,
                       initial_timestamp=initial_timestamp, link_id=link)  # fmt: skip
    if streams is not None:
        conn.mav.signing.stream_timestamps = streams
    conn.mav.check_signature = MethodType(check_signature, conn.mav)


# --- modes -----------------------------------------------------------------------------------------------------


class FlightMode(IntEnum):
    """The vehicle's modes; the value is HEARTBEAT.custom_mode (docs/fcc.md, "Modes")."""

    STANDBY = 1
    TAKEOFF = 2
    MISSION = 3
    HOLD = 4
    RTL = 5
    LAND = 6


# --- mission frames --------------------------------------------------------------------------------------------

# Frames whose z is relative to home rather than above mean sea level.
RELATIVE_ALT_FRAMES = frozenset({mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
# Frames whose z is above the terrain: flying them needs a terrain model (the FCC has none and refuses them).
TERRAIN_FRAMES = frozenset({mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})
# Frames whose x, y are latitude and longitude.
GLOBAL_FRAMES = frozenset({
    mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT, *RELATIVE_ALT_FRAMES, *TERRAIN_FRAMES,
})  # fmt: skip
LOCAL_FRAMES = frozenset({
    mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_ENU, mavlink.MAV_FRAME_LOCAL_OFFSET_NED,
    mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED, mavlink.MAV_FRAME_BODY_FRD,
    mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_LOCAL_FLU,
})  # fmt: skip
