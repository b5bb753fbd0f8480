"""MAVLink 2 signing keys for ``connect(..., signing_key=...)`` and ``ruav-gcs --signing-key FILE``.

The key file's forms (32 raw bytes, 64 hexadecimal digits, or a passphrase whose SHA-256 is the key, as MAVProxy's
``signing setup PASSPHRASE`` derives it), what is accepted unsigned (HEARTBEAT and RADIO_STATUS, so vehicles are
still seen) and the signature check (the signature verified before a stream's timestamp may move, so a forged
frame cannot lock a vehicle's stream out) are the shared MAVLink policy's (``hil_bridge.mavlink_policy``), the same
as ``ruav-fcc --signing-key``. The outgoing timestamps are pymavlink's: the wall clock at connection, then one tick
per message.
"""

from __future__ import annotations

from pathlib import Path

from gcs.errors import GcsError
from hil_bridge import mavlink_policy


class SigningKeyError(GcsError, mavlink_policy.SigningKeyError):
    """A key file that cannot be read or holds no key."""


def load_key(path: Path) -> bytes:
    try:
        return mavlink_policy.load_key(path)
    except mavlink_policy.SigningKeyError as exc:
        raise SigningKeyError(str(exc)) from exc.__cause__
