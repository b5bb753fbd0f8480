"""MAVLink 2 message signing on the FCC's GCS links: the key, what is accepted unsigned, persisted timestamps.

Once a key is set (``ruav-fcc --signing-key FILE``) every link signs what it sends, and a message that arrives
unsigned or badly signed is dropped and counted, except HEARTBEAT and RADIO_STATUS (what PX4 and the devguide let
through, so a GCS without the key still sees the vehicle). The signing itself is pymavlink's (``setup_signing``);
two things are added here:

* **Persisted timestamps.** The devguide wants a signed stream's timestamps to keep increasing across restarts, or
  a message recorded before a restart can be replayed after it (pymavlink accepts a new stream up to a minute old).
  The last timestamp of every incoming stream ``(link id, sysid, compid)`` and our own outgoing one are written
  to ``KEYFILE.timestamps`` (JSON) at most once a second while they change and on close, and read back at start;
  the control loop only takes the snapshot, a ``BackgroundWriter`` (``fcc/gcs_link/persist.py``) writes it;
  all links share one table of streams, so a message accepted on one link cannot be replayed on another.
  What is not yet written when the process dies (at most the last second) stays replayable once.
* **Signature before timestamp**, the key file's forms and what is accepted unsigned are the shared policy's
  (``hil_bridge.mavlink_policy``, which the gcs library uses too).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from fcc.gcs_link.persist import BackgroundWriter, write_atomically
from hil_bridge.mavlink_policy import SigningKeyError, install_signing, load_key, timestamp_now

__all__ = ["LinkSigning", "SigningKeyError", "load_key", "state_path_for"]

SAVE_EVERY_S = 1.0


class LinkSigning:
    """The key and the timestamp table of all of one FCC's links."""

    def __init__(self, key: bytes, state_path: Path | None, writer: BackgroundWriter | None = None) -> None:
        self.key = key
        self.state_path = state_path
        self.writer = writer  # None: written at once (the caller is not the control loop)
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
        install_signing(conn, self.key, link_id=link_id, initial_timestamp=initial, streams=self.streams)  # one table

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
        text = json.dumps(data, indent=1) + "\n"
        if self.writer is not None:
            self.writer.submit(self.state_path, text)
        else:
            try:
                write_atomically(self.state_path, text)
            except OSError:
                return  # a read-only directory: signing still works, only without persistence
        self._saved = (self.outgoing, dict(self.streams))


def state_path_for(key_path: Path) -> Path:
    return key_path.with_name(key_path.name + ".timestamps")
