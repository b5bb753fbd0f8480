"""MAVLink 2 message signing on the FCC's GCS links: the key, what is accepted unsigned, persisted timestamps.

Once a key is set (``ruav-fcc --signing-key FILE``) every link signs what it sends, and a message that arrives
unsigned or badly signed is dropped and counted, except HEARTBEAT and RADIO_STATUS (what PX4 and the devguide let
through, so a GCS without the key still sees the vehicle). The signing itself is pymavlink's (``setup_signing``);
two things are added here:

* **Persisted timestamps.** The devguide wants a signed stream's timestamps to keep increasing across restarts, or
  a message recorded before a restart can be replayed after it (pymavlink accepts a new stream up to a minute old).
  The last timestamp of every incoming stream ``(link id, sysid, compid)`` and our own outgoing one are written
  to ``KEYFILE.timestamps`` (JSON) at most once a second while they change and on close, and read back at start;
  all links share one table of streams, so a message accepted on one link cannot be replayed on another.
  What is not yet written when the process dies (at most the last second) stays replayable once.
* **Signature before timestamp.** pymavlink 2.4.50's ``check_signature`` records a stream's timestamp before it
  checks the signature, so one forged frame with a far-future timestamp would lock the real GCS out; the check
  installed here verifies the signature first and only then advances the stream.

Key file: 32 raw bytes, or 64 hexadecimal digits, or a passphrase (any other text; the key is its SHA-256, as
MAVProxy's ``signing setup PASSPHRASE`` derives it), so the same passphrase works in MAVProxy and ``ruav-gcs``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import struct
import time
from pathlib import Path
from types import MethodType
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

UNSIGNED_ALLOWED = frozenset({mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RADIO_STATUS})
SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01T00:00:00Z; timestamps count 10 us units from here
TICKS_PER_S = 100_000
SAVE_EVERY_S = 1.0
NEW_STREAM_WINDOW_TICKS = 6000 * 1000  # pymavlink's: a new stream may start at most a minute behind our clock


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


def _allow_unsigned(_mav: Any, msg_id: int) -> bool:
    return msg_id in UNSIGNED_ALLOWED


def _check_signature(self: Any, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
    """pymavlink's check, with the signature verified before the stream's timestamp may move."""
    signing = self.signing
    h = hashlib.new("sha256")
    h.update(signing.secret_key)
    h.update(msgbuf[:-6])
    if h.digest()[:6] != bytes(msgbuf[-6:]):
        return False
    link_id = msgbuf[-13]
    tlow, thigh = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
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


class LinkSigning:
    """The key and the timestamp table of all of one FCC's links."""

    def __init__(self, key: bytes, state_path: Path | None) -> None:
        self.key = key
        self.state_path = state_path
        self.streams: dict[tuple[int, int, int], int] = {}
        self.outgoing = 0
        self._saved: tuple[int, dict[tuple[int, int, int], int]] | None = None
        self._last_save_s = -1e9
        self.load_warning: str | None = None
        if state_path is not None and state_path.exists():
            self._load(state_path)

    @classmethod
    def from_key_file(cls, key_path: Path) -> LinkSigning:
        return cls(load_key(key_path), state_path_for(key_path))

    def _load(self, path: Path) -> None:
        try:
            data = json.loads(path.read_text())
            self.outgoing = int(data.get("timestamp", 0))
            for k, v in data.get("streams", {}).items():
                link_id, sysid, compid = (int(x) for x in k.split(","))
                self.streams[(link_id, sysid, compid)] = int(v)
        except (OSError, ValueError, AttributeError, TypeError) as exc:
            # A damaged file must not keep the vehicle from starting; say so (the node prints it).
            self.load_warning = f"{path}: signing timestamps unreadable ({exc}); starting from the clock"
            self.streams.clear()
        self._saved = (self.outgoing, dict(self.streams))

    def attach(self, conn: Any, link_id: int) -> None:
        """Sign what ``conn`` sends; drop what arrives unsigned or badly signed (bar UNSIGNED_ALLOWED)."""
        initial = max(timestamp_now(), self.outgoing + 1)
        conn.setup_signing(self.key, sign_outgoing=True, allow_unsigned_callback=_allow_unsigned,
                           initial_timestamp=initial, link_id=link_id & 0xFF)  # fmt: skip
        conn.mav.signing.stream_timestamps = self.streams  # one table for all links
        conn.mav.check_signature = MethodType(_check_signature, conn.mav)

    def maybe_save(self, conns: list[Any], now_s: float) -> None:
        if now_s - self._last_save_s >= SAVE_EVERY_S:
            self._last_save_s = now_s
            self.save(conns)

    def save(self, conns: list[Any]) -> None:
        if self.state_path is None:
            return
        self.outgoing = max([self.outgoing, *(c.mav.signing.timestamp for c in conns)])
        if self._saved == (self.outgoing, self.streams):
            return
        data = {
            "version": 1,
            "timestamp": self.outgoing,
            "streams": {f"{a},{b},{c}": v for (a, b, c), v in sorted(self.streams.items())},
        }
        tmp = self.state_path.with_name(self.state_path.name + ".tmp")
        try:
            tmp.write_text(json.dumps(data, indent=1) + "\n")
            os.replace(tmp, self.state_path)
        except OSError:
            return  # a read-only directory: signing still works, only without persistence
        self._saved = (self.outgoing, dict(self.streams))


def state_path_for(key_path: Path) -> Path:
    return key_path.with_name(key_path.name + ".timestamps")
