"""Mission items as they travel in MISSION_ITEM_INT: frozen values, constructors with units in their names.

An item holds exactly what goes on the wire: ``x``/``y`` are integers (degE7 for a position in a global frame,
metres x 1e4 in a local one, the plain value for a command without a position), params and ``z`` are float32
values (they are rounded to float32 when the item is made), so an item downloaded from a vehicle compares equal to
the item uploaded. NaN (the spec's "unset", e.g. a waypoint's yaw) compares equal to NaN here.

The position of a sequence is its index in the tuple of items: ``seq`` is not stored in the item.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import IntEnum

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge import mavlink_policy

M = mavlink


class MissionType(IntEnum):
    """MAV_MISSION_TYPE: the three plans a vehicle keeps apart (ALL only for clearing)."""

    MISSION = M.MAV_MISSION_TYPE_MISSION
    FENCE = M.MAV_MISSION_TYPE_FENCE
    RALLY = M.MAV_MISSION_TYPE_RALLY
    ALL = M.MAV_MISSION_TYPE_ALL


@dataclass(frozen=True, slots=True)
class Target:
    """Whom a request is for: a vehicle's system and component ids."""

    sysid: int
    compid: int = M.MAV_COMP_ID_AUTOPILOT1


GLOBAL_FRAMES = mavlink_policy.GLOBAL_FRAMES  # the shared table: terrain frames included (a vehicle may refuse them)
LOCAL_FRAMES = mavlink_policy.LOCAL_FRAMES
REL_ALT_INT = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
FENCE_FRAME = M.MAV_FRAME_GLOBAL_INT
RALLY_FRAME = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
POLYGON_VERTEX_COMMANDS = frozenset({M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                     M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION})  # fmt: skip
CIRCLE_COMMANDS = frozenset({M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION})
_INT32 = (-(2**31), 2**31 - 1)
_F32 = struct.Struct("<f")


def f32(value: float) -> float:
    """``value`` as a float32 holds it (what a MAVLink float field carries); NaN and infinities pass."""
    value = float(value)
    if not math.isfinite(value):
        return value
    try:
        return _F32.unpack(_F32.pack(value))[0]
    except OverflowError:
        return math.copysign(math.inf, value)


def has_location(command: int) -> bool:
    """Whether the command's x/y are a position (MAVLink's ``hasLocation``; unknown commands: yes, as MAVProxy)."""
    entry = M.enums["MAV_CMD"].get(command)
    return True if entry is None else bool(getattr(entry, "has_location", True))


def position_scale(command: int, frame: int) -> float:
    """The factor between x/y in float form (degrees, metres) and their MISSION_ITEM_INT integers."""
    if not has_location(command):
        return 1.0
    return 1e4 if frame in LOCAL_FRAMES else 1e7


def _nan_key(v: float) -> object:
    return "nan" if math.isnan(v) else v


@dataclass(frozen=True, eq=False, slots=True)
class MissionItem:
    """One MISSION_ITEM_INT, without seq, target and mission type (the plan it is in gives those)."""

    command: int
    frame: int = REL_ALT_INT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    autocontinue: bool = True
    current: bool = False

    def __post_init__(self) -> None:
        for name in ("param1", "param2", "param3", "param4", "z"):
            object.__setattr__(self, name, f32(getattr(self, name)))
        for name in ("x", "y"):
            v = getattr(self, name)
            if isinstance(v, float):
                if not math.isfinite(v) or v != int(v):
                    raise ValueError(f"mission item {name} must be an integer (got {v!r})")
                v = int(v)
            if not _INT32[0] <= v <= _INT32[1]:
                raise ValueError(f"mission item {name} = {v} is out of the int32 range")
            object.__setattr__(self, name, int(v))
        object.__setattr__(self, "command", int(self.command))
        object.__setattr__(self, "frame", int(self.frame))
        object.__setattr__(self, "autocontinue", bool(self.autocontinue))
        object.__setattr__(self, "current", bool(self.current))

    # --- equality with NaN == NaN -------------------------------------------------------------------------------
    def _key(self) -> tuple:
        return (self.command, self.frame, _nan_key(self.param1), _nan_key(self.param2), _nan_key(self.param3),
                _nan_key(self.param4), self.x, self.y, _nan_key(self.z), self.autocontinue, self.current)  # fmt: skip

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MissionItem):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    # --- readable views ---------------------------------------------------------------------------------------
    @property
    def params(self) -> tuple[float, float, float, float]:
        return self.param1, self.param2, self.param3, self.param4

    @property
    def is_global(self) -> bool:
        return self.frame in GLOBAL_FRAMES and has_location(self.command)

    @property
    def lat_deg(self) -> float:
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.y * 1e-7

    @property
    def alt_m(self) -> float:
        return self.z

    @property
    def command_name(self) -> str:
        entry = M.enums["MAV_CMD"].get(self.command)
        return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"CMD_{self.command}"

    def position_values(self) -> tuple[float, float]:
        """x and y in float form: degrees, metres, or the plain value (what MISSION_ITEM and files carry)."""
        scale = position_scale(self.command, self.frame)
        if scale == 1.0:
            return float(self.x), float(self.y)
        return self.x / scale, self.y / scale

    def with_current(self, current: bool) -> MissionItem:
        return MissionItem(self.command, self.frame, self.param1, self.param2, self.param3, self.param4, self.x, self.y,
                           self.z, self.autocontinue, current)  # fmt: skip

    # --- wire forms -------------------------------------------------------------------------------------------
    @classmethod
    def from_values(cls, command: int, frame: int, params: Sequence[float], x_value: float, y_value: float,
                    z: float, autocontinue: bool = True, current: bool = False) -> MissionItem:  # fmt: skip
        """An item from the float form of files and MISSION_ITEM (degrees for a global position)."""
        scale = position_scale(command, frame)
        xs, ys = float(x_value), float(y_value)
        for name, v in (("x (latitude)", xs), ("y (longitude)", ys)):
            if not math.isfinite(v):
                raise ValueError(f"{name} is {v}: a position must be a finite number")
        p1, p2, p3, p4 = params
        return cls(command, frame, p1, p2, p3, p4, round(xs * scale), round(ys * scale), z, autocontinue, current)

    @classmethod
    def from_message(cls, m: mavlink.MAVLink_message) -> MissionItem:
        """From a MISSION_ITEM_INT, or a legacy MISSION_ITEM (float position)."""
        if m.get_type() == "MISSION_ITEM":
            return cls.from_values(m.command, m.frame, (m.param1, m.param2, m.param3, m.param4), m.x, m.y, m.z,
                                   bool(m.autocontinue), bool(m.current))  # fmt: skip
        return cls(m.command, m.frame, m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z, bool(m.autocontinue),
                   bool(m.current))  # fmt: skip

    def to_message(self, seq: int, target_system: int, target_component: int,
                   mission_type: int) -> mavlink.MAVLink_mission_item_int_message:  # fmt: skip
        return M.MAVLink_mission_item_int_message(
            target_system, target_component, seq, self.frame, self.command, int(self.current), int(self.autocontinue),
            self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z, mission_type,
        )  # fmt: skip

    def to_float_message(self, seq: int, target_system: int, target_component: int,
                         mission_type: int) -> mavlink.MAVLink_mission_item_message:  # fmt: skip
        x, y = self.position_values()
        return M.MAVLink_mission_item_message(
            target_system, target_component, seq, self.frame, self.command, int(self.current), int(self.autocontinue),
            self.param1, self.param2, self.param3, self.param4, x, y, self.z, mission_type,
        )  # fmt: skip

    def __str__(self) -> str:
        x, y = self.position_values()
        pos = f" at {x:.7f}, {y:.7f}, {self.z:g} m" if self.is_global else ""
        return f"{self.command_name}{pos}"


def _deg7(v: float, what: str) -> int:
    if not math.isfinite(v):
        raise ValueError(f"{what} is {v}: must be a finite number of degrees")
    return round(v * 1e7)


# --- constructors --------------------------------------------------------------------------------------------------
def waypoint(lat_deg: float, lon_deg: float, alt_m: float, *, hold_s: float = 0.0, acceptance_radius_m: float = 0.0,
             yaw_deg: float = math.nan, frame: int = REL_ALT_INT) -> MissionItem:  # fmt: skip
    """MAV_CMD_NAV_WAYPOINT; ``alt_m`` above home in the default frame (GLOBAL_RELATIVE_ALT_INT)."""
    return MissionItem(M.MAV_CMD_NAV_WAYPOINT, frame, hold_s, acceptance_radius_m, 0.0, yaw_deg,
                       _deg7(lat_deg, "latitude"), _deg7(lon_deg, "longitude"), alt_m)  # fmt: skip


def takeoff(alt_m: float, lat_deg: float = 0.0, lon_deg: float = 0.0, *, yaw_deg: float = math.nan,
            frame: int = REL_ALT_INT) -> MissionItem:  # fmt: skip
    """MAV_CMD_NAV_TAKEOFF to ``alt_m``; latitude and longitude 0 mean "where the vehicle is"."""
    return MissionItem(M.MAV_CMD_NAV_TAKEOFF, frame, 0.0, 0.0, 0.0, yaw_deg, _deg7(lat_deg, "latitude"),
                       _deg7(lon_deg, "longitude"), alt_m)  # fmt: skip


def land(lat_deg: float = 0.0, lon_deg: float = 0.0, *, yaw_deg: float = math.nan,
         frame: int = REL_ALT_INT) -> MissionItem:  # fmt: skip
    """MAV_CMD_NAV_LAND at a point (0, 0: where the vehicle is)."""
    return MissionItem(M.MAV_CMD_NAV_LAND, frame, 0.0, 0.0, 0.0, yaw_deg, _deg7(lat_deg, "latitude"),
                       _deg7(lon_deg, "longitude"), 0.0)  # fmt: skip


def loiter_time(lat_deg: float, lon_deg: float, alt_m: float, hold_s: float, *,
                frame: int = REL_ALT_INT) -> MissionItem:  # fmt: skip
    return MissionItem(M.MAV_CMD_NAV_LOITER_TIME, frame, hold_s, 0.0, 0.0, math.nan, _deg7(lat_deg, "latitude"),
                       _deg7(lon_deg, "longitude"), alt_m)  # fmt: skip


def return_to_launch() -> MissionItem:
    return MissionItem(M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_FRAME_MISSION)


def change_speed(speed_m_s: float, *, ground: bool = True) -> MissionItem:
    """MAV_CMD_DO_CHANGE_SPEED: param1 speed type (1 ground, 0 air), param2 the speed, param3 -1 (throttle as is)."""
    return MissionItem(M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_FRAME_MISSION, 1.0 if ground else 0.0, speed_m_s, -1.0)


def do_jump(target_seq: int, repeat: int) -> MissionItem:
    return MissionItem(M.MAV_CMD_DO_JUMP, M.MAV_FRAME_MISSION, float(target_seq), float(repeat))


def fence_circle(lat_deg: float, lon_deg: float, radius_m: float, *, inclusion: bool) -> MissionItem:
    cmd = M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if inclusion else M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    return MissionItem(cmd, FENCE_FRAME, radius_m, 0.0, 0.0, 0.0, _deg7(lat_deg, "latitude"),
                       _deg7(lon_deg, "longitude"), 0.0)  # fmt: skip


def fence_polygon(vertices_deg: Iterable[tuple[float, float]], *, inclusion: bool) -> tuple[MissionItem, ...]:
    """A polygon as its vertex items: each carries the vertex count in param1 (at least 3)."""
    pts = list(vertices_deg)
    if len(pts) < 3:
        raise ValueError(f"a fence polygon needs at least 3 vertices (got {len(pts)})")
    cmd = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    return tuple(MissionItem(cmd, FENCE_FRAME, float(len(pts)), 0.0, 0.0, 0.0, _deg7(lat, "latitude"),
                             _deg7(lon, "longitude"), 0.0) for lat, lon in pts)  # fmt: skip


def fence_return_point(lat_deg: float, lon_deg: float, alt_m: float) -> MissionItem:
    return MissionItem(M.MAV_CMD_NAV_FENCE_RETURN_POINT, RALLY_FRAME, 0.0, 0.0, 0.0, 0.0, _deg7(lat_deg, "latitude"),
                       _deg7(lon_deg, "longitude"), alt_m)  # fmt: skip


def rally_point(lat_deg: float, lon_deg: float, alt_m: float) -> MissionItem:
    return MissionItem(M.MAV_CMD_NAV_RALLY_POINT, RALLY_FRAME, 0.0, 0.0, 0.0, 0.0, _deg7(lat_deg, "latitude"),
                       _deg7(lon_deg, "longitude"), alt_m)  # fmt: skip
