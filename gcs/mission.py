"""The GCS side of the MAVLink mission protocol (devguide ``services/mission.md``): upload, download, clear.

Each operation is one transaction with one vehicle, for one plan type (mission, fence or rally). Every message
that needs an answer is resent when the answer does not come: after ``timeout_s`` (1500 ms, the devguide's default)
for MISSION_COUNT, MISSION_REQUEST_LIST and MISSION_CLEAR_ALL, after ``item_timeout_s`` (250 ms, its figure for
mission items) for an item or an item request, ``retries`` times (5) in a row before the operation is abandoned
with ``MissionTimeoutError``. A MISSION_ACK with an error ends the operation with ``MissionUploadError`` (or
``...DownloadError``, ``...ClearError``) carrying its MAV_MISSION_RESULT; the vehicle keeps its old plan.

Uploads answer MISSION_REQUEST_INT with MISSION_ITEM_INT and a legacy MISSION_REQUEST with MISSION_ITEM; downloads
request with MISSION_REQUEST_INT and take either kind of item. Only messages from the vehicle's autopilot
component and addressed to this GCS (or to everyone) count, so several GCSs and vehicles can share a link.

Each answer is handled, and the next message sent, in the link's receiving thread (a callback subscription), so a
transfer costs one network round trip per item and no thread switch; the calling thread only waits, and resends
on a timeout. ``progress(done, total)`` is called from the receiving thread.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from gcs.errors import GcsError, MissionClearError, MissionDownloadError, MissionTimeoutError, MissionUploadError
from gcs.items import MissionItem, MissionType, Target
from gcs.link import Link

M = mavlink
Progress = Callable[[int, int], None]  # (items done, items in all)


@dataclass(frozen=True, slots=True)
class Timeouts:
    timeout_s: float = 1.5
    item_timeout_s: float = 0.25
    retries: int = 5


DEFAULT_TIMEOUTS = Timeouts()


class _Transaction:
    """One operation: ``handle`` runs in the receiving thread for each answer; ``run`` waits and resends."""

    operation = ""
    kinds: frozenset[str] = frozenset()

    def __init__(self, link: Link, target: Target, mission_type: int, timeouts: Timeouts) -> None:
        self.link, self.target, self.mtype, self.timeouts = link, target, int(mission_type), timeouts
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._error: GcsError | None = None
        self._msg: mavlink.MAVLink_message | None = None
        self._step = ""
        self._timeout_s = 0.0
        self._deadline = 0.0
        self._tries = 0

    # called with the lock held
    def send(self, msg: mavlink.MAVLink_message, step: str, timeout_s: float) -> None:
        """A new step: its message goes out, its retries start from zero."""
        self._msg, self._step, self._timeout_s, self._tries = msg, step, timeout_s, 0
        self._deadline = time.monotonic() + timeout_s
        self.link.send(msg)

    def finish(self, error: GcsError | None = None) -> None:
        self._error = error
        self._done.set()

    def start(self) -> None:
        raise NotImplementedError

    def handle(self, m: mavlink.MAVLink_message) -> None:
        raise NotImplementedError

    def _on_message(self, m: mavlink.MAVLink_message) -> None:
        with self._lock:
            if self._done.is_set() or getattr(m, "mission_type", self.mtype) != self.mtype and \
                    self.mtype != MissionType.ALL:  # fmt: skip
                return
            self.handle(m)

    def _matches(self, m: mavlink.MAVLink_message) -> bool:
        t, me = self.target, self.link
        return (m.get_type() in self.kinds and m.get_srcSystem() == t.sysid and m.get_srcComponent() == t.compid
                and getattr(m, "target_system", 0) in (0, me.source_system)
                and getattr(m, "target_component", 0) in (0, me.source_component))  # fmt: skip

    def run(self) -> None:
        with self.link.subscribe(self._matches, callback=self._on_message):
            with self._lock:
                self.start()
            while True:
                with self._lock:
                    left = self._deadline - time.monotonic()
                if self._done.wait(max(left, 0.0)):
                    break
                with self._lock:
                    if self._done.is_set():
                        break
                    if time.monotonic() < self._deadline:
                        continue  # an answer moved the deadline on
                    if self._tries >= self.timeouts.retries:
                        raise MissionTimeoutError(self.operation, self.mtype, self._step, self.timeouts.retries,
                                                  self.target.sysid)  # fmt: skip
                    self._tries += 1
                    self._deadline = time.monotonic() + self._timeout_s
                    assert self._msg is not None
                    self.link.send(self._msg)
        if self._error is not None:
            raise self._error


class _Upload(_Transaction):
    operation = "upload"
    kinds = frozenset({"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"})

    def __init__(self, link: Link, target: Target, mission_type: int, items: Sequence[MissionItem],
                 timeouts: Timeouts, progress: Progress | None) -> None:  # fmt: skip
        super().__init__(link, target, mission_type, timeouts)
        self.items = tuple(items)
        self.progress = progress
        self.highest = -1  # the highest seq requested: the items before it are stored

    def start(self) -> None:
        t = self.target
        self.send(M.MAVLink_mission_count_message(t.sysid, t.compid, len(self.items), self.mtype), "MISSION_COUNT",
                  self.timeouts.timeout_s)  # fmt: skip

    def handle(self, m: mavlink.MAVLink_message) -> None:
        t, n = self.target, len(self.items)
        if m.get_type() == "MISSION_ACK":
            if m.type != M.MAV_MISSION_ACCEPTED:
                self.finish(MissionUploadError(m.type, self.mtype, self.highest if self.highest >= 0 else None,
                                               t.sysid))  # fmt: skip
            elif self.highest == n - 1:
                if self.progress is not None:
                    self.progress(n, n)
                self.finish()
            return  # an ACCEPTED before we sent everything is a late one from an earlier transaction
        seq = m.seq
        if not 0 <= seq < n:
            self.link.send(M.MAVLink_mission_ack_message(t.sysid, t.compid, M.MAV_MISSION_INVALID_SEQUENCE,
                                                         self.mtype))  # fmt: skip
            self.finish(MissionUploadError(M.MAV_MISSION_INVALID_SEQUENCE, self.mtype, seq, t.sysid))
            return
        item = self.items[seq]
        if m.get_type() == "MISSION_REQUEST":
            msg = item.to_float_message(seq, t.sysid, t.compid, self.mtype)
        else:
            msg = item.to_message(seq, t.sysid, t.compid, self.mtype)
        self.send(msg, f"MISSION_ITEM {seq}", self.timeouts.item_timeout_s)
        if seq > self.highest:
            self.highest = seq
            if self.progress is not None:
                self.progress(seq, n)


class _Download(_Transaction):
    operation = "download"
    kinds = frozenset({"MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"})

    def __init__(self, link: Link, target: Target, mission_type: int, timeouts: Timeouts,
                 progress: Progress | None) -> None:  # fmt: skip
        super().__init__(link, target, mission_type, timeouts)
        self.progress = progress
        self.count: int | None = None
        self.items: list[MissionItem] = []

    def start(self) -> None:
        t = self.target
        self.send(M.MAVLink_mission_request_list_message(t.sysid, t.compid, self.mtype), "MISSION_REQUEST_LIST",
                  self.timeouts.timeout_s)  # fmt: skip

    def _request_next(self) -> None:
        t, seq = self.target, len(self.items)
        if self.count is not None and seq >= self.count:
            self.link.send(M.MAVLink_mission_ack_message(t.sysid, t.compid, M.MAV_MISSION_ACCEPTED, self.mtype))
            self.finish()
            return
        self.send(M.MAVLink_mission_request_int_message(t.sysid, t.compid, seq, self.mtype),
                  f"MISSION_REQUEST_INT {seq}", self.timeouts.item_timeout_s)  # fmt: skip

    def handle(self, m: mavlink.MAVLink_message) -> None:
        kind = m.get_type()
        if kind == "MISSION_ACK":
            seq = len(self.items) if self.count is not None else None
            self.finish(MissionDownloadError(m.type, self.mtype, seq, self.target.sysid))
        elif kind == "MISSION_COUNT":
            if self.count is None:  # a second COUNT answers a resent request list: not news
                self.count = m.count
                self._request_next()
        elif self.count is not None and m.seq == len(self.items):  # the item asked for (others: stale copies)
            self.items.append(MissionItem.from_message(m))
            if self.progress is not None:
                self.progress(len(self.items), self.count)
            self._request_next()


class _Clear(_Transaction):
    operation = "clear"
    kinds = frozenset({"MISSION_ACK"})

    def start(self) -> None:
        t = self.target
        self.send(M.MAVLink_mission_clear_all_message(t.sysid, t.compid, self.mtype), "MISSION_CLEAR_ALL",
                  self.timeouts.timeout_s)  # fmt: skip

    def handle(self, m: mavlink.MAVLink_message) -> None:
        if m.type != M.MAV_MISSION_ACCEPTED:
            self.finish(MissionClearError(m.type, self.mtype, None, self.target.sysid))
        else:
            self.finish()


def upload(link: Link, target: Target, mission_type: int, items: Sequence[MissionItem],
           timeouts: Timeouts = DEFAULT_TIMEOUTS, progress: Progress | None = None) -> None:  # fmt: skip
    """Store ``items`` as the vehicle's plan of ``mission_type`` (an empty sequence clears it)."""
    _Upload(link, target, mission_type, items, timeouts, progress).run()


def download(link: Link, target: Target, mission_type: int, timeouts: Timeouts = DEFAULT_TIMEOUTS,
             progress: Progress | None = None) -> tuple[MissionItem, ...]:  # fmt: skip
    """The vehicle's plan of ``mission_type``."""
    d = _Download(link, target, mission_type, timeouts, progress)
    d.run()
    return tuple(d.items)


def clear(link: Link, target: Target, mission_type: int = MissionType.ALL,
          timeouts: Timeouts = DEFAULT_TIMEOUTS) -> None:  # fmt: skip
    """Remove the vehicle's plan of ``mission_type`` (MissionType.ALL: all three)."""
    _Clear(link, target, mission_type, timeouts).run()
