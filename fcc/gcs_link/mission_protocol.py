"""The MAVLink mission protocol, vehicle side, exactly as the devguide (services/mission.md) writes it.

One explicit state machine for the three plan types (MISSION, FENCE, RALLY): IDLE, RECEIVING (an upload) and
SENDING (a download). Times are wall-clock seconds passed in (the protocol faces a GCS, which lives in wall time,
docs/hil-link.md), so the machine is pure and testable without sockets; ``handle`` and ``tick`` return the
replies to send, each addressed to the partner that caused it.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT(0) ... -> MISSION_ACK. Items must come in order; one out of order is
dropped and the expected one requested again. A request unanswered for ``TIMEOUT_S`` is repeated, ``MAX_RETRIES``
times, then the upload is cancelled and the machine returns to idle. A GCS that sends the previous item again
(it resends after the devguide's 250 ms item timeout) did not get our request: it is asked again at once, unless
the duplicate came so soon after our request that it may have crossed it in flight (within three round trips as
measured on this upload's answered requests, at most ``DUPLICATE_REREQUEST_S``), which would double every request
after it; such a duplicate does not count as activity, so our own timeout still runs. The last item of a
finished upload sent again by its uploader means our MISSION_ACK was lost: the ACK is sent again (for
``TIMEOUT_S * MAX_RETRIES`` after the upload), so a GCS does not report a stored plan as failed. Any error ends
the upload with the spec's result code, and the stored plan is the old one, whole: a new plan replaces it only
once it is complete and accepted. A second GCS starting an upload (or a download) while one is under way gets
MAV_MISSION_DENIED.
Download: MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT(i) / MISSION_ITEM_INT ... <- MISSION_ACK.
The legacy MISSION_ITEM / MISSION_REQUEST are accepted and answered in kind (float degrees for latitude and
longitude). Each stored plan has an id, a CRC-32 of its items (``Plan.opaque_id``); pymavlink 2.4.50's common
dialect predates the ``opaque_id`` extension fields of MISSION_COUNT and MISSION_ACK, so it is not on the wire yet.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

from pymavlink.dialects.v20 import common as mavlink

from fcc.mission.items import FENCE, MISSION, RALLY, MissionItem, validate_item, validate_plan

TIMEOUT_S = 1.5  # the devguide's default
MAX_RETRIES = 5
ITEM_TIMEOUT_S = 0.25  # the devguide's timeout for mission items (a GCS resends an item after it)
DUPLICATE_REREQUEST_S = 0.8 * ITEM_TIMEOUT_S  # a duplicate this long after our request: the request was lost
MIN_REREQUEST_S = 0.02  # ... or this long, and three measured round trips, on a fast link
MAX_ITEMS = 1000  # per plan type; documented in docs/fcc.md (the issue asks for at least 500)
PLAN_TYPES = (MISSION, FENCE, RALLY)
ALL_TYPES = mavlink.MAV_MISSION_TYPE_ALL


@dataclass(frozen=True, slots=True)
class Partner:
    """Who a transaction is with: the link it came on and the sender's ids."""

    link: int
    sysid: int
    compid: int


@dataclass(frozen=True, slots=True)
class Reply:
    to: Partner
    message: mavlink.MAVLink_message


@dataclass(frozen=True, slots=True)
class Plan:
    items: tuple[MissionItem, ...] = ()
    opaque_id: int = 0


def plan_id(items: tuple[MissionItem, ...]) -> int:
    """A 32-bit id of a plan's content (0 for an empty plan, as the spec reserves 0 for 'no plan')."""
    if not items:
        return 0
    crc = 0
    for it in items:
        crc = zlib.crc32(struct.pack("<HHHffffiifBBB", it.seq, it.frame, it.command, it.param1, it.param2,
                                     it.param3, it.param4, it.x, it.y, it.z, it.current, it.autocontinue,
                                     it.mission_type), crc)  # fmt: skip
    return crc or 1


class State(Enum):
    IDLE = "idle"
    RECEIVING = "receiving"
    SENDING = "sending"


@dataclass
class Transaction:
    state: State
    partner: Partner
    mission_type: int
    count: int = 0
    expected_seq: int = 0
    items: list[MissionItem] = field(default_factory=list)
    legacy: bool = False  # the partner speaks MISSION_ITEM / MISSION_REQUEST
    last_activity_s: float = 0.0
    last_request_s: float = 0.0
    request_repeated: bool = False  # the pending request went out more than once: its answer is no RTT sample
    rtt_s: float | None = None  # request -> item round trip, smoothed
    retries: int = 0


@dataclass
class ProtocolCounters:
    uploads_accepted: int = 0
    uploads_failed: int = 0
    downloads: int = 0
    timeouts: int = 0
    out_of_sequence: int = 0
    denied: int = 0


def item_from_int(m: mavlink.MAVLink_message) -> MissionItem:
    return MissionItem(m.seq, m.frame, m.command, m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z,
                       m.current, m.autocontinue, m.mission_type)  # fmt: skip


def item_from_float(m: mavlink.MAVLink_message) -> MissionItem | int:
    """A legacy MISSION_ITEM as a stored item, or the MAV_MISSION_RESULT that refuses it (NaN position)."""
    if not math.isfinite(m.x):
        return mavlink.MAV_MISSION_INVALID_PARAM5_X
    if not math.isfinite(m.y):
        return mavlink.MAV_MISSION_INVALID_PARAM6_Y
    scale = 1e7 if m.frame in (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT) else 1.0
    x, y = round(m.x * scale), round(m.y * scale)
    if not (-(2**31) <= x < 2**31):
        return mavlink.MAV_MISSION_INVALID_PARAM5_X
    if not (-(2**31) <= y < 2**31):
        return mavlink.MAV_MISSION_INVALID_PARAM6_Y
    return MissionItem(m.seq, m.frame, m.command, m.param1, m.param2, m.param3, m.param4, x, y, m.z, m.current,
                       m.autocontinue, m.mission_type)  # fmt: skip


def message_for(item: MissionItem, to: Partner, legacy: bool) -> mavlink.MAVLink_message:
    if legacy:
        scale = 1e-7 if item.frame in (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                       mavlink.MAV_FRAME_GLOBAL_INT,
                                       mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) else 1.0  # fmt: skip
        return mavlink.MAVLink_mission_item_message(
            to.sysid, to.compid, item.seq, item.frame, item.command, item.current, item.autocontinue, item.param1,
            item.param2, item.param3, item.param4, item.x * scale, item.y * scale, item.z, item.mission_type,
        )  # fmt: skip
    return mavlink.MAVLink_mission_item_int_message(
        to.sysid, to.compid, item.seq, item.frame, item.command, item.current, item.autocontinue, item.param1,
        item.param2, item.param3, item.param4, item.x, item.y, item.z, item.mission_type,
    )  # fmt: skip


class MissionProtocol:
    """The vehicle's plans and the one transaction that may be under way."""

    def __init__(self, on_plan_changed: Callable[[int, Plan], None] | None = None) -> None:
        self.plans: dict[int, Plan] = {t: Plan() for t in PLAN_TYPES}
        self.transaction: Transaction | None = None
        self.counters = ProtocolCounters()
        self.on_plan_changed = on_plan_changed
        self.status_texts: list[str] = []  # for the node to send as STATUSTEXT
        self._finished: tuple[Partner, int, int, float] | None = None  # last upload: partner, type, count, time

    @property
    def state(self) -> State:
        return State.IDLE if self.transaction is None else self.transaction.state

    # --- messages from a GCS --------------------------------------------------------------------------------------
    def handle(self, m: mavlink.MAVLink_message, sender: Partner, now_s: float) -> list[Reply]:
        kind = m.get_type()
        handler = _HANDLERS.get(kind)
        return handler(self, m, sender, now_s) if handler is not None else []

    def _on_count(self, m: mavlink.MAVLink_message, sender: Partner, now_s: float) -> list[Reply]:
        mtype = m.mission_type
        if mtype not in PLAN_TYPES:
            return [self._ack(sender, mavlink.MAV_MISSION_UNSUPPORTED, mtype)]
        if self._busy_with_other(sender):
            self.counters.denied += 1
            return [self._ack(sender, mavlink.MAV_MISSION_DENIED, mtype)]
        self.transaction = None  # the same partner starting again restarts the upload
        if m.count > MAX_ITEMS:
            self.counters.uploads_failed += 1
            return [self._ack(sender, mavlink.MAV_MISSION_NO_SPACE, mtype)]
        if m.count == 0:  # the spec: an upload of zero items clears the plan
            self._store(mtype, ())
            self.counters.uploads_accepted += 1
            return [self._ack(sender, mavlink.MAV_MISSION_ACCEPTED, mtype)]
        self.transaction = Transaction(State.RECEIVING, sender, mtype, count=m.count, last_activity_s=now_s,
                                       last_request_s=now_s)  # fmt: skip
        return [self._request(0)]

    def _on_item(self, m: mavlink.MAVLink_message, sender: Partner, now_s: float) -> list[Reply]:
        t = self.transaction
        if t is None and self._finished is not None:
            partner, mtype, n, at_s = self._finished
            if (partner == sender and m.mission_type == mtype and m.seq == n - 1
                    and now_s - at_s <= TIMEOUT_S * MAX_RETRIES):  # fmt: skip
                return [self._ack(sender, mavlink.MAV_MISSION_ACCEPTED, mtype)]  # our ACK was lost: again
        if t is None or t.state != State.RECEIVING or t.partner != sender:
            return []  # not uploading, or not from the uploader: nothing to do with it (a late duplicate)
        legacy = m.get_type() == "MISSION_ITEM"
        if m.mission_type != t.mission_type or m.seq != t.expected_seq:
            self.counters.out_of_sequence += 1
            if m.seq > t.expected_seq:
                t.last_activity_s = t.last_request_s = now_s
                t.request_repeated = True
                return [self._request(t.expected_seq)]
            # Older: a duplicate. The previous item again, well after our request for this one: that was lost.
            crossing_s = DUPLICATE_REREQUEST_S if t.rtt_s is None else \
                min(DUPLICATE_REREQUEST_S, max(MIN_REREQUEST_S, 3.0 * t.rtt_s))  # fmt: skip
            if (m.mission_type == t.mission_type and m.seq == t.expected_seq - 1
                    and now_s - t.last_request_s >= crossing_s):  # fmt: skip
                t.last_activity_s = t.last_request_s = now_s
                t.request_repeated = True
                return [self._request(t.expected_seq)]
            return []
        t.legacy = legacy
        item = item_from_float(m) if legacy else item_from_int(m)
        result = item if isinstance(item, int) else validate_item(item, t.count)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            return [self._fail(result)]
        assert isinstance(item, MissionItem)
        if not t.request_repeated:  # Karn's rule: only an answer to a request sent once times the round trip
            sample = max(now_s - t.last_request_s, 0.0)
            t.rtt_s = sample if t.rtt_s is None else 0.8 * t.rtt_s + 0.2 * sample
        t.request_repeated = False
        t.items.append(item)
        t.expected_seq += 1
        t.retries = 0
        t.last_activity_s = now_s
        if t.expected_seq < t.count:
            t.last_request_s = now_s
            return [self._request(t.expected_seq)]
        items = tuple(t.items)
        result, _ = validate_plan(items)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            return [self._fail(result)]
        self.transaction = None
        self._store(t.mission_type, items)
        self.counters.uploads_accepted += 1
        self._finished = (t.partner, t.mission_type, t.count, now_s)
        return [self._ack(t.partner, mavlink.MAV_MISSION_ACCEPTED, t.mission_type)]

    def _on_request_list(self, m: mavlink.MAVLink_message, sender: Partner, now_s: float) -> list[Reply]:
        mtype = m.mission_type
        if mtype not in PLAN_TYPES:
            return [self._ack(sender, mavlink.MAV_MISSION_UNSUPPORTED, mtype)]
        if self._busy_with_other(sender) or (self.transaction is not None
                                             and self.transaction.state == State.RECEIVING):  # fmt: skip
            self.counters.denied += 1
            return [self._ack(sender, mavlink.MAV_MISSION_DENIED, mtype)]
        plan = self.plans[mtype]
        self.transaction = None
        if plan.items:
            self.transaction = Transaction(State.SENDING, sender, mtype, count=len(plan.items),
                                           last_activity_s=now_s)  # fmt: skip
        else:
            self.counters.downloads += 1
        count = mavlink.MAVLink_mission_count_message(sender.sysid, sender.compid, len(plan.items), mtype)
        return [Reply(sender, count)]

    def _on_request(self, m: mavlink.MAVLink_message, sender: Partner, now_s: float) -> list[Reply]:
        mtype = m.mission_type
        plan = self.plans.get(mtype)
        t = self.transaction
        if plan is None:
            return [self._ack(sender, mavlink.MAV_MISSION_UNSUPPORTED, mtype)]
        if t is not None and t.partner != sender:
            self.counters.denied += 1
            return [self._ack(sender, mavlink.MAV_MISSION_DENIED, mtype)]
        if t is not None and t.state == State.RECEIVING:
            return []  # our own kind of message, from the partner we are receiving from: ignore
        if not 0 <= m.seq < len(plan.items):
            if t is not None:
                self.transaction = None
            return [self._ack(sender, mavlink.MAV_MISSION_INVALID_SEQUENCE, mtype)]
        if t is not None:
            t.last_activity_s = now_s
            t.expected_seq = m.seq
        return [Reply(sender, message_for(plan.items[m.seq], sender, legacy=m.get_type() == "MISSION_REQUEST"))]

    def _on_ack(self, m: mavlink.MAVLink_message, sender: Partner, now_s: float) -> list[Reply]:
        t = self.transaction
        if t is not None and t.state == State.SENDING and t.partner == sender:
            self.transaction = None
            self.counters.downloads += 1
        return []

    def _on_clear_all(self, m: mavlink.MAVLink_message, sender: Partner, now_s: float) -> list[Reply]:
        mtype = m.mission_type
        if mtype != ALL_TYPES and mtype not in PLAN_TYPES:
            return [self._ack(sender, mavlink.MAV_MISSION_UNSUPPORTED, mtype)]
        if self.transaction is not None and self.transaction.partner != sender:
            self.counters.denied += 1
            return [self._ack(sender, mavlink.MAV_MISSION_DENIED, mtype)]
        self.transaction = None
        for t in PLAN_TYPES if mtype == ALL_TYPES else (mtype,):
            self._store(t, ())
        return [self._ack(sender, mavlink.MAV_MISSION_ACCEPTED, mtype)]

    # --- time -------------------------------------------------------------------------------------------------
    def tick(self, now_s: float) -> list[Reply]:
        """Retransmit an unanswered request, or give up after the retries (wall-clock seconds)."""
        t = self.transaction
        if t is None or now_s - t.last_activity_s < TIMEOUT_S:
            return []
        if t.state == State.SENDING:  # the GCS went quiet in a download: nothing to resend, return to idle
            if now_s - t.last_activity_s >= TIMEOUT_S * MAX_RETRIES:
                self.transaction = None
                self.counters.timeouts += 1
            return []
        if t.retries >= MAX_RETRIES:
            self.transaction = None
            self.counters.timeouts += 1
            self.counters.uploads_failed += 1
            self.status_texts.append(f"Mission upload timed out at item {t.expected_seq} of {t.count}")
            return [self._ack(t.partner, mavlink.MAV_MISSION_OPERATION_CANCELLED, t.mission_type)]
        t.retries += 1
        t.last_activity_s = t.last_request_s = now_s
        t.request_repeated = True
        return [self._request(t.expected_seq)]

    # --- helpers ----------------------------------------------------------------------------------------------
    def _busy_with_other(self, sender: Partner) -> bool:
        return self.transaction is not None and self.transaction.partner != sender

    def _request(self, seq: int) -> Reply:
        t = self.transaction
        assert t is not None
        if t.legacy:
            msg = mavlink.MAVLink_mission_request_message(t.partner.sysid, t.partner.compid, seq, t.mission_type)
        else:
            msg = mavlink.MAVLink_mission_request_int_message(t.partner.sysid, t.partner.compid, seq, t.mission_type)
        return Reply(t.partner, msg)

    def _ack(self, to: Partner, result: int, mission_type: int) -> Reply:
        return Reply(to, mavlink.MAVLink_mission_ack_message(to.sysid, to.compid, result, mission_type))

    def _fail(self, result: int) -> Reply:
        t = self.transaction
        assert t is not None
        self.transaction = None
        self.counters.uploads_failed += 1
        return self._ack(t.partner, result, t.mission_type)

    def _store(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        plan = Plan(items, plan_id(items))
        self.plans[mission_type] = plan
        self._finished = None  # a later change: a late duplicate no longer speaks for the stored plan
        if self.on_plan_changed is not None:
            self.on_plan_changed(mission_type, plan)


_HANDLERS: dict[str, Callable[[MissionProtocol, mavlink.MAVLink_message, Partner, float], list[Reply]]] = {
    "MISSION_COUNT": MissionProtocol._on_count,
    "MISSION_ITEM_INT": MissionProtocol._on_item,
    "MISSION_ITEM": MissionProtocol._on_item,
    "MISSION_REQUEST_LIST": MissionProtocol._on_request_list,
    "MISSION_REQUEST_INT": MissionProtocol._on_request,
    "MISSION_REQUEST": MissionProtocol._on_request,
    "MISSION_ACK": MissionProtocol._on_ack,
    "MISSION_CLEAR_ALL": MissionProtocol._on_clear_all,
}
