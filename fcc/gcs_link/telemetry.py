"""Telemetry a GCS sees: messages built from the flight computer's state, and the rates they are sent at.

Builders are pure functions of the FlightComputer's state; ``StreamRates`` keeps one interval per message id,
set by MAV_CMD_SET_MESSAGE_INTERVAL or REQUEST_DATA_STREAM and counted in wall-clock seconds (a GCS lives in wall
time); the time fields inside (time_boot_ms, time_usec) are simulated time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from fcc.commander import FlightMode
from fcc.core import FlightComputer
from fcc.nav_state import NavState

M = mavlink
SENSORS_PRESENT = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | M.MAV_SYS_STATUS_AHRS
)  # fmt: skip


def time_boot_ms(fc: FlightComputer) -> int:
    return (fc.time_usec // 1000) & 0xFFFFFFFF


def heartbeat(fc: FlightComputer) -> mavlink.MAVLink_heartbeat_message:
    cmd = fc.commander
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED | M.MAV_MODE_FLAG_AUTO_ENABLED \
        | M.MAV_MODE_FLAG_STABILIZE_ENABLED | M.MAV_MODE_FLAG_HIL_ENABLED
    if cmd.armed:
        base |= M.MAV_MODE_FLAG_SAFETY_ARMED
    if fc.estimator.imu_failed:
        state = M.MAV_STATE_EMERGENCY
    elif cmd.armed:
        state = M.MAV_STATE_ACTIVE
    elif fc.nav is None:
        state = M.MAV_STATE_BOOT
    else:
        state = M.MAV_STATE_STANDBY
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_HELICOPTER, M.MAV_AUTOPILOT_GENERIC, base, int(cmd.mode), state, 3)


def sys_status(fc: FlightComputer, hil_ok: bool, drop_rate_comm: int = 0,
               errors_comm: int = 0) -> mavlink.MAVLink_sys_status_message:  # fmt: skip
    healthy = SENSORS_PRESENT
    if fc.estimator.imu_failed or not hil_ok:
        healthy &= ~(M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_AHRS)
    if not fc.estimator.gps_ok():
        healthy &= ~M.MAV_SYS_STATUS_SENSOR_GPS
    return M.MAVLink_sys_status_message(
        SENSORS_PRESENT, SENSORS_PRESENT, healthy, 0, 16800, -1, -1, drop_rate_comm, min(errors_comm, 0xFFFF), 0, 0,
        0, 0,
    )  # load, battery voltage (mV), current unknown, remaining unknown; errors_comm: bad or rejected GCS frames


def attitude(fc: FlightComputer, nav: NavState) -> mavlink.MAVLink_attitude_message:
    roll, pitch, yaw = nav.euler_rad
    p, q, r = nav.body_rates_frd_rad_s
    return M.MAVLink_attitude_message(time_boot_ms(fc), roll, pitch, yaw, p, q, r)


def global_position_int(fc: FlightComputer, nav: NavState) -> mavlink.MAVLink_global_position_int_message | None:
    frame = fc.estimator.frame
    if frame is None:
        return None
    n, e, d = nav.position_ned_m
    geo = frame.to_geodetic(n, e, d)
    home_d = fc.commander.home_ned_m[2] if fc.commander.home_ned_m is not None else 0.0
    vn, ve, vd = nav.velocity_ned_m_s
    hdg = round(math.degrees(nav.yaw_rad) * 100) % 36000
    return M.MAVLink_global_position_int_message(
        time_boot_ms(fc), round(geo.lat_deg * 1e7), round(geo.lon_deg * 1e7), round(geo.alt_msl_m * 1000),
        round((home_d - d) * 1000), _cm(vn), _cm(ve), _cm(vd), hdg,
    )  # fmt: skip


def local_position_ned(fc: FlightComputer, nav: NavState) -> mavlink.MAVLink_local_position_ned_message:
    return M.MAVLink_local_position_ned_message(time_boot_ms(fc), *nav.position_ned_m, *nav.velocity_ned_m_s)


def gps_raw_int(fc: FlightComputer) -> mavlink.MAVLink_gps_raw_int_message | None:
    fix = fc.last_gps
    if fix is None:
        return None
    vn, ve, _ = fix.velocity_ned_m_s
    speed = math.hypot(vn, ve)
    cog = round((math.degrees(math.atan2(ve, vn)) % 360.0) * 100) if speed > 0.2 else 65535
    fix_type = fix.fix_type if fc.estimator.gps_ok() else M.GPS_FIX_TYPE_NO_FIX
    return M.MAVLink_gps_raw_int_message(
        fix.time_usec, fix_type, round(fix.lat_deg * 1e7), round(fix.lon_deg * 1e7), round(fix.alt_msl_m * 1000),
        65535 if fix.eph_m is None else round(fix.eph_m * 100), 65535 if fix.epv_m is None else round(fix.epv_m * 100),
        round(speed * 100), cog, fix.satellites_visible,
    )  # fmt: skip


def vfr_hud(fc: FlightComputer, nav: NavState) -> mavlink.MAVLink_vfr_hud_message:
    vn, ve, vd = nav.velocity_ned_m_s
    speed = math.hypot(vn, ve)
    heading = round(math.degrees(nav.yaw_rad)) % 360
    throttle = round((fc.last_output.collective + 1.0) * 50.0)
    frame = fc.estimator.frame
    alt = (frame.home.alt_msl_m if frame else 0.0) - nav.position_ned_m[2]
    return M.MAVLink_vfr_hud_message(speed, speed, heading, throttle, alt, -vd)


def home_position(fc: FlightComputer) -> mavlink.MAVLink_home_position_message | None:
    frame = fc.estimator.frame
    home = fc.commander.home_ned_m or ((0.0, 0.0, 0.0) if frame is not None else None)
    if frame is None or home is None:
        return None
    geo = frame.to_geodetic(*home)
    return M.MAVLink_home_position_message(
        round(geo.lat_deg * 1e7), round(geo.lon_deg * 1e7), round(geo.alt_msl_m * 1000), home[0], home[1], home[2],
        [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, fc.time_usec,
    )  # fmt: skip


def extended_sys_state(fc: FlightComputer) -> mavlink.MAVLink_extended_sys_state_message:
    cmd = fc.commander
    if not cmd.armed or (fc.nav is not None and fc.nav.on_ground and cmd.mode == FlightMode.STANDBY):
        landed = M.MAV_LANDED_STATE_ON_GROUND
    elif cmd.mode == FlightMode.TAKEOFF:
        landed = M.MAV_LANDED_STATE_TAKEOFF
    elif cmd.mode == FlightMode.LAND:  # RTL ends by entering LAND
        landed = M.MAV_LANDED_STATE_LANDING
    else:
        landed = M.MAV_LANDED_STATE_IN_AIR
    return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED, landed)


def mission_current(fc: FlightComputer) -> mavlink.MAVLink_mission_current_message:
    cmd = fc.commander
    total = len(cmd.mission)
    seq = min(cmd.sequencer.current_seq, max(total - 1, 0))
    if total == 0:
        state = M.MISSION_STATE_NO_MISSION
    elif cmd.sequencer.finished:
        state = M.MISSION_STATE_COMPLETE
    elif cmd.mode == FlightMode.MISSION:
        state = M.MISSION_STATE_ACTIVE
    else:
        state = M.MISSION_STATE_NOT_STARTED if cmd.sequencer.current_seq == 0 else M.MISSION_STATE_PAUSED
    in_mission = 1 if cmd.mode == FlightMode.MISSION else 2
    return M.MAVLink_mission_current_message(seq, total, state, in_mission)


def _cm(v_m_s: float) -> int:
    return max(-32767, min(32767, round(v_m_s * 100)))


# --- rates ----------------------------------------------------------------------------------------------------

DEFAULT_INTERVALS_S: dict[int, float] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 0.1,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.2,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 0.2,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 1.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 0.25,
    M.MAVLINK_MSG_ID_HOME_POSITION: 5.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
}

# REQUEST_DATA_STREAM's groups (MAV_DATA_STREAM) mapped to the messages they stand for, as ArduPilot does.
DATA_STREAMS: dict[int, tuple[int, ...]] = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (M.MAVLINK_MSG_ID_SYS_STATUS, M.MAVLINK_MSG_ID_GPS_RAW_INT,
                                        M.MAVLINK_MSG_ID_MISSION_CURRENT),
    M.MAV_DATA_STREAM_POSITION: (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
    M.MAV_DATA_STREAM_EXTRA1: (M.MAVLINK_MSG_ID_ATTITUDE,),
    M.MAV_DATA_STREAM_EXTRA2: (M.MAVLINK_MSG_ID_VFR_HUD,),
    M.MAV_DATA_STREAM_EXTRA3: (M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, M.MAVLINK_MSG_ID_HOME_POSITION),
}  # fmt: skip
DATA_STREAMS[M.MAV_DATA_STREAM_ALL] = tuple(i for ids in DATA_STREAMS.values() for i in ids)


@dataclass
class StreamRates:
    """Interval per message id (seconds; 0 or absent: not streamed), due times in wall-clock seconds."""

    intervals_s: dict[int, float] = field(default_factory=lambda: dict(DEFAULT_INTERVALS_S))
    _next_s: dict[int, float] = field(default_factory=dict)

    def set_interval(self, msg_id: int, interval_s: float | None) -> None:
        """None restores the default; 0 or less stops the stream."""
        if interval_s is None:
            if msg_id in DEFAULT_INTERVALS_S:
                self.intervals_s[msg_id] = DEFAULT_INTERVALS_S[msg_id]
            else:
                self.intervals_s.pop(msg_id, None)
        elif interval_s <= 0:
            self.intervals_s[msg_id] = 0.0
        else:
            self.intervals_s[msg_id] = interval_s
        self._next_s.pop(msg_id, None)

    def interval_us(self, msg_id: int) -> int:
        """As MESSAGE_INTERVAL reports it: -1 not sent, else microseconds."""
        interval = self.intervals_s.get(msg_id, 0.0)
        return -1 if interval <= 0 else round(interval * 1e6)

    def due(self, now_s: float) -> list[int]:
        out = []
        for msg_id, interval in self.intervals_s.items():
            if interval <= 0:
                continue
            if now_s >= self._next_s.get(msg_id, 0.0):
                out.append(msg_id)
                self._next_s[msg_id] = now_s + interval
        return out


def build(msg_id: int, fc: FlightComputer, hil_ok: bool = True, errors_comm: int = 0) -> mavlink.MAVLink_message | None:
    """The message ``msg_id`` for the current state, or None when it has nothing to say yet."""
    nav = fc.nav
    if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
        return heartbeat(fc)
    if msg_id == M.MAVLINK_MSG_ID_SYS_STATUS:
        return sys_status(fc, hil_ok, errors_comm=errors_comm)
    if msg_id == M.MAVLINK_MSG_ID_GPS_RAW_INT:
        return gps_raw_int(fc)
    if msg_id == M.MAVLINK_MSG_ID_HOME_POSITION:
        return home_position(fc)
    if msg_id == M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
        return extended_sys_state(fc)
    if msg_id == M.MAVLINK_MSG_ID_MISSION_CURRENT:
        return mission_current(fc)
    if nav is None:
        return None
    if msg_id == M.MAVLINK_MSG_ID_ATTITUDE:
        return attitude(fc, nav)
    if msg_id == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
        return global_position_int(fc, nav)
    if msg_id == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
        return local_position_ned(fc, nav)
    if msg_id == M.MAVLINK_MSG_ID_VFR_HUD:
        return vfr_hud(fc, nav)
    return None
