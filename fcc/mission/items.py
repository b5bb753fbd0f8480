"""Mission items as stored by the FCC: the fields of MISSION_ITEM_INT, frozen, and their validation.

An item keeps exactly what the GCS sent (integer degE7 latitude and longitude in global frames), so a download
gives back the upload unchanged. ``validate_item`` returns the MAV_MISSION_RESULT the mission protocol answers
with: the spec's codes, e.g. MAV_MISSION_INVALID_PARAM5_X for a latitude out of range. This module is the edge of
the stored plan: ``MissionItem.kind`` decodes the wire command into a ``MissionCommand`` and
``MissionItem.z_above_home`` the altitude frame, so the flight logic (commander, sequencer) never sees a MAV_CMD or
MAV_FRAME number.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from enum import Enum

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.mavlink_policy import GLOBAL_FRAMES, RELATIVE_ALT_FRAMES, TERRAIN_FRAMES

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY

# The frames flown: every global frame of the shared table but those above terrain (the FCC has no terrain model,
# so a terrain-relative item is refused with MAV_MISSION_UNSUPPORTED_FRAME).
FLOWN_FRAMES = GLOBAL_FRAMES - TERRAIN_FRAMES


class MissionCommand(Enum):
    """A mission item the FCC flies (a navigation command) or executes as it passes (a DO_ command): the domain
    form of MISSION_ITEM_INT.command, decoded by ``MissionItem.kind``."""

    WAYPOINT = "waypoint"
    TAKEOFF = "takeoff"
    LAND = "land"
    RETURN_TO_LAUNCH = "return to launch"
    LOITER_TIME = "loiter time"
    LOITER_UNLIM = "loiter unlimited"
    DO_CHANGE_SPEED = "change speed"
    DO_JUMP = "jump"

    @property
    def is_nav(self) -> bool:
        """A navigation item (flown until reached), not a DO_ item (executed when the sequencer passes it)."""
        return self not in (MissionCommand.DO_CHANGE_SPEED, MissionCommand.DO_JUMP)


# The one table between the two: MissionItem.kind decodes with it, and the mission protocol accepts exactly these.
MISSION_COMMAND_OF: dict[int, MissionCommand] = {
    mavlink.MAV_CMD_NAV_WAYPOINT: MissionCommand.WAYPOINT,
    mavlink.MAV_CMD_NAV_TAKEOFF: MissionCommand.TAKEOFF,
    mavlink.MAV_CMD_NAV_LAND: MissionCommand.LAND,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: MissionCommand.RETURN_TO_LAUNCH,
    mavlink.MAV_CMD_NAV_LOITER_TIME: MissionCommand.LOITER_TIME,
    mavlink.MAV_CMD_NAV_LOITER_UNLIM: MissionCommand.LOITER_UNLIM,
    mavlink.MAV_CMD_DO_CHANGE_SPEED: MissionCommand.DO_CHANGE_SPEED,
    mavlink.MAV_CMD_DO_JUMP: MissionCommand.DO_JUMP,
}
MAV_CMD_OF: dict[MissionCommand, int] = {kind: cmd for cmd, kind in MISSION_COMMAND_OF.items()}
NAV_COMMANDS = frozenset(cmd for cmd, kind in MISSION_COMMAND_OF.items() if kind.is_nav)
DO_COMMANDS = frozenset(cmd for cmd, kind in MISSION_COMMAND_OF.items() if not kind.is_nav)
FENCE_COMMANDS = frozenset({
    mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT,
    mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
    mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
})
POLYGON_VERTICES = frozenset({
    mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
})
RALLY_COMMANDS = frozenset({mavlink.MAV_CMD_NAV_RALLY_POINT})
FENCE_CIRCLE_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
FENCE_POLYGON_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
SUPPORTED = {MISSION: NAV_COMMANDS | DO_COMMANDS, FENCE: FENCE_COMMANDS, RALLY: RALLY_COMMANDS}
# Commands without a position: their x, y, z are not checked.
POSITIONLESS = frozenset({mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_DO_JUMP,
                          mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH})  # fmt: skip

MAX_ALTITUDE_M = 10_000.0


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One MISSION_ITEM_INT, field for field (x, y in degE7 for global frames, z in metres)."""

    seq: int
    frame: int
    command: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    current: int = 0
    autocontinue: int = 1
    mission_type: int = MISSION

    @property
    def lat_deg(self) -> float:
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.y * 1e-7

    @property
    def has_position(self) -> bool:
        return self.command not in POSITIONLESS and not (self.x == 0 and self.y == 0)

    @property
    def kind(self) -> MissionCommand | None:
        """The command as the flight logic sees it; None for one the FCC does not fly (fence and rally items)."""
        return MISSION_COMMAND_OF.get(self.command)

    @property
    def is_nav(self) -> bool:
        """A navigation item the FCC flies (not a DO_ item, nor a fence or rally item)."""
        return self.command in NAV_COMMANDS  # the table's navigation commands: the same as kind.is_nav, cheaper

    @property
    def z_above_home(self) -> bool:
        """z is a height above home (the RELATIVE_ALT frames), else an altitude above mean sea level."""
        return self.frame in RELATIVE_ALT_FRAMES


def validate_item(item: MissionItem, count: int) -> int:
    """The MAV_MISSION_RESULT for one item of a plan of ``count`` items (MAV_MISSION_ACCEPTED when good)."""
    if item.command not in SUPPORTED.get(item.mission_type, frozenset()):
        return mavlink.MAV_MISSION_UNSUPPORTED
    if item.command not in POSITIONLESS and item.frame not in FLOWN_FRAMES:
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    params = (item.param1, item.param2, item.param3, item.param4)
    for i, value in enumerate(params):
        # NaN is the spec's "unset" in params 1-4 of many commands (e.g. yaw of NAV_WAYPOINT); inf never is.
        if math.isinf(value):
            return mavlink.MAV_MISSION_INVALID_PARAM1 + i
    if not math.isfinite(item.z):
        return mavlink.MAV_MISSION_INVALID_PARAM7
    cmd = item.command
    if cmd not in POSITIONLESS:
        if not -900_000_000 <= item.x <= 900_000_000:
            return mavlink.MAV_MISSION_INVALID_PARAM5_X
        if not -1_800_000_000 <= item.y <= 1_800_000_000:
            return mavlink.MAV_MISSION_INVALID_PARAM6_Y
        if abs(item.z) > MAX_ALTITUDE_M:
            return mavlink.MAV_MISSION_INVALID_PARAM7
    if cmd == mavlink.MAV_CMD_DO_JUMP:
        target, repeat = item.param1, item.param2
        if not (math.isfinite(target) and target == int(target) and 0 <= target < count and target != item.seq):
            return mavlink.MAV_MISSION_INVALID_PARAM1
        if not (math.isfinite(repeat) and repeat == int(repeat) and repeat >= -1):
            return mavlink.MAV_MISSION_INVALID_PARAM2
    elif cmd == mavlink.MAV_CMD_DO_CHANGE_SPEED:
        if not (math.isfinite(item.param2) and (item.param2 == -1 or 0.0 < item.param2 <= 30.0)):
            return mavlink.MAV_MISSION_INVALID_PARAM2
    elif cmd == mavlink.MAV_CMD_NAV_LOITER_TIME:
        if not (math.isfinite(item.param1) and item.param1 >= 0.0):
            return mavlink.MAV_MISSION_INVALID_PARAM1
    elif cmd in (mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION):
        if not (math.isfinite(item.param1) and item.param1 > 0.0):
            return mavlink.MAV_MISSION_INVALID_PARAM1
    elif cmd in POLYGON_VERTICES and not (
        math.isfinite(item.param1) and item.param1 >= 3 and item.param1 == int(item.param1)
    ):
        return mavlink.MAV_MISSION_INVALID_PARAM1
    return mavlink.MAV_MISSION_ACCEPTED


def validate_plan(items: tuple[MissionItem, ...]) -> tuple[int, int]:
    """(MAV_MISSION_RESULT, index of the first bad item or -1) for a whole plan: items, then polygon structure."""
    for i, item in enumerate(items):
        if item.seq != i:
            return mavlink.MAV_MISSION_INVALID_SEQUENCE, i
        result = validate_item(item, len(items))
        if result != mavlink.MAV_MISSION_ACCEPTED:
            return result, i
    # Polygon vertices come in runs of exactly param1 items of the same command.
    i = 0
    while i < len(items):
        if items[i].command in POLYGON_VERTICES:
            n = int(items[i].param1)
            run = items[i : i + n]
            if len(run) < n or any(it.command != items[i].command or int(it.param1) != n for it in run):
                return mavlink.MAV_MISSION_INVALID_PARAM1, i
            i += n
        else:
            i += 1
    return mavlink.MAV_MISSION_ACCEPTED, -1


# --- the fence's exclusion zones, decoded from their MAV_CMDs for the obstacle picture ------------------------


@dataclass(frozen=True, slots=True)
class FenceCircle:
    """An exclusion circle (MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: param1 the radius, x/y the centre)."""

    seq: int
    lat_deg: float
    lon_deg: float
    radius_m: float


@dataclass(frozen=True, slots=True)
class FencePolygon:
    """An exclusion polygon (a run of MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION); ``seq`` of its first vertex."""

    seq: int
    vertices_lat_lon_deg: tuple[tuple[float, float], ...]


FenceExclusion = FenceCircle | FencePolygon


def fence_exclusions(items: Iterable[MissionItem]) -> tuple[FenceExclusion, ...]:
    """The fence's exclusion zones in plan order: circles with a positive finite radius, polygons of three or more
    vertices (a run as long as its first vertex's param1 says, else one item). Inclusion zones bound the flight
    area and are not returned; neither is anything else."""
    items = list(items)
    out: list[FenceExclusion] = []
    i = 0
    while i < len(items):
        it = items[i]
        if it.command == FENCE_CIRCLE_EXCLUSION and math.isfinite(it.param1) and it.param1 > 0.0:
            out.append(FenceCircle(it.seq, it.lat_deg, it.lon_deg, float(it.param1)))
        elif it.command == FENCE_POLYGON_EXCLUSION:
            count = int(it.param1) if math.isfinite(it.param1) and it.param1 >= 3 else 1
            run = [v for v in items[i : i + count] if v.command == FENCE_POLYGON_EXCLUSION]
            if len(run) >= 3:
                out.append(FencePolygon(it.seq, tuple((v.lat_deg, v.lon_deg) for v in run)))
            i += max(len(run), 1)
            continue
        i += 1
    return tuple(out)
