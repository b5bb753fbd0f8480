from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from fcc.mission import MissionItem, MissionSequencer, validate_item, validate_plan
from fcc.mission.items import FENCE

REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
WP = mavlink.MAV_CMD_NAV_WAYPOINT


def wp(seq: int, lat: float = 47.4, lon: float = 8.5, alt: float = 10.0, **kw) -> MissionItem:
    return MissionItem(seq, kw.pop("frame", REL), kw.pop("command", WP), x=round(lat * 1e7), y=round(lon * 1e7),
                       z=alt, **kw)


def test_good_items_are_accepted() -> None:
    assert validate_item(wp(0), 1) == mavlink.MAV_MISSION_ACCEPTED
    nan_yaw = wp(0, param4=math.nan)  # NaN: the spec's "unchanged yaw"
    assert validate_item(nan_yaw, 1) == mavlink.MAV_MISSION_ACCEPTED


def test_the_spec_result_codes() -> None:
    assert validate_item(wp(0, lat=91.0), 1) == mavlink.MAV_MISSION_INVALID_PARAM5_X
    assert validate_item(wp(0, lon=-181.0), 1) == mavlink.MAV_MISSION_INVALID_PARAM6_Y
    assert validate_item(wp(0, alt=math.nan), 1) == mavlink.MAV_MISSION_INVALID_PARAM7
    assert validate_item(wp(0, alt=1e6), 1) == mavlink.MAV_MISSION_INVALID_PARAM7
    assert validate_item(wp(0, frame=mavlink.MAV_FRAME_LOCAL_NED), 1) == mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    assert validate_item(wp(0, command=mavlink.MAV_CMD_DO_SET_SERVO), 1) == mavlink.MAV_MISSION_UNSUPPORTED
    assert validate_item(wp(0, param1=math.inf), 1) == mavlink.MAV_MISSION_INVALID_PARAM1
    fence_wp = wp(0, mission_type=FENCE)
    assert validate_item(fence_wp, 1) == mavlink.MAV_MISSION_UNSUPPORTED, "a waypoint is no fence item"
    jump_self = MissionItem(0, REL, mavlink.MAV_CMD_DO_JUMP, param1=0, param2=1)
    assert validate_item(jump_self, 2) == mavlink.MAV_MISSION_INVALID_PARAM1


def test_plan_sequence_and_polygon_runs() -> None:
    assert validate_plan((wp(0), wp(2))) == (mavlink.MAV_MISSION_INVALID_SEQUENCE, 1)
    vertex = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    poly = tuple(wp(i, command=vertex, param1=3, mission_type=FENCE) for i in range(3))
    assert validate_plan(poly) == (mavlink.MAV_MISSION_ACCEPTED, -1)
    assert validate_plan(poly[:2])[0] == mavlink.MAV_MISSION_INVALID_PARAM1, "a polygon short of its vertices"


def test_sequencer_runs_do_items_and_jumps() -> None:
    speed = MissionItem(1, REL, mavlink.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=3.0)
    jump = MissionItem(3, REL, mavlink.MAV_CMD_DO_JUMP, param1=0, param2=2)
    seq = MissionSequencer((wp(0), speed, wp(2), jump, wp(4)))
    flown = []
    while (item := seq.current_nav_item()) is not None:
        flown.append(item.seq)
        seq.complete_current()
    assert flown == [0, 2, 0, 2, 0, 2, 4], "the jump repeats twice, then falls through"
    assert seq.speed_override_m_s == 3.0 and seq.finished
    assert seq.reached == flown


def test_forever_jump_of_do_items_only_stops() -> None:
    jump = MissionItem(0, REL, mavlink.MAV_CMD_DO_JUMP, param1=1, param2=-1)
    back = MissionItem(1, REL, mavlink.MAV_CMD_DO_JUMP, param1=0, param2=-1)
    seq = MissionSequencer((jump, back))
    assert seq.current_nav_item() is None and seq.finished
    assert not seq.set_current(5) and seq.set_current(1)
