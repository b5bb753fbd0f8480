"""The vehicle side of the mission protocol as a pure state machine, against the devguide's sequences."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from fcc.gcs_link.mission_protocol import MAX_ITEMS, MAX_RETRIES, TIMEOUT_S, MissionProtocol, Partner, State
from fcc.mission.items import FENCE, MISSION

GCS = Partner(link=0, sysid=255, compid=190)
OTHER = Partner(link=1, sysid=254, compid=190)
REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def item_int(seq: int, lat: float = 47.4, mission_type: int = MISSION, **kw) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_mission_item_int_message(
        1, 1, seq, kw.get("frame", REL), kw.get("command", mavlink.MAV_CMD_NAV_WAYPOINT), 0, 1,
        kw.get("param1", 0.0), 0.0, 0.0, kw.get("param4", math.nan), round(lat * 1e7), round(8.5 * 1e7),
        kw.get("z", 10.0), mission_type,
    )


def count(n: int, mission_type: int = MISSION) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_mission_count_message(1, 1, n, mission_type)


def upload(p: MissionProtocol, n: int, t0: float = 0.0, who: Partner = GCS, lat0: float = 47.4) -> list:
    replies = p.handle(count(n), who, t0)
    for i in range(n):
        replies += p.handle(item_int(i, lat=lat0 + i * 1e-4), who, t0 + 0.01 * i)
    return replies


def only(replies: list, kind: str):
    assert len(replies) == 1 and replies[0].message.get_type() == kind, [r.message.get_type() for r in replies]
    return replies[0].message


def test_upload_requests_each_item_then_acks() -> None:
    p = MissionProtocol()
    r = p.handle(count(3), GCS, 0.0)
    assert only(r, "MISSION_REQUEST_INT").seq == 0 and r[0].to == GCS
    assert only(p.handle(item_int(0), GCS, 0.1), "MISSION_REQUEST_INT").seq == 1
    assert only(p.handle(item_int(1), GCS, 0.2), "MISSION_REQUEST_INT").seq == 2
    ack = only(p.handle(item_int(2), GCS, 0.3), "MISSION_ACK")
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED and ack.mission_type == MISSION
    assert len(p.plans[MISSION].items) == 3 and p.state == State.IDLE and p.plans[MISSION].opaque_id != 0


def test_out_of_order_item_is_dropped_and_the_expected_one_requested_again() -> None:
    p = MissionProtocol()
    p.handle(count(3), GCS, 0.0)
    p.handle(item_int(0), GCS, 0.1)
    assert only(p.handle(item_int(2), GCS, 0.2), "MISSION_REQUEST_INT").seq == 1
    assert p.handle(item_int(0), GCS, 0.3) == [], "a stale duplicate is ignored"
    assert only(p.handle(item_int(1), GCS, 0.4), "MISSION_REQUEST_INT").seq == 2
    assert only(p.handle(item_int(2), GCS, 0.5), "MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    assert [it.seq for it in p.plans[MISSION].items] == [0, 1, 2]


def test_a_bad_item_ends_the_upload_and_keeps_the_old_plan() -> None:
    p = MissionProtocol()
    upload(p, 2)
    old = p.plans[MISSION]
    cases = [
        (item_int(1, lat=95.0), mavlink.MAV_MISSION_INVALID_PARAM5_X),
        (item_int(1, frame=mavlink.MAV_FRAME_BODY_FRD), mavlink.MAV_MISSION_UNSUPPORTED_FRAME),
        (item_int(1, command=mavlink.MAV_CMD_DO_SET_SERVO), mavlink.MAV_MISSION_UNSUPPORTED),
        (item_int(1, z=math.nan), mavlink.MAV_MISSION_INVALID_PARAM7),
    ]
    for bad, result in cases:
        p.handle(count(3), GCS, 1.0)
        p.handle(item_int(0, lat=10.0), GCS, 1.1)
        assert only(p.handle(bad, GCS, 1.2), "MISSION_ACK").type == result
        assert p.plans[MISSION] == old and p.state == State.IDLE


def test_a_second_gcs_is_denied_while_an_upload_runs() -> None:
    p = MissionProtocol()
    p.handle(count(2), GCS, 0.0)
    assert only(p.handle(count(5), OTHER, 0.1), "MISSION_ACK").type == mavlink.MAV_MISSION_DENIED
    other_list = mavlink.MAVLink_mission_request_list_message(1, 1, MISSION)
    assert only(p.handle(other_list, OTHER, 0.1), "MISSION_ACK").type == mavlink.MAV_MISSION_DENIED
    assert p.handle(item_int(0), OTHER, 0.2) == [], "items from the intruder are not taken"
    p.handle(item_int(0), GCS, 0.3)
    assert only(p.handle(item_int(1), GCS, 0.4), "MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED


def test_timeouts_retry_five_times_then_return_to_idle() -> None:
    p = MissionProtocol()
    upload(p, 1)
    old = p.plans[MISSION]
    p.handle(count(2), GCS, 10.0)
    p.handle(item_int(0), GCS, 10.0)
    assert p.tick(10.0 + TIMEOUT_S * 0.9) == []
    t = 10.0
    for retry in range(MAX_RETRIES):
        t += TIMEOUT_S
        assert only(p.tick(t), "MISSION_REQUEST_INT").seq == 1, f"retry {retry + 1}"
    t += TIMEOUT_S
    assert only(p.tick(t), "MISSION_ACK").type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert p.state == State.IDLE and p.plans[MISSION] == old and p.counters.timeouts == 1


def test_count_zero_clears_and_too_many_is_no_space() -> None:
    p = MissionProtocol()
    upload(p, 2)
    assert only(p.handle(count(MAX_ITEMS + 1), GCS, 1.0), "MISSION_ACK").type == mavlink.MAV_MISSION_NO_SPACE
    assert len(p.plans[MISSION].items) == 2
    assert only(p.handle(count(0), GCS, 2.0), "MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    assert p.plans[MISSION].items == () and p.plans[MISSION].opaque_id == 0


def test_download_gives_back_the_upload_and_ends_with_the_gcs_ack() -> None:
    p = MissionProtocol()
    upload(p, 3)
    r = p.handle(mavlink.MAVLink_mission_request_list_message(1, 1, MISSION), GCS, 5.0)
    assert only(r, "MISSION_COUNT").count == 3 and p.state == State.SENDING
    got = [only(p.handle(mavlink.MAVLink_mission_request_int_message(1, 1, i, MISSION), GCS, 5.1), "MISSION_ITEM_INT")
           for i in range(3)]
    assert [m.x for m in got] == [round((47.4 + i * 1e-4) * 1e7) for i in range(3)]
    assert math.isnan(got[0].param4), "NaN (unset yaw) comes back as it went"
    bad = p.handle(mavlink.MAVLink_mission_request_int_message(1, 1, 7, MISSION), GCS, 5.2)
    assert only(bad, "MISSION_ACK").type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    p.handle(mavlink.MAVLink_mission_request_list_message(1, 1, MISSION), GCS, 5.3)
    p.handle(mavlink.MAVLink_mission_ack_message(1, 1, mavlink.MAV_MISSION_ACCEPTED, MISSION), GCS, 5.4)
    assert p.state == State.IDLE and p.counters.downloads == 1


def test_legacy_mission_item_in_float_degrees() -> None:
    p = MissionProtocol()
    p.handle(count(1), GCS, 0.0)
    legacy = mavlink.MAVLink_mission_item_message(1, 1, 0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                                  mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, 47.3977421,
                                                  8.5455938, 12.0, MISSION)
    assert only(p.handle(legacy, GCS, 0.1), "MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    assert p.plans[MISSION].items[0].x == 473977421
    r = p.handle(mavlink.MAVLink_mission_request_message(1, 1, 0, MISSION), GCS, 0.2)
    assert abs(only(r, "MISSION_ITEM").x - 47.3977421) < 1e-6, "a legacy request is answered in kind"


def test_fence_plans_are_separate_and_clear_all() -> None:
    changed = []
    p = MissionProtocol(on_plan_changed=lambda t, plan: changed.append((t, len(plan.items))))
    upload(p, 2)
    circle = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    p.handle(count(1, FENCE), GCS, 1.0)
    ack = p.handle(item_int(0, mission_type=FENCE, command=circle, param1=2.5), GCS, 1.1)
    assert only(ack, "MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    assert len(p.plans[MISSION].items) == 2 and len(p.plans[FENCE].items) == 1
    clear = mavlink.MAVLink_mission_clear_all_message(1, 1, mavlink.MAV_MISSION_TYPE_ALL)
    assert only(p.handle(clear, GCS, 2.0), "MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    assert all(not plan.items for plan in p.plans.values())
    assert changed[:2] == [(MISSION, 2), (FENCE, 1)]
