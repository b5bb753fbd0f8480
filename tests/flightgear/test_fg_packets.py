"""The two FlightGear wire formats, checked against an independent decoder and a hand-computed example.

FGNetFDM v24 is decoded by flightgear-python's own v24 parser (construct-based, written from net_fdm.hxx); the
multiplayer message is checked field by field at the offsets docs/flightgear.md gives.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from flightgear_python.fdm_v24 import fdm_struct
from scipy.spatial.transform import Rotation

from hil_bridge.geo import GeoPoint, LocalFrame
from plant.dynamics.state import RotorControls, RotorcraftState
from plant.dynamics.trim import quat_from_euler
from plant.flightgear.fdm import FDM_SIZE, pack_fdm
from plant.flightgear.multiplayer import geodetic_to_ecef, pack_position
from plant.flightgear.pose import FlightGearPose, euler_rates, pose_from_sample
from plant.simulation import TruthSample

FT = 0.3048
HOME = GeoPoint(47.397742, 8.545594, 488.0)


def _pose(lat_deg=0.0, lon_deg=0.0, alt_m=0.0, q=(1.0, 0.0, 0.0, 0.0), v_body=(0.0, 0.0, 0.0),
          rates=(0.0, 0.0, 0.0), rpm=1595.0) -> FlightGearPose:  # fmt: skip
    return FlightGearPose(
        sysid=1, time_s=0.0, lat_rad=math.radians(lat_deg), lon_rad=math.radians(lon_deg), alt_msl_m=alt_m,
        agl_m=alt_m, attitude_q=q, roll_rad=0.0, pitch_rad=0.0, heading_rad=0.0, euler_rates_rad_s=(0.0, 0.0, 0.0),
        body_rates_frd_rad_s=rates, velocity_ned_m_s=(0.0, 0.0, 0.0), velocity_body_frd_m_s=v_body,
        specific_force_frd_m_s2=(0.0, 0.0, -9.80665), rotor_rpm=rpm, on_ground=False,
    )  # fmt: skip


def _sample(north=10.0, east=-20.0, down=-15.0, roll=0.2, pitch=-0.1, yaw=2.5, v=(3.0, -1.0, 0.5),
            rates=(0.05, -0.02, 0.3), t_us=2_000_000, armed=True, sysid=1) -> TruthSample:  # fmt: skip
    state = RotorcraftState(position_ned_m=(north, east, down), velocity_ned_m_s=v,
                            attitude_q=quat_from_euler(roll, pitch, yaw), body_rates_frd_rad_s=rates,
                            on_ground=False)  # fmt: skip
    return TruthSample(t_us, sysid, state, RotorControls(), armed)


def test_fdm_v24_decodes_with_flightgear_python():
    frame = LocalFrame(HOME)
    before = _sample(v=(2.0, -1.0, 1.0), t_us=1_900_000)
    sample = _sample()
    pose = pose_from_sample(sample, frame, 1595.0, before)
    packet = pack_fdm(pose, unix_time_s=1_700_000_000)
    assert len(packet) == FDM_SIZE == fdm_struct.sizeof() == 408
    assert packet[:4] == b"\x00\x00\x00\x18"  # version 24, big-endian
    f = fdm_struct.parse(packet)
    geo = frame.to_geodetic(10.0, -20.0, -15.0)
    assert f.lat_rad == math.radians(geo.lat_deg) and f.lon_rad == math.radians(geo.lon_deg)  # doubles: exact
    assert f.alt_m == pytest.approx(488.0 + 15.0, abs=1e-9)
    assert f.agl_m == pytest.approx(15.0, abs=1e-5)
    q = sample.state.attitude_q
    yaw, pitch, roll = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_euler("ZYX")
    assert (f.phi_rad, f.theta_rad, f.psi_rad) == pytest.approx((roll, pitch, yaw), abs=1e-6)
    assert (f.phi_rad, f.theta_rad, f.psi_rad) == pytest.approx((0.2, -0.1, 2.5), abs=1e-6)
    # velocities in ft/s, NED and body
    assert (f.v_north_ft_per_s, f.v_east_ft_per_s, f.v_down_ft_per_s) == pytest.approx(
        (3.0 / FT, -1.0 / FT, 0.5 / FT), rel=1e-6)
    assert f.climb_rate_ft_per_s == pytest.approx(-0.5 / FT, rel=1e-6)
    body = Rotation.from_quat([q[1], q[2], q[3], q[0]]).inv().apply([3.0, -1.0, 0.5])
    assert (f.v_body_u, f.v_body_v, f.v_body_w) == pytest.approx(tuple(body / FT), rel=1e-5)
    # accelerations: (dv/dt - g) in body axes, ft/s^2; dv = (1, 0, -0.5) over 0.1 s
    accel = Rotation.from_quat([q[1], q[2], q[3], q[0]]).inv().apply([10.0, 0.0, -5.0 - 9.80665])
    assert (f.A_X_pilot_ft_per_s_per_s, f.A_Y_pilot_ft_per_s_per_s, f.A_Z_pilot_ft_per_s_per_s) == pytest.approx(
        tuple(accel / FT), rel=1e-5)
    # the rotor as engine 0
    assert f.num_engines == 1 and f.eng_state[0] == "running" and f.rpm[0] == pytest.approx(1595.0)
    assert f.cur_time_s == 1_700_000_000
    assert f.num_wheels == 3 and list(f.wow) == [0, 0, 0]


def test_fdm_disarmed_on_the_ground():
    state = RotorcraftState(position_ned_m=(1.0, 2.0, 0.0), attitude_q=quat_from_euler(0.0, 0.0, -1.0))
    pose = pose_from_sample(TruthSample(4000, 3, state, RotorControls(), False), LocalFrame(HOME), 1595.0)
    f = fdm_struct.parse(pack_fdm(pose))
    assert f.eng_state[0] == "off" and f.rpm[0] == 0.0
    assert list(f.wow) == [1, 1, 1]
    assert f.A_Z_pilot_ft_per_s_per_s == pytest.approx(-9.80665 / FT, rel=1e-6)  # at rest: -1 g
    assert f.psi_rad == pytest.approx(-1.0, abs=1e-6) and f.alt_m == pytest.approx(488.0)


def test_euler_rates_from_body_rates():
    assert euler_rates(0.0, 0.0, (0.1, 0.2, 0.3)) == pytest.approx((0.1, 0.2, 0.3))
    # banked 30 deg, a pure body yaw rate turns the heading by r cos(30) and pitches by -r sin(30)
    phidot, thetadot, psidot = euler_rates(math.radians(30), 0.0, (0.0, 0.0, 1.0))
    assert (phidot, thetadot, psidot) == pytest.approx((0.0, -0.5, math.cos(math.radians(30))))


def test_multiplayer_header_and_position_by_hand():
    """At lat 0, lon 0, sea level, level and facing north: ECEF (a, 0, 0) and the orientation (0, -pi/2, 0)
    (body x = north = ECEF +z, body z = down = ECEF -x: a quarter turn about -y)."""
    pose = _pose(v_body=(1.0, 2.0, 3.0), rates=(0.125, 0.25, 0.5))
    model = "Aircraft/bo105/Models/bo105.xml"
    msg = pack_position(pose, "RUAV1", model, time_s=12.5, lag_s=0.5)
    assert len(msg) == 240
    u32 = lambda off: struct.unpack_from(">I", msg, off)[0]  # noqa: E731
    f32 = lambda off: struct.unpack_from(">f", msg, off)[0]  # noqa: E731
    f64 = lambda off: struct.unpack_from(">d", msg, off)[0]  # noqa: E731
    # T_MsgHdr: 32 bytes
    assert msg[0:4] == b"FGFS" and u32(0) == 0x46474653  # Magic
    assert msg[4:8] == b"\x00\x01\x00\x01"  # Version 1.1
    assert u32(8) == 7  # MsgId POS_DATA_ID
    assert u32(12) == 240  # MsgLen: the whole datagram
    assert u32(16) == 0 and u32(20) == 0  # ReplyAddress, ReplyPort
    assert msg[24:32] == b"RUAV1\x00\x00\x00"  # Callsign
    # T_PositionMsg: 200 bytes from offset 32
    assert msg[32:128] == model.encode() + b"\x00" * (96 - len(model))  # Model
    assert f64(128) == 12.5 and f64(136) == 0.5  # time, lag
    assert (f64(144), f64(152), f64(160)) == (6378137.0, 0.0, 0.0)  # position, ECEF m
    assert (f32(168), f32(172), f32(176)) == pytest.approx((0.0, -math.pi / 2, 0.0), abs=1e-6)  # orientation
    assert (f32(180), f32(184), f32(188)) == (1.0, 2.0, 3.0)  # linearVel, body m/s
    assert (f32(192), f32(196), f32(200)) == (0.125, 0.25, 0.5)  # angularVel, body rad/s
    assert msg[204:228] == b"\x00" * 24  # linearAccel, angularAccel
    assert u32(228) == 0  # pad: version-1 properties follow
    assert u32(232) == 800 and f32(236) == 1595.0  # rotors/main/rpm


def _rotation_of(angle_axis) -> Rotation:
    return Rotation.from_rotvec(np.array(angle_axis, dtype=float))


@pytest.mark.parametrize("lat_deg, lon_deg, yaw_deg", [(0.0, 90.0, 90.0), (47.4, 8.5, 0.0), (-33.9, 151.2, 30.0)])
def test_multiplayer_orientation_puts_body_axes_on_local_ones(lat_deg, lon_deg, yaw_deg):
    q = quat_from_euler(0.0, 0.0, math.radians(yaw_deg))
    msg = pack_position(_pose(lat_deg, lon_deg, 100.0, q=q), "RUAV2", "Aircraft/ufo/Models/ufo.xml", 1.0, 0.1)
    r = _rotation_of(struct.unpack_from(">3f", msg, 168))
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    up = np.array([math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)])
    north = np.array([-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)])
    east = np.array([-math.sin(lo), math.cos(lo), 0.0])
    y = math.radians(yaw_deg)
    assert r.apply([0, 0, 1]) == pytest.approx(-up, abs=1e-6)  # body down
    assert r.apply([1, 0, 0]) == pytest.approx(math.cos(y) * north + math.sin(y) * east, abs=1e-6)  # the nose


def test_ecef_of_a_known_point():
    x, y, z = geodetic_to_ecef(math.radians(45.0), 0.0, 0.0)  # WGS-84 reference values
    assert (x, y, z) == pytest.approx((4517590.8788, 0.0, 4487348.4089), abs=1e-3)


@pytest.mark.parametrize("callsign, model", [("RUAV1234", "Aircraft/x.xml"), ("RUAV1", "A" * 96), ("RÜ1", "m")])
def test_multiplayer_rejects_what_does_not_fit(callsign, model):
    with pytest.raises(ValueError):
        pack_position(_pose(), callsign, model, 0.0, 0.0)
