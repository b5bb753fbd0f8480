"""What a GCS knows of each vehicle, from its messages: frozen snapshots built from the latest of each kind.

``TelemetryWatcher`` runs in the link's receiving thread and keeps, per system id, the latest HEARTBEAT,
GLOBAL_POSITION_INT, ATTITUDE, GPS_RAW_INT, HOME_POSITION, EXTENDED_SYS_STATE, SYS_STATUS and MISSION_CURRENT,
the MISSION_ITEM_REACHED sequence and the recent STATUSTEXT lines. ``snapshot(sysid)`` gives a ``VehicleState``.

Mode names: for an autopilot that reports MAV_AUTOPILOT_GENERIC with custom modes (ruav-fcc does) the names are
ruav-fcc's (docs/fcc.md: STANDBY 1, TAKEOFF 2, MISSION 3, HOLD 4, RTL 5, LAND 6); for ArduPilot and PX4 they are
pymavlink's (``mavutil.mode_string_v10``).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field

from pymavlink import mavutil  # the gcs package has imported the MAVLink policy (MAVLink 2) before this
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.mavlink_policy import FlightMode

M = mavlink
RUAV_MODES = {int(mode): mode.name for mode in FlightMode}  # the FCC's modes, from the shared table
STATUSTEXT_KEPT = 50
REACHED_KEPT = 1024
NOT_VEHICLES = frozenset({M.MAV_TYPE_GCS, M.MAV_TYPE_GIMBAL, M.MAV_TYPE_ADSB, M.MAV_TYPE_ONBOARD_CONTROLLER,
                          M.MAV_TYPE_CAMERA, M.MAV_TYPE_ANTENNA_TRACKER})  # fmt: skip
AIRBORNE_STATES = frozenset({M.MAV_LANDED_STATE_IN_AIR, M.MAV_LANDED_STATE_TAKEOFF, M.MAV_LANDED_STATE_LANDING})


@dataclass(frozen=True, slots=True)
class Position:
    """GLOBAL_POSITION_INT in units: degrees, metres, metres per second (NED)."""

    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    relative_alt_m: float
    north_speed_m_s: float
    east_speed_m_s: float
    down_speed_m_s: float
    heading_deg: float | None
    time_boot_ms: int

    @property
    def ground_speed_m_s(self) -> float:
        return math.hypot(self.north_speed_m_s, self.east_speed_m_s)


@dataclass(frozen=True, slots=True)
class Attitude:
    roll_rad: float
    pitch_rad: float
    yaw_rad: float


@dataclass(frozen=True, slots=True)
class GpsInfo:
    fix_type: int
    satellites_visible: int
    eph_m: float | None


@dataclass(frozen=True, slots=True)
class HomePosition:
    lat_deg: float
    lon_deg: float
    alt_msl_m: float


@dataclass(frozen=True, slots=True)
class MissionProgress:
    """MISSION_CURRENT (seq, total, MISSION_STATE) and the MISSION_ITEM_REACHED seqs seen, in order."""

    current_seq: int | None = None
    total: int | None = None
    state: int | None = None
    reached: tuple[int, ...] = ()

    @property
    def last_reached(self) -> int | None:
        return self.reached[-1] if self.reached else None

    @property
    def complete(self) -> bool:
        return self.state == M.MISSION_STATE_COMPLETE


@dataclass(frozen=True, slots=True)
class StatusText:
    severity: int
    text: str
    received_s: float  # time.monotonic()


@dataclass(frozen=True, slots=True)
class VehicleState:
    sysid: int
    compid: int
    vehicle_type: int
    autopilot: int
    base_mode: int
    custom_mode: int
    system_status: int
    mode_name: str
    heartbeat_s: float  # time.monotonic() of the last HEARTBEAT
    heartbeats: int
    landed_state: int | None = None
    position: Position | None = None
    attitude: Attitude | None = None
    gps: GpsInfo | None = None
    home: HomePosition | None = None
    mission: MissionProgress = field(default_factory=MissionProgress)
    status_texts: tuple[StatusText, ...] = ()
    errors_comm: int | None = None  # SYS_STATUS.errors_comm

    @property
    def armed(self) -> bool:
        return bool(self.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def heartbeat_age_s(self) -> float:
        return time.monotonic() - self.heartbeat_s

    @property
    def in_air(self) -> bool | None:
        """From EXTENDED_SYS_STATE; None when the vehicle does not send it."""
        return None if self.landed_state is None else self.landed_state in AIRBORNE_STATES

    @property
    def landed_state_name(self) -> str:
        if self.landed_state is None:
            return "unknown"
        entry = M.enums["MAV_LANDED_STATE"].get(self.landed_state)
        return entry.name.removeprefix("MAV_LANDED_STATE_").lower() if entry else str(self.landed_state)


def mode_name(hb: mavlink.MAVLink_heartbeat_message) -> str:
    if hb.autopilot == M.MAV_AUTOPILOT_GENERIC and hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return RUAV_MODES.get(hb.custom_mode, f"custom {hb.custom_mode}")
    return str(mavutil.mode_string_v10(hb))


def _text(v: bytes | str) -> str:
    return v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)


@dataclass
class _Vehicle:
    sysid: int
    compid: int
    heartbeat: mavlink.MAVLink_heartbeat_message
    heartbeat_s: float
    heartbeats: int = 1
    landed_state: int | None = None
    position: Position | None = None
    attitude: Attitude | None = None
    gps: GpsInfo | None = None
    home: HomePosition | None = None
    mission_seq: int | None = None
    mission_total: int | None = None
    mission_state: int | None = None
    reached: deque[int] = field(default_factory=lambda: deque(maxlen=REACHED_KEPT))
    texts: deque[StatusText] = field(default_factory=lambda: deque(maxlen=STATUSTEXT_KEPT))
    errors_comm: int | None = None
    latest: dict[str, mavlink.MAVLink_message] = field(default_factory=dict)  # the last message of each type


class TelemetryWatcher:
    """Latest state per vehicle; ``update`` from the receiving thread, snapshots from any thread."""

    def __init__(self) -> None:
        self._vehicles: dict[int, _Vehicle] = {}
        self.changed = threading.Condition()

    def sysids(self) -> list[int]:
        with self.changed:
            return sorted(self._vehicles)

    def knows(self, sysid: int) -> bool:
        return sysid in self._vehicles

    def latest(self, sysid: int, kind: str) -> mavlink.MAVLink_message | None:
        """The last message of type ``kind`` (``"HEARTBEAT"``, ``"GLOBAL_POSITION_INT"``...) from ``sysid``."""
        with self.changed:
            v = self._vehicles.get(sysid)
            return None if v is None else v.latest.get(kind)

    def snapshot(self, sysid: int) -> VehicleState | None:
        with self.changed:
            v = self._vehicles.get(sysid)
            if v is None:
                return None
            hb = v.heartbeat
            return VehicleState(
                v.sysid, v.compid, hb.type, hb.autopilot, hb.base_mode, hb.custom_mode, hb.system_status,
                mode_name(hb), v.heartbeat_s, v.heartbeats, v.landed_state, v.position, v.attitude, v.gps, v.home,
                MissionProgress(v.mission_seq, v.mission_total, v.mission_state, tuple(v.reached)), tuple(v.texts),
                v.errors_comm,
            )  # fmt: skip

    def update(self, m: mavlink.MAVLink_message) -> None:
        kind = m.get_type()
        sysid = m.get_srcSystem()
        with self.changed:
            v = self._vehicles.get(sysid)
            if kind == "HEARTBEAT":
                if m.type in NOT_VEHICLES or m.autopilot == M.MAV_AUTOPILOT_INVALID:
                    return
                now = time.monotonic()
                if v is None:
                    v = self._vehicles[sysid] = _Vehicle(sysid, m.get_srcComponent(), m, now)
                    v.latest[kind] = m
                elif m.get_srcComponent() == v.compid or m.get_srcComponent() == M.MAV_COMP_ID_AUTOPILOT1:
                    v.compid = m.get_srcComponent()  # the autopilot's component wins over others of the system
                    v.heartbeat, v.heartbeat_s = m, now
                    v.heartbeats += 1
                    v.latest[kind] = m
                else:
                    return
                self.changed.notify_all()
                return
            if v is None:
                return
            if m.get_srcComponent() == v.compid:
                v.latest[kind] = m
            if kind == "GLOBAL_POSITION_INT":
                v.position = Position(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3, m.relative_alt * 1e-3, m.vx * 0.01,
                                      m.vy * 0.01, m.vz * 0.01, None if m.hdg == 65535 else m.hdg * 0.01,
                                      m.time_boot_ms)  # fmt: skip
            elif kind == "ATTITUDE":
                v.attitude = Attitude(m.roll, m.pitch, m.yaw)
            elif kind == "GPS_RAW_INT":
                v.gps = GpsInfo(m.fix_type, m.satellites_visible, None if m.eph == 65535 else m.eph * 0.01)
            elif kind == "HOME_POSITION":
                v.home = HomePosition(m.latitude * 1e-7, m.longitude * 1e-7, m.altitude * 1e-3)
            elif kind == "EXTENDED_SYS_STATE":
                v.landed_state = m.landed_state
            elif kind == "SYS_STATUS":
                v.errors_comm = m.errors_comm
            elif kind == "MISSION_CURRENT":
                v.mission_seq, v.mission_total = m.seq, getattr(m, "total", None)
                v.mission_state = getattr(m, "mission_state", None)
            elif kind == "MISSION_ITEM_REACHED":
                v.reached.append(m.seq)
            elif kind == "STATUSTEXT":
                v.texts.append(StatusText(m.severity, _text(m.text), time.monotonic()))
            else:
                return
            self.changed.notify_all()
