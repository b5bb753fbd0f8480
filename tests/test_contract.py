"""Encode/decode round trips of every HIL message, edge values included."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge import contract
from hil_bridge.contract import ActuatorCommand, GpsFix, ObstacleScan, SensorSample, TrafficReport


def wire_round_trip(msg: mavlink.MAVLink_message) -> mavlink.MAVLink_message:
    """Pack as MAVLink 2 bytes and parse back: what the other end of a line would see."""
    sender = mavlink.MAVLink(None, 1, 1)
    frame = msg.pack(sender)
    assert frame[0] == 0xFD, "MAVLink 2 framing"
    receiver = mavlink.MAVLink(None, 2, 1)
    parsed = receiver.parse_buffer(frame)
    assert parsed is not None and len(parsed) == 1
    return parsed[0]


def f32(x: float) -> float:
    return float(__import__("numpy").float32(x))


@pytest.mark.parametrize("reset", [False, True])
def test_sensor_round_trip(reset: bool) -> None:
    s = SensorSample(
        time_usec=2**63 - 1,  # the largest time the uint64 field carries
        accel_frd_m_s2=(0.25, -1e-7, -9.80665),
        gyro_frd_rad_s=(3.5, -7.0, 1e-9),
        mag_frd_gauss=(0.21, -0.017, 0.43),
        abs_pressure_hpa=1013.25,
        pressure_alt_m=-12.5,
        temperature_degc=-40.0,
        diff_pressure_hpa=0.0,
        fields_updated=contract.FIELD_ACCEL | contract.FIELD_GYRO,
        reset=reset,
        sensor_id=2,
    )
    m = wire_round_trip(s.to_message())
    assert m.fields_updated & contract.FIELD_RESET == (contract.FIELD_RESET if reset else 0)
    back = SensorSample.from_message(m)
    assert back.time_usec == s.time_usec
    assert back.reset is reset and back.fields_updated == s.fields_updated and back.sensor_id == 2
    for got, want in zip(
        back.accel_frd_m_s2 + back.gyro_frd_rad_s + back.mag_frd_gauss,
        s.accel_frd_m_s2 + s.gyro_frd_rad_s + s.mag_frd_gauss,
        strict=True,
    ):
        assert got == f32(want)
    assert back.abs_pressure_hpa == f32(1013.25) and back.pressure_alt_m == -12.5 and back.temperature_degc == -40.0


def test_sensor_keeps_nan_and_clamps_overflow() -> None:
    """NaN is the receiver's to judge; a value beyond float32 must not crash the sender."""
    s = SensorSample(0, (math.nan, 1e300, -1e300), (0, 0, 0), (0, 0, 0), 1013.0, 0.0, 15.0)
    back = SensorSample.from_message(wire_round_trip(s.to_message()))
    assert math.isnan(back.accel_frd_m_s2[0])
    assert back.accel_frd_m_s2[1] > 3e38 and back.accel_frd_m_s2[2] < -3e38
    assert back.fields_updated == contract.FIELDS_ALL


def test_gps_round_trip_units() -> None:
    g = GpsFix(
        time_usec=123_456_789,
        lat_deg=47.3977421,
        lon_deg=-179.9999999,
        alt_msl_m=488.123,
        velocity_ned_m_s=(3.0, -4.0, -0.51),
        eph_m=0.35,
        epv_m=None,
        satellites_visible=14,
    )
    m = wire_round_trip(g.to_message())
    assert m.lat == 473977421 and m.lon == -1799999999 and m.alt == 488123
    assert m.vel == 500 and (m.vn, m.ve, m.vd) == (300, -400, -51)
    assert m.cog == round((math.degrees(math.atan2(-4.0, 3.0)) % 360) * 100)
    assert m.eph == 35 and m.epv == contract.UINT16_MAX
    back = GpsFix.from_message(m)
    assert back.lat_deg == pytest.approx(47.3977421, abs=1e-9)
    assert back.velocity_ned_m_s == pytest.approx((3.0, -4.0, -0.51))
    assert back.epv_m is None and back.eph_m == pytest.approx(0.35)
    assert back.ground_speed_m_s == pytest.approx(5.0)


def test_gps_edges_clamp_and_unknown_course() -> None:
    hover = GpsFix(0, 90.0, 180.0, -500.0, (0.05, 0.0, 0.0))
    m = wire_round_trip(hover.to_message())
    assert m.cog == contract.UINT16_MAX, "no course below walking speed"
    assert m.lat == 900000000 and m.lon == 1800000000 and m.alt == -500000
    fast = GpsFix(0, 0.0, 0.0, 0.0, (1000.0, -1000.0, math.nan))
    m = wire_round_trip(fast.to_message())
    assert (m.vn, m.ve, m.vd) == (32767, -32767, 0)
    assert m.vel == contract.UINT16_MAX - 1


def test_actuator_round_trip() -> None:
    a = ActuatorCommand(time_usec=4000, lateral_cyclic=-1.0, longitudinal_cyclic=1.0, tail_pitch=0.125,
                        collective=-0.3, armed=True, lockstep=True)
    m = wire_round_trip(a.to_message())
    assert m.mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED and m.flags & contract.ACTUATOR_FLAG_LOCKSTEP
    assert m.controls[4:] == [0.0] * 12
    back = ActuatorCommand.from_message(m)
    assert back == ActuatorCommand(4000, -1.0, 1.0, 0.125, f32(-0.3), True, True)
    disarmed = ActuatorCommand.from_message(wire_round_trip(ActuatorCommand(8000, armed=False, lockstep=False)
                                                            .to_message()))
    assert not disarmed.armed and not disarmed.lockstep and disarmed.collective == -1.0


def test_obstacle_scan_round_trip_and_sentinels() -> None:
    distances = [math.inf] * 72
    distances[0] = 0.0  # touching
    distances[1] = 12.34
    distances[2] = 40.0  # exactly the maximum: still a range
    distances[3] = math.nan  # unknown
    distances[4] = 1e9  # beyond the maximum: nothing there
    scan = ObstacleScan(time_usec=1, distances_m=tuple(distances), max_distance_m=40.0, increment_deg=5.0,
                        angle_offset_deg=-2.5)
    m = wire_round_trip(scan.to_message())
    assert m.distances[0] == 0 and m.distances[1] == 1234 and m.distances[2] == 4000
    assert m.distances[3] == contract.UINT16_MAX and m.distances[4] == 4001 and m.distances[71] == 4001
    assert m.increment == 5 and m.increment_f == 5.0 and m.frame == mavlink.MAV_FRAME_BODY_FRD
    back = ObstacleScan.from_message(m)
    assert back.frame is contract.ScanFrame.BODY
    assert back.distances_m[1] == pytest.approx(12.34)
    assert math.isnan(back.distances_m[3]) and math.isinf(back.distances_m[4]) and back.distances_m[2] == 40.0
    assert back.sector_bearing_rad(1) == pytest.approx(math.radians(2.5))


def test_obstacle_scan_short_list_is_padded_unknown() -> None:
    m = wire_round_trip(ObstacleScan(time_usec=1, distances_m=(5.0,)).to_message())
    assert m.distances[0] == 500 and set(m.distances[1:]) == {contract.UINT16_MAX}


def test_traffic_round_trip() -> None:
    t = TrafficReport(icao_address=0xC0FFEE, lat_deg=47.39, lon_deg=8.54, altitude_msl_m=498.0,
                      course_rad=math.radians(270.0), ground_speed_m_s=5.0, climb_rate_m_s=-1.5, callsign="RUAV2")
    m = wire_round_trip(t.to_message())
    assert m.heading == 27000 and m.hor_velocity == 500 and m.ver_velocity == -150 and m.altitude == 498000
    back = TrafficReport.from_message(m)
    assert back.callsign == "RUAV2" and back.icao_address == 0xC0FFEE
    assert back.velocity_ne_m_s == pytest.approx((0.0, -5.0), abs=1e-9)
    assert back.velocity_valid and back.coords_valid and back.altitude_valid and back.heading_valid
    assert m.flags & mavlink.ADSB_FLAGS_VALID_VELOCITY and m.flags & mavlink.ADSB_FLAGS_VALID_CALLSIGN


def test_decode_dispatches_by_type() -> None:
    sample = SensorSample(7, (0, 0, -9.8), (0, 0, 0), (0, 0, 0), 1000.0, 0.0, 20.0)
    assert contract.decode(wire_round_trip(sample.to_message())) == SensorSample.from_message(
        wire_round_trip(sample.to_message()))
    hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0, 3)
    assert contract.decode(wire_round_trip(hb)) is None


def test_hil_sensor_frame_size_matches_the_design() -> None:
    """docs/hil-link.md: HIL_SENSOR is 74-77 bytes on the wire in MAVLink 2 (the pacing bounds assume it)."""
    s = SensorSample(1, (0.1, 0.2, -9.8), (0.01, 0.02, 0.03), (0.2, 0.0, 0.4), 1013.0, 10.0, 15.0)
    n = len(s.to_message().pack(mavlink.MAVLink(None, 1, 1)))
    assert 74 <= n <= 77
