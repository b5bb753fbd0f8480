"""The HIL message contract as typed values (docs/hil-link.md, docs/frames-units.md).

Each frozen dataclass is one MAVLink message in SI units; ``to_message()`` encodes it for pymavlink and
``from_message()`` decodes it back. Every unit conversion of the contract (degE7, mm, cm/s, cdeg, hPa, gauss) lives
in this module and nowhere else. Encoding clamps values to the range of their wire field instead of raising, so a
wild value on one side can never crash the link; decoding is faithful (NaN stays NaN: judging values is the
receiver's job, e.g. the FCC's estimator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import ClassVar

from pymavlink.dialects.v20 import common as mavlink

Vec3 = tuple[float, float, float]

# HIL_SENSOR.fields_updated bits (common.xml HIL_SENSOR_UPDATED_FLAGS).
FIELD_ACCEL = 0b111
FIELD_GYRO = 0b111_000
FIELD_MAG = 0b111_000_000
FIELD_ABS_PRESSURE = 1 << 9
FIELD_DIFF_PRESSURE = 1 << 10
FIELD_PRESSURE_ALT = 1 << 11
FIELD_TEMPERATURE = 1 << 12
FIELDS_ALL = 0x1FFF
FIELD_RESET = 1 << 31

ACTUATOR_FLAG_LOCKSTEP = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
MODE_FLAG_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED

UINT16_MAX = 0xFFFF
OBSTACLE_SECTORS = 72


# --- unit conversions: the only place they happen -------------------------------------------------------------


def _clamp_int(value: float, lo: int, hi: int, nan_as: int) -> int:
    """Round to the nearest integer in [lo, hi]; NaN becomes ``nan_as`` (the field's 'unknown')."""
    if math.isnan(value):
        return nan_as
    return int(min(max(round(value), lo), hi))


def deg_to_e7(deg: float) -> int:
    return _clamp_int(deg * 1e7, -(2**31), 2**31 - 1, 0)


def e7_to_deg(e7: int) -> float:
    return e7 * 1e-7


def m_to_mm(m: float) -> int:
    return _clamp_int(m * 1000.0, -(2**31), 2**31 - 1, 0)


def mm_to_m(mm: int) -> float:
    return mm * 1e-3


def m_s_to_cm_s_int16(v_m_s: float) -> int:
    return _clamp_int(v_m_s * 100.0, -32767, 32767, 0)


def m_s_to_cm_s_uint16(v_m_s: float, unknown: int = UINT16_MAX) -> int:
    """Speeds that are unsigned on the wire; UINT16_MAX means unknown, so the largest real value is one less."""
    return _clamp_int(v_m_s * 100.0, 0, UINT16_MAX - 1, unknown)


def cm_s_to_m_s(cm_s: int) -> float:
    return cm_s * 0.01


def rad_to_cdeg(angle_rad: float) -> int:
    """An angle as centidegrees in [0, 36000)."""
    if math.isnan(angle_rad):
        return UINT16_MAX
    return round(math.degrees(angle_rad) * 100.0) % 36000


def cdeg_to_rad(cdeg: int) -> float:
    return math.radians(cdeg * 0.01)


def pa_to_hpa(pa: float) -> float:
    return pa * 0.01


def hpa_to_pa(hpa: float) -> float:
    return hpa * 100.0


def tesla_to_gauss(tesla: float) -> float:
    return tesla * 1e4


def gauss_to_tesla(gauss: float) -> float:
    return gauss * 1e-4


def _f32(value: float) -> float:
    """Clamp to the finite float32 range (pymavlink's struct.pack raises on overflow); NaN and inf pass."""
    if math.isfinite(value) and abs(value) > 3.4e38:
        return math.copysign(3.4e38, value)
    return float(value)


# --- the messages ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class SensorSample:
    """HIL_SENSOR: one IMU, barometer and magnetometer sample (plant -> FCC, one per step).

    ``fields_updated`` says which groups are new (FIELDS_ALL when all); ``reset`` sets bit 31, telling the FCC the
    simulation was reset and its filters should restart.
    """

    time_usec: int
    accel_frd_m_s2: Vec3  # specific force, body FRD; at rest level (0, 0, -g)
    gyro_frd_rad_s: Vec3
    mag_frd_gauss: Vec3
    abs_pressure_hpa: float
    pressure_alt_m: float
    temperature_degc: float
    diff_pressure_hpa: float = 0.0
    fields_updated: int = FIELDS_ALL
    reset: bool = False
    sensor_id: int = 0

    def to_message(self) -> mavlink.MAVLink_hil_sensor_message:
        flags = (self.fields_updated & ~FIELD_RESET) | (FIELD_RESET if self.reset else 0)
        ax, ay, az = self.accel_frd_m_s2
        gx, gy, gz = self.gyro_frd_rad_s
        mx, my, mz = self.mag_frd_gauss
        return mavlink.MAVLink_hil_sensor_message(
            self.time_usec,
            _f32(ax), _f32(ay), _f32(az),
            _f32(gx), _f32(gy), _f32(gz),
            _f32(mx), _f32(my), _f32(mz),
            _f32(self.abs_pressure_hpa), _f32(self.diff_pressure_hpa), _f32(self.pressure_alt_m),
            _f32(self.temperature_degc),
            flags,
            self.sensor_id,
        )  # fmt: skip

    @classmethod
    def from_message(cls, m: mavlink.MAVLink_hil_sensor_message) -> SensorSample:
        return cls(
            time_usec=m.time_usec,
            accel_frd_m_s2=(m.xacc, m.yacc, m.zacc),
            gyro_frd_rad_s=(m.xgyro, m.ygyro, m.zgyro),
            mag_frd_gauss=(m.xmag, m.ymag, m.zmag),
            abs_pressure_hpa=m.abs_pressure,
            pressure_alt_m=m.pressure_alt,
            temperature_degc=m.temperature,
            diff_pressure_hpa=m.diff_pressure,
            fields_updated=m.fields_updated & ~FIELD_RESET,
            reset=bool(m.fields_updated & FIELD_RESET),
            sensor_id=m.id,
        )


@dataclass(frozen=True, slots=True)
class GpsFix:
    """HIL_GPS: one GPS solution (plant -> FCC, 10 Hz).

    ``eph_m``/``epv_m`` are the position accuracies as PX4 reads the fields (cm on the wire; common.xml calls them
    dilution x100); None means unknown. Ground speed and course are derived from the velocity when encoding.
    """

    time_usec: int
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    velocity_ned_m_s: Vec3
    eph_m: float | None = 0.5
    epv_m: float | None = 0.8
    fix_type: int = 3  # GPS_FIX_TYPE_3D_FIX
    satellites_visible: int = 12
    sensor_id: int = 0

    # Below this ground speed the course is meaningless and is sent as unknown.
    COURSE_MIN_SPEED_M_S: ClassVar[float] = 0.2

    @property
    def ground_speed_m_s(self) -> float:
        return math.hypot(self.velocity_ned_m_s[0], self.velocity_ned_m_s[1])

    def to_message(self) -> mavlink.MAVLink_hil_gps_message:
        vn, ve, vd = self.velocity_ned_m_s
        speed = self.ground_speed_m_s
        cog = rad_to_cdeg(math.atan2(ve, vn)) if speed >= self.COURSE_MIN_SPEED_M_S else UINT16_MAX
        return mavlink.MAVLink_hil_gps_message(
            self.time_usec,
            self.fix_type,
            deg_to_e7(self.lat_deg),
            deg_to_e7(self.lon_deg),
            m_to_mm(self.alt_msl_m),
            UINT16_MAX if self.eph_m is None else m_s_to_cm_s_uint16(self.eph_m),
            UINT16_MAX if self.epv_m is None else m_s_to_cm_s_uint16(self.epv_m),
            m_s_to_cm_s_uint16(speed),
            m_s_to_cm_s_int16(vn),
            m_s_to_cm_s_int16(ve),
            m_s_to_cm_s_int16(vd),
            cog,
            min(max(self.satellites_visible, 0), 255),
            self.sensor_id,
            0,  # yaw: not available from a single-antenna receiver
        )

    @classmethod
    def from_message(cls, m: mavlink.MAVLink_hil_gps_message) -> GpsFix:
        return cls(
            time_usec=m.time_usec,
            lat_deg=e7_to_deg(m.lat),
            lon_deg=e7_to_deg(m.lon),
            alt_msl_m=mm_to_m(m.alt),
            velocity_ned_m_s=(cm_s_to_m_s(m.vn), cm_s_to_m_s(m.ve), cm_s_to_m_s(m.vd)),
            eph_m=None if m.eph == UINT16_MAX else cm_s_to_m_s(m.eph),
            epv_m=None if m.epv == UINT16_MAX else cm_s_to_m_s(m.epv),
            fix_type=m.fix_type,
            satellites_visible=m.satellites_visible,
            sensor_id=m.id,
        )


@dataclass(frozen=True, slots=True)
class ActuatorCommand:
    """HIL_ACTUATOR_CONTROLS: the FCC's answer to one HIL_SENSOR (FCC -> plant).

    Channels 0-3 carry the helicopter's inputs normalized to [-1, 1]; a positive input commands a positive body
    moment about its axis (roll right, nose up, nose right) and more collective climbs. ``time_usec`` echoes the
    HIL_SENSOR it answers, which is how the plant matches answers to steps in lockstep.
    """

    time_usec: int
    lateral_cyclic: float = 0.0
    longitudinal_cyclic: float = 0.0
    tail_pitch: float = 0.0
    collective: float = -1.0
    armed: bool = False
    lockstep: bool = True

    def to_message(self) -> mavlink.MAVLink_hil_actuator_controls_message:
        controls = [0.0] * 16
        controls[0:4] = (
            _f32(self.lateral_cyclic),
            _f32(self.longitudinal_cyclic),
            _f32(self.tail_pitch),
            _f32(self.collective),
        )
        return mavlink.MAVLink_hil_actuator_controls_message(
            self.time_usec,
            controls,
            MODE_FLAG_ARMED if self.armed else 0,
            ACTUATOR_FLAG_LOCKSTEP if self.lockstep else 0,
        )

    @classmethod
    def from_message(cls, m: mavlink.MAVLink_hil_actuator_controls_message) -> ActuatorCommand:
        c = m.controls
        return cls(
            time_usec=m.time_usec,
            lateral_cyclic=c[0],
            longitudinal_cyclic=c[1],
            tail_pitch=c[2],
            collective=c[3],
            armed=bool(m.mode & MODE_FLAG_ARMED),
            lockstep=bool(m.flags & ACTUATOR_FLAG_LOCKSTEP),
        )


class ScanFrame(Enum):
    """What a range scan's sector bearings are measured from (OBSTACLE_DISTANCE.frame, decoded)."""

    BODY = "body"  # the vehicle's nose, clockwise: MAV_FRAME_BODY_FRD
    NORTH = "north"  # north, clockwise: every other frame (the spec's default MAV_FRAME_GLOBAL is north-aligned)


_SCAN_FRAME_TO_WIRE = {ScanFrame.BODY: mavlink.MAV_FRAME_BODY_FRD, ScanFrame.NORTH: mavlink.MAV_FRAME_LOCAL_NED}


def scan_frame_from_wire(frame: int) -> ScanFrame:
    return ScanFrame.BODY if frame == mavlink.MAV_FRAME_BODY_FRD else ScanFrame.NORTH


@dataclass(frozen=True, slots=True)
class ObstacleScan:
    """OBSTACLE_DISTANCE: a horizontal range scan of 72 sectors (plant -> FCC, 10 Hz).

    ``distances_m[i]`` is the range in the sector centred at ``angle_offset_deg + i * increment_deg`` (clockwise,
    from the body's nose for ``ScanFrame.BODY`` or from north for ``ScanFrame.NORTH``); ``math.inf`` means nothing
    within ``max_distance_m``, ``math.nan`` means unknown or unused.
    """

    time_usec: int
    distances_m: tuple[float, ...]
    min_distance_m: float = 0.2
    max_distance_m: float = 40.0
    increment_deg: float = 5.0
    angle_offset_deg: float = 0.0
    frame: ScanFrame = ScanFrame.BODY
    sensor_type: int = mavlink.MAV_DISTANCE_SENSOR_LASER

    def sector_bearing_rad(self, index: int) -> float:
        """The bearing of sector ``index`` in this scan's frame, radians clockwise."""
        return math.radians(self.angle_offset_deg + index * self.increment_deg)

    def to_message(self) -> mavlink.MAVLink_obstacle_distance_message:
        max_cm = _clamp_int(self.max_distance_m * 100.0, 0, UINT16_MAX - 2, 0)
        wire: list[int] = []
        for d in self.distances_m[:OBSTACLE_SECTORS]:
            if math.isnan(d):
                wire.append(UINT16_MAX)
            elif d > self.max_distance_m:
                wire.append(max_cm + 1)  # the spec's "no obstacle within range"
            else:
                wire.append(_clamp_int(d * 100.0, 0, max_cm, UINT16_MAX))
        wire += [UINT16_MAX] * (OBSTACLE_SECTORS - len(wire))
        inc = self.increment_deg
        return mavlink.MAVLink_obstacle_distance_message(
            self.time_usec,
            self.sensor_type,
            wire,
            _clamp_int(inc, 0, 255, 0),
            _clamp_int(self.min_distance_m * 100.0, 0, UINT16_MAX, 0),
            max_cm,
            _f32(inc),  # increment_f takes precedence over the integer field when non-zero
            _f32(self.angle_offset_deg),
            _SCAN_FRAME_TO_WIRE[self.frame],
        )

    @classmethod
    def from_message(cls, m: mavlink.MAVLink_obstacle_distance_message) -> ObstacleScan:
        max_cm = m.max_distance
        out: list[float] = []
        for cm in m.distances:
            if cm == UINT16_MAX:
                out.append(math.nan)
            elif cm > max_cm:
                out.append(math.inf)
            else:
                out.append(cm * 0.01)
        return cls(
            time_usec=m.time_usec,
            distances_m=tuple(out),
            min_distance_m=m.min_distance * 0.01,
            max_distance_m=max_cm * 0.01,
            increment_deg=m.increment_f if m.increment_f > 0.0 else float(m.increment),
            angle_offset_deg=m.angle_offset,
            frame=scan_frame_from_wire(m.frame),
            sensor_type=m.sensor_type,
        )


@dataclass(frozen=True, slots=True)
class TrafficReport:
    """ADSB_VEHICLE: one cooperative target (plant -> FCC, about 2 Hz per target).

    ``course_rad`` is the direction of horizontal motion (clockwise from north); ``climb_rate_m_s`` is positive
    up, as ADS-B reports it. The ``*_valid`` booleans are ADSB_FLAGS_VALID_COORDS, _ALTITUDE, _HEADING, _VELOCITY
    and _CALLSIGN, decoded; a value whose flag is false is not to be used.
    """

    icao_address: int
    lat_deg: float
    lon_deg: float
    altitude_msl_m: float
    course_rad: float
    ground_speed_m_s: float
    climb_rate_m_s: float = 0.0
    callsign: str = ""
    emitter_type: int = mavlink.ADSB_EMITTER_TYPE_UAV
    time_since_last_contact_s: int = 0
    squawk: int = 0
    coords_valid: bool = True
    altitude_valid: bool = True
    heading_valid: bool = True
    velocity_valid: bool = True
    callsign_valid: bool = True

    @property
    def _wire_flags(self) -> int:
        return (
            (mavlink.ADSB_FLAGS_VALID_COORDS if self.coords_valid else 0)
            | (mavlink.ADSB_FLAGS_VALID_ALTITUDE if self.altitude_valid else 0)
            | (mavlink.ADSB_FLAGS_VALID_HEADING if self.heading_valid else 0)
            | (mavlink.ADSB_FLAGS_VALID_VELOCITY if self.velocity_valid else 0)
            | (mavlink.ADSB_FLAGS_VALID_CALLSIGN if self.callsign_valid else 0)
        )

    @property
    def velocity_ne_m_s(self) -> tuple[float, float]:
        return (
            self.ground_speed_m_s * math.cos(self.course_rad),
            self.ground_speed_m_s * math.sin(self.course_rad),
        )

    def wire_fields(self) -> tuple[int, int, int, int, int, int, int, int, bytes, int, int, int, int]:
        """The ADSB_VEHICLE fields in the message constructor's order, converted to their wire units (shared with
        the fast path, ``hil_bridge.hil_codec.encode_traffic``)."""
        return (
            self.icao_address & 0xFFFFFFFF,
            deg_to_e7(self.lat_deg),
            deg_to_e7(self.lon_deg),
            mavlink.ADSB_ALTITUDE_TYPE_GEOMETRIC,
            m_to_mm(self.altitude_msl_m),
            rad_to_cdeg(self.course_rad),
            m_s_to_cm_s_uint16(self.ground_speed_m_s, unknown=0),
            m_s_to_cm_s_int16(self.climb_rate_m_s),
            self.callsign.encode("ascii", "replace")[:8],
            self.emitter_type,
            min(max(self.time_since_last_contact_s, 0), 255),
            self._wire_flags,
            self.squawk & 0xFFFF,
        )

    def to_message(self) -> mavlink.MAVLink_adsb_vehicle_message:
        return mavlink.MAVLink_adsb_vehicle_message(*self.wire_fields())

    @classmethod
    def from_message(cls, m: mavlink.MAVLink_adsb_vehicle_message) -> TrafficReport:
        return cls.from_wire(m.ICAO_address, m.lat, m.lon, m.altitude, m.heading, m.hor_velocity, m.ver_velocity,
                             m.callsign, m.emitter_type, m.tslc, m.flags, m.squawk)  # fmt: skip

    @classmethod
    def from_wire(cls, icao: int, lat: int, lon: int, altitude: int, heading: int, hor_velocity: int,
                  ver_velocity: int, callsign: bytes | str, emitter_type: int, tslc: int, flags: int,
                  squawk: int) -> TrafficReport:  # fmt: skip
        """From the message's fields as pymavlink's message holds them (the callsign up to its first NUL, as text)."""
        text = callsign.decode("ascii", "replace") if isinstance(callsign, bytes) else str(callsign)
        return cls(
            icao_address=icao,
            lat_deg=e7_to_deg(lat),
            lon_deg=e7_to_deg(lon),
            altitude_msl_m=mm_to_m(altitude),
            course_rad=cdeg_to_rad(heading),
            ground_speed_m_s=cm_s_to_m_s(hor_velocity),
            climb_rate_m_s=cm_s_to_m_s(ver_velocity),
            callsign=text.rstrip("\x00"),
            emitter_type=emitter_type,
            time_since_last_contact_s=tslc,
            squawk=squawk,
            coords_valid=bool(flags & mavlink.ADSB_FLAGS_VALID_COORDS),
            altitude_valid=bool(flags & mavlink.ADSB_FLAGS_VALID_ALTITUDE),
            heading_valid=bool(flags & mavlink.ADSB_FLAGS_VALID_HEADING),
            velocity_valid=bool(flags & mavlink.ADSB_FLAGS_VALID_VELOCITY),
            callsign_valid=bool(flags & mavlink.ADSB_FLAGS_VALID_CALLSIGN),
        )


HilValue = SensorSample | GpsFix | ActuatorCommand | ObstacleScan | TrafficReport

_DECODERS = {
    "HIL_SENSOR": SensorSample.from_message,
    "HIL_GPS": GpsFix.from_message,
    "HIL_ACTUATOR_CONTROLS": ActuatorCommand.from_message,
    "OBSTACLE_DISTANCE": ObstacleScan.from_message,
    "ADSB_VEHICLE": TrafficReport.from_message,
}


def decode(m: mavlink.MAVLink_message) -> HilValue | None:
    """The typed value of a HIL-contract message, or None for any other message (HEARTBEAT, ...)."""
    decoder = _DECODERS.get(m.get_type())
    return decoder(m) if decoder is not None else None
