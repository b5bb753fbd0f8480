"""MAVLink 2 signing keys for ``connect(..., signing_key=...)`` and ``ruav-gcs --signing-key FILE``.

A key file holds 32 raw bytes, or 64 hexadecimal digits, or a passphrase (any other text: the key is its SHA-256,
as MAVProxy's ``signing setup PASSPHRASE`` derives it), the same rules as ``ruav-fcc --signing-key``. With a key,
what a link sends is signed and what arrives unsigned or badly signed is dropped, HEARTBEAT and RADIO_STATUS
excepted (so vehicles are still seen). The timestamps are pymavlink's: the wall clock at connection, then one
tick per message.
"""

from __future__ import annotations

import contextlib
import hashlib
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from gcs.errors import GcsError

UNSIGNED_ALLOWED = frozenset({mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RADIO_STATUS})


class SigningKeyError(GcsError):
    """A key file that cannot be read or holds no key."""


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
