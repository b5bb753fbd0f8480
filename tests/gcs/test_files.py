"""Mission items as values, and the two plan file formats: what goes in comes out, bad files are one-line errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

import gcs
from gcs import items as it
from gcs.files import Plan, PlannedHome, read_plan_file, read_qgc_plan, read_wpl, write_plan_file, write_wpl

HOME = (47.397742, 8.545594)


def sample_mission() -> tuple[gcs.MissionItem, ...]:
    lat, lon = HOME
    return (
        it.takeoff(10.0),
        it.waypoint(lat + 1.23e-4, lon, 10.0, hold_s=2.0, acceptance_radius_m=1.5),
        it.change_speed(3.3),
        it.waypoint(lat + 1.23e-4, lon + 2.9876543e-4, 12.5, yaw_deg=90.0),
        it.loiter_time(lat, lon + 2.9876543e-4, 12.5, 5.0),
        it.do_jump(1, 2),
        it.return_to_launch(),
    )


def test_items_hold_what_the_wire_holds_and_nan_equals_nan() -> None:
    a = it.waypoint(47.3977421, 8.5455938, 10.1)
    assert a.x == 473977421 and a.y == 85455938
    assert a.z == pytest.approx(10.1, abs=1e-6) and a.z != 10.1, "z is the float32 the wire carries"
    assert math.isnan(a.param4), "yaw unset"
    mav = mavlink.MAVLink(None)
    wire = a.to_message(3, 1, 1, mavlink.MAV_MISSION_TYPE_MISSION).pack(mav)
    again = gcs.MissionItem.from_message(mav.decode(bytearray(wire)))
    assert again == a and hash(again) == hash(a), "NaN yaw compares equal to NaN"
    legacy = a.to_float_message(3, 1, 1, mavlink.MAV_MISSION_TYPE_MISSION)
    assert gcs.MissionItem.from_message(legacy) == a, "the float form (degrees) converts back to the same degE7"
    assert it.change_speed(3.0).position_values() == (0.0, 0.0), "no position: x/y are plain numbers"
    with pytest.raises(ValueError):
        it.waypoint(math.nan, 8.5, 10.0)
    with pytest.raises(ValueError):
        it.fence_polygon([(47.0, 8.0), (47.1, 8.0)], inclusion=True)


def test_wpl_round_trip_keeps_every_field(tmp_path: Path) -> None:
    items = sample_mission()
    path = tmp_path / "m.waypoints"
    write_wpl(path, items)
    lines = path.read_text().splitlines()
    assert lines[0] == "QGC WPL 110" and len(lines) == 1 + len(items)
    assert "47.3978650" in lines[2], "seven decimals: the degE7 on the wire, not mavwp's six"
    assert read_wpl(path) == items


def test_wpl_reads_files_written_by_mavproxy_and_mission_planner(tmp_path: Path) -> None:
    path = tmp_path / "mp.txt"
    path.write_text("QGC WPL 110\n"
                    "0\t1\t0\t16\t0.000000\t0.000000\t0.000000\t0.000000\t47.397742\t8.545594\t488.000000\t1\n"
                    "# a comment line\n"
                    "1\t0\t3\t22\t0.000000\t0.000000\t0.000000\tnan\t0.000000\t0.000000\t10.000000\t1\n"
                    "2\t0\t3\t178\t1.000000\t4.500000\t-1.000000\t0.000000\t0.000000\t0.000000\t0.000000\t1\n")
    items = read_wpl(path)
    assert [i.command for i in items] == [16, 22, 178]
    assert items[0].current and items[0].frame == mavlink.MAV_FRAME_GLOBAL and items[0].x == 473977420
    assert math.isnan(items[1].param4) and items[2].param2 == 4.5


def test_qgc_plan_round_trip_with_fence_rally_and_jump_ids(tmp_path: Path) -> None:
    lat, lon = HOME
    fence = (*it.fence_polygon([(lat, lon), (lat + 1e-3, lon), (lat + 1e-3, lon + 1e-3)], inclusion=True),
             it.fence_circle(lat + 3e-4, lon + 3e-4, 2.5, inclusion=False),
             it.fence_return_point(lat, lon, 15.0))  # fmt: skip
    rally = (it.rally_point(lat + 2e-4, lon - 2e-4, 20.0),)
    plan = Plan(sample_mission(), fence, rally, PlannedHome(lat, lon, 488.0))
    path = tmp_path / "m.plan"
    write_plan_file(path, plan)
    data = json.loads(path.read_text())
    assert data["fileType"] == "Plan" and data["mission"]["items"][1]["params"][3] is None, "NaN yaw is null"
    jump = data["mission"]["items"][5]
    assert jump["command"] == mavlink.MAV_CMD_DO_JUMP and jump["params"][0] == 2, "DO_JUMP names the doJumpId"
    assert data["mission"]["items"][1]["doJumpId"] == 2
    assert len(data["geoFence"]["polygons"][0]["polygon"]) == 3
    assert data["geoFence"]["circles"][0]["circle"]["radius"] == 2.5
    assert data["geoFence"]["circles"][0]["inclusion"] is False and data["rallyPoints"]["points"][0][2] == 20.0
    back = read_plan_file(path)
    assert back == plan


def test_a_qgroundcontrol_plan_is_read(tmp_path: Path) -> None:
    qgc = {
        "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
        "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 15, "hoverSpeed": 5,
                    "plannedHomePosition": [47.3977, 8.5456, 488],
                    "items": [
                        {"autoContinue": True, "command": 22, "doJumpId": 1, "frame": 3, "type": "SimpleItem",
                         "params": [0, 0, 0, None, 47.3977, 8.5456, 10]},
                        {"autoContinue": True, "command": 16, "doJumpId": 7, "frame": 3, "type": "SimpleItem",
                         "params": [0, 0, 0, None, 47.3979, 8.5458, 10]},
                        {"autoContinue": True, "command": 177, "doJumpId": 8, "frame": 2, "type": "SimpleItem",
                         "params": [7, 3, 0, 0, 0, 0, 0]},
                    ]},
        "geoFence": {"version": 2, "circles": [{"circle": {"center": [47.398, 8.546], "radius": 4},
                                                "inclusion": False, "version": 1}], "polygons": []},
        "rallyPoints": {"version": 2, "points": [[47.3975, 8.5455, 30]]},
    }  # fmt: skip
    path = tmp_path / "qgc.plan"
    path.write_text(json.dumps(qgc))
    plan = read_qgc_plan(path)
    assert [i.command for i in plan.mission] == [22, 16, 177]
    assert plan.mission[2].param1 == 1.0, "doJumpId 7 is the item at seq 1"
    assert plan.fence == (it.fence_circle(47.398, 8.546, 4.0, inclusion=False),)
    assert plan.rally == (it.rally_point(47.3975, 8.5455, 30.0),) and plan.home == PlannedHome(47.3977, 8.5456, 488)


@pytest.mark.parametrize(
    ("name", "content", "says"),
    [
        ("missing.plan", None, "no such file"),
        ("empty.txt", "", "neither a QGroundControl .plan"),
        ("v.txt", "QGC WPL 999\n", "Unsupported waypoint format"),
        ("short.txt", "QGC WPL 110\n0\t1\t3\t16\t0\t0\n", "invalid waypoint line with 6 values"),
        ("word.txt", "QGC WPL 110\n0\t1\t3\tsixteen\t0\t0\t0\t0\t47\t8\t10\t1\n", "malformed waypoint line"),
        ("nanlat.txt", "QGC WPL 110\n0\t1\t3\t16\t0\t0\t0\t0\tnan\t8\t10\t1\n", "item 0: x (latitude) is nan"),
        ("bad.plan", "{ not json", "not valid JSON (line 1"),
        ("other.plan", '{"fileType": "Mission"}', "fileType must be 'Plan'"),
        ("complex.plan", json.dumps({"fileType": "Plan", "mission": {"items": [
            {"type": "ComplexItem", "complexItemType": "survey"}]}}), "complex item 'survey' is not supported"),
        ("params.plan", json.dumps({"fileType": "Plan", "mission": {"items": [
            {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0]}]}}), "list of 7 numbers"),
        ("jump.plan", json.dumps({"fileType": "Plan", "mission": {"items": [
            {"type": "SimpleItem", "command": 177, "frame": 2, "params": [9, 1, 0, 0, 0, 0, 0]}]}}), "doJumpId 9"),
        ("poly.plan", json.dumps({"fileType": "Plan", "mission": {"items": []}, "geoFence": {"polygons": [
            {"polygon": [[47, 8], [47.1, 8]], "inclusion": True}]}}), "at least 3 vertices"),
    ],
)  # fmt: skip
def test_bad_files_are_one_line_errors_naming_the_file(tmp_path: Path, name: str, content: str | None,
                                                       says: str) -> None:  # fmt: skip
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    with pytest.raises(gcs.PlanFileError) as exc:
        read_plan_file(path)
    msg = str(exc.value)
    assert str(path) in msg and says in msg and "\n" not in msg, msg
