"""MAVLink stays at the edges: wire enums and bit fields are decoded into domain types where messages enter, and
encoded back where they leave (docs/architecture.md)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from fcc.commander import Commander, CommandResult, Severity
from fcc.gcs_link.server import MAV_RESULT_OF, MAV_SEVERITY_OF
from fcc.mission.items import (
    DO_COMMANDS,
    MAV_CMD_OF,
    MISSION,
    NAV_COMMANDS,
    SUPPORTED,
    FenceCircle,
    FencePolygon,
    MissionCommand,
    MissionItem,
    fence_exclusions,
    validate_item,
)
from hil_bridge.contract import ObstacleScan, ScanFrame, TrafficReport

INT = mavlink.MAV_FRAME_GLOBAL_INT
FENCE = mavlink.MAV_MISSION_TYPE_FENCE


def _scan_message(frame: int) -> mavlink.MAVLink_obstacle_distance_message:
    return mavlink.MAVLink_obstacle_distance_message(1, 0, [4001] * 72, 5, 20, 4000, 5.0, 0.0, frame)


def test_scan_frames_decode_to_body_or_north() -> None:
    assert ObstacleScan.from_message(_scan_message(mavlink.MAV_FRAME_BODY_FRD)).frame is ScanFrame.BODY
    assert ObstacleScan.from_message(_scan_message(mavlink.MAV_FRAME_GLOBAL)).frame is ScanFrame.NORTH  # the default
    assert ObstacleScan.from_message(_scan_message(mavlink.MAV_FRAME_LOCAL_NED)).frame is ScanFrame.NORTH
    north = ObstacleScan(0, (math.inf,) * 72, frame=ScanFrame.NORTH)
    assert north.to_message().frame == mavlink.MAV_FRAME_LOCAL_NED
    assert ObstacleScan(0, (math.inf,) * 72).to_message().frame == mavlink.MAV_FRAME_BODY_FRD


def test_adsb_flags_become_booleans_and_back() -> None:
    m = mavlink.MAVLink_adsb_vehicle_message(0x100002, 473977420, 85455940, 0, 498000, 9000, 500, 0, b"RUAV2", 14, 0,
                                             mavlink.ADSB_FLAGS_VALID_COORDS | mavlink.ADSB_FLAGS_VALID_VELOCITY, 0)
    r = TrafficReport.from_message(m)
    assert (r.coords_valid, r.altitude_valid, r.heading_valid, r.velocity_valid, r.callsign_valid) == (
        True, False, False, True, False)  # fmt: skip
    assert r.to_message().flags == m.flags
    everything = TrafficReport(1, 47.0, 8.0, 500.0, 0.0, 0.0)
    assert everything.to_message().flags == (
        mavlink.ADSB_FLAGS_VALID_COORDS | mavlink.ADSB_FLAGS_VALID_ALTITUDE | mavlink.ADSB_FLAGS_VALID_HEADING
        | mavlink.ADSB_FLAGS_VALID_VELOCITY | mavlink.ADSB_FLAGS_VALID_CALLSIGN)  # fmt: skip


def test_fence_exclusions_are_decoded_in_plan_order() -> None:
    def item(seq: int, cmd: int, p1: float, lat: float, lon: float) -> MissionItem:
        return MissionItem(seq, INT, cmd, param1=p1, x=round(lat * 1e7), y=round(lon * 1e7), mission_type=FENCE)

    vertex = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    items = [
        item(0, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 100.0, 47.0, 8.0),  # bounds the area: not an obstacle
        item(1, vertex, 3, 47.001, 8.0), item(2, vertex, 3, 47.001, 8.001), item(3, vertex, 3, 47.002, 8.0),
        item(4, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 2.5, 47.0005, 8.0005),
        item(5, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, math.nan, 47.0, 8.0),  # no radius: nothing
    ]  # fmt: skip
    zones = fence_exclusions(items)
    assert [type(z) for z in zones] == [FencePolygon, FenceCircle]
    poly, circle = zones
    assert isinstance(poly, FencePolygon) and poly.seq == 1 and len(poly.vertices_lat_lon_deg) == 3
    assert isinstance(circle, FenceCircle) and circle.seq == 4 and circle.radius_m == 2.5
    assert math.isclose(circle.lat_deg, 47.0005) and math.isclose(circle.lon_deg, 8.0005)


def test_commander_answers_in_domain_terms_and_the_endpoint_maps_every_one() -> None:
    c = Commander()
    assert c.arm(converged=False) is CommandResult.DENIED
    assert c.start_mission() is CommandResult.DENIED
    assert all(isinstance(e.severity, Severity) for e in c.events) and len(c.events) == 2
    assert set(MAV_RESULT_OF) == set(CommandResult) and set(MAV_SEVERITY_OF) == set(Severity)
    assert MAV_RESULT_OF[CommandResult.DENIED] == mavlink.MAV_RESULT_DENIED
    assert MAV_SEVERITY_OF[Severity.CRITICAL] == mavlink.MAV_SEVERITY_CRITICAL


def test_every_mission_command_accepted_decodes_to_a_domain_command_and_back() -> None:
    assert set(SUPPORTED[MISSION]) == set(MAV_CMD_OF.values())  # what the protocol accepts is what is flown
    assert set(MAV_CMD_OF) == set(MissionCommand)
    for cmd in SUPPORTED[MISSION]:
        kind = MissionItem(0, INT, cmd).kind
        assert isinstance(kind, MissionCommand) and MAV_CMD_OF[kind] == cmd
        assert kind.is_nav is (cmd in NAV_COMMANDS) is (cmd not in DO_COMMANDS)
    assert MissionItem(0, INT, mavlink.MAV_CMD_NAV_WAYPOINT).kind is MissionCommand.WAYPOINT
    assert MissionItem(0, INT, mavlink.MAV_CMD_DO_JUMP).kind is MissionCommand.DO_JUMP
    assert not MissionCommand.DO_CHANGE_SPEED.is_nav and MissionCommand.LOITER_UNLIM.is_nav


def test_commands_the_fcc_does_not_fly_decode_to_none_and_are_refused() -> None:
    for cmd in (mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, mavlink.MAV_CMD_NAV_RALLY_POINT,
                mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT, mavlink.MAV_CMD_DO_SET_SERVO):  # fmt: skip
        item = MissionItem(0, INT, cmd, x=470000000, y=80000000, z=10.0)
        assert item.kind is None and not item.is_nav
        assert validate_item(item, 1) == mavlink.MAV_MISSION_UNSUPPORTED


def test_the_altitude_frame_decodes_to_above_home_or_above_sea_level() -> None:
    assert MissionItem(0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_NAV_WAYPOINT).z_above_home
    assert MissionItem(0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_CMD_NAV_WAYPOINT).z_above_home
    assert not MissionItem(0, INT, mavlink.MAV_CMD_NAV_WAYPOINT).z_above_home
    assert not MissionItem(0, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_WAYPOINT).z_above_home
