"""A MAVLink 2 endpoint over one serial line: one reader for every message type, a sender, link statistics.

``poll`` reads all the bytes the line holds and returns every complete, valid message in arrival order, so no
message type is lost the way a ``recv_match(type=...)`` loop loses the others. Corrupt or truncated frames, junk
between frames and messages outside the dialect are counted in ``stats`` and never handed on.

``poll_values`` does the same but hands the HIL contract's messages on as their typed values (``SensorSample``,
``ActuatorCommand``, ...) and everything else as pymavlink messages; the two messages of every lockstep step take
the fast path of ``hil_bridge.hil_codec`` there, as ``send_values``/``send_value`` do when sending. pymavlink
parses every other byte, and the fast path only ever takes a frame where pymavlink's own parser stands between
frames, so the two paths give the same values and the same counters on any byte stream (tests).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge import hil_codec
from hil_bridge.contract import (
    ActuatorCommand,
    GpsFix,
    HilValue,
    ObstacleScan,
    SensorSample,
    TrafficReport,
)
from hil_bridge.serial_line import SerialEnd

# The HIL contract's messages, decoded into their typed values by ``poll_values``.
CONTRACT_DECODERS = {
    "HIL_SENSOR": SensorSample.from_message,
    "HIL_GPS": GpsFix.from_message,
    "OBSTACLE_DISTANCE": ObstacleScan.from_message,
    "ADSB_VEHICLE": TrafficReport.from_message,
    "HIL_ACTUATOR_CONTROLS": ActuatorCommand.from_message,
}
_MAGIC_V2 = bytes((hil_codec.MAGIC_V2,))


@dataclass
class LinkStats:
    """Counters of one end of a link (MAVLink frames and bytes as they crossed this end)."""

    frames_rx: int = 0
    frames_tx: int = 0
    bytes_rx: int = 0
    bytes_tx: int = 0
    crc_errors: int = 0  # frames whose checksum failed: corrupted on the line
    bad_frames: int = 0  # other undecodable frames (bad length, flags, payload)
    junk_bytes: int = 0  # bytes skipped while looking for a frame start
    unknown_msgids: int = 0  # well-formed frames of ids outside the dialect (their CRC cannot be checked)
    seq_gaps: int = 0  # frames missing by their sender's sequence numbers: lost on the way
    tx_dropped: int = 0  # frames this end could not send because the line was backed up

    def as_dict(self) -> dict[str, int]:
        return asdict(self)

    def summary(self) -> str:
        return (
            f"rx {self.frames_rx} frames/{self.bytes_rx} B, tx {self.frames_tx} frames/{self.bytes_tx} B, "
            f"crc errors {self.crc_errors}, bad {self.bad_frames}, junk {self.junk_bytes} B, "
            f"unknown ids {self.unknown_msgids}, seq gaps {self.seq_gaps}, tx dropped {self.tx_dropped}"
        )


class MavEndpoint:
    """MAVLink 2 framing on a ``SerialEnd``, as system ``source_system``/``source_component``."""

    def __init__(self, line: SerialEnd, source_system: int, source_component: int) -> None:
        self.line = line
        self.mav = mavlink.MAVLink(None, source_system, source_component)
        self.mav.robust_parsing = True  # corrupt input becomes MAVLink_bad_data, not an exception
        self.stats = LinkStats()
        self._last_seq: dict[tuple[int, int], int] = {}
        self._held = b""  # the start of a frame whose rest has not arrived (poll_values)

    @property
    def name(self) -> str:
        return self.line.name

    def fileno(self) -> int:
        return self.line.fileno()

    def send(self, msg: mavlink.MAVLink_message) -> bool:
        """Pack and send one message; False when the line was backed up and the frame was dropped."""
        frame = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return self._write([frame])

    def _fast_frame(self, value: HilValue) -> bytes | None:
        """The value's frame by the fast path, or None when pymavlink must pack it (another type, or signing)."""
        if self.mav.signing.sign_outgoing:
            return None
        mav = self.mav
        if isinstance(value, SensorSample):
            return hil_codec.encode_sensor(value, mav.seq, mav.srcSystem, mav.srcComponent)
        if isinstance(value, ActuatorCommand):
            return hil_codec.encode_actuator(value, mav.seq, mav.srcSystem, mav.srcComponent)
        if isinstance(value, TrafficReport):
            return hil_codec.encode_traffic(value, mav.seq, mav.srcSystem, mav.srcComponent)
        return None

    def _frame_of(self, value: HilValue) -> bytes:
        frame = self._fast_frame(value)
        if frame is None:
            frame = value.to_message().pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return frame

    def send_value(self, value: HilValue) -> bool:
        """Pack and send one contract value; False when the line was backed up and the frame was dropped."""
        return self._write([self._frame_of(value)])

    def send_values(self, values: Sequence[HilValue]) -> bool:
        """Pack every value as its own frame and hand them to the line in one write (one system call a step).

        False when the line was backed up and the frames were dropped (all of them: never a part of the batch).
        """
        return self._write([self._frame_of(value) for value in values])

    def _write(self, frames: list[bytes]) -> bool:
        """The frames to the line in one write, counted; all dropped (and counted) when the line is backed up."""
        data = b"".join(frames)
        if not self.line.write(data):
            self.stats.tx_dropped += len(frames)
            return False
        self.stats.frames_tx += len(frames)
        self.stats.bytes_tx += len(data)
        return True

    def poll(self, timeout_s: float = 0.0) -> list[mavlink.MAVLink_message]:
        """Every valid message the line holds, waiting up to ``timeout_s`` for the first byte.

        Raises ``LinkClosed`` when the line has been hung up.
        """
        self.line.flush()
        # Waiting callers usually find nothing there yet: select first, then a single read.
        if timeout_s > 0.0 and not self.line.wait_readable(timeout_s):
            return []
        data = self.line.read_available()
        return self.feed(data) if data else []

    def feed(self, data: bytes) -> list[mavlink.MAVLink_message]:
        """Parse raw bytes already read from the line (for callers that multiplex several lines)."""
        self.stats.bytes_rx += len(data)
        if self._held:  # bytes poll_values kept for a frame still arriving come first
            data, self._held = self._held + data, b""
        return self._parse(data)

    def poll_values(self) -> list[HilValue | mavlink.MAVLink_message]:
        """Like ``poll`` (without waiting), the HIL contract's messages as their typed values."""
        self.line.flush()
        data = self.line.read_available()
        return self.feed_values(data) if data else []

    def feed_values(self, data: bytes) -> list[HilValue | mavlink.MAVLink_message]:
        """Parse raw bytes: the contract's messages as typed values, the fast ones without pymavlink."""
        self.stats.bytes_rx += len(data)
        buf = self._held + data if self._held else data
        self._held = b""
        out: list[HilValue | mavlink.MAVLink_message] = []
        mav, n, i = self.mav, len(buf), 0
        fast_ok = mav.signing.secret_key is None  # a signed link checks every frame in pymavlink
        while i < n:
            end = -1
            if fast_ok and mav.buf_len() == 0 and buf[i] == hil_codec.MAGIC_V2:  # pymavlink between frames
                length = hil_codec.frame_length(buf, i)
                if length is None or i + length > n:
                    self._held = buf[i:]  # the rest of this frame comes with a later read
                    break
                fast = hil_codec.decode_frame(buf, i)
                if fast is not None:
                    self._track_sender(fast.sysid, fast.compid, fast.seq)
                    self.stats.frames_rx += 1
                    out.append(fast.value)
                    i += length
                    continue
                end = i + length  # a whole frame of another kind: pymavlink parses exactly it
            if end < 0:  # junk, or pymavlink inside a frame: it parses up to the next possible frame start
                end = buf.find(_MAGIC_V2, i + 1)
                end = n if end < 0 else end
            for m in self._parse(buf[i:end]):
                decode = CONTRACT_DECODERS.get(m.get_type())
                out.append(m if decode is None else decode(m))
            i = end
        return out

    def _parse(self, data: bytes) -> list[mavlink.MAVLink_message]:
        parsed = self.mav.parse_buffer(data)
        if not parsed:
            return []
        good: list[mavlink.MAVLink_message] = []
        for m in parsed:
            if isinstance(m, mavlink.MAVLink_bad_data):
                self._count_bad(m)
                continue
            if isinstance(m, mavlink.MAVLink_unknown):
                self.stats.unknown_msgids += 1
                continue
            self._track_sequence(m)
            self.stats.frames_rx += 1
            good.append(m)
        return good

    def _count_bad(self, m: mavlink.MAVLink_bad_data) -> None:
        reason = str(m.reason)
        if reason == "Bad prefix":
            self.stats.junk_bytes += len(m.data)
        elif "CRC" in reason:
            self.stats.crc_errors += 1
        else:
            self.stats.bad_frames += 1

    def _track_sequence(self, m: mavlink.MAVLink_message) -> None:
        self._track_sender(m.get_srcSystem(), m.get_srcComponent(), m.get_seq())

    def _track_sender(self, sysid: int, compid: int, seq: int) -> None:
        key = (sysid, compid)
        last = self._last_seq.get(key)
        if last is not None:
            self.stats.seq_gaps += (seq - last - 1) % 256
        self._last_seq[key] = seq

    def close(self) -> None:
        self.line.close()
