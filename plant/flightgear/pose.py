"""One vehicle's truth as FlightGear takes it: geodetic position, Euler angles and their rates, body-frame values.

Both wire formats are packed from a `FlightGearPose`; `pose_from_sample` makes one from the plant's truth (the
specific force comes from the velocity change between two samples, so a replayed truth log gives it too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hil_bridge.geo import LocalFrame
from plant.dynamics.heli import rotate_ned_to_body
from plant.dynamics.state import Quat, Vec3
from plant.dynamics.trim import euler_from_quat
from plant.simulation import TruthSample

GRAVITY_M_S2 = 9.80665
AT_REST_FRD_M_S2: Vec3 = (0.0, 0.0, -GRAVITY_M_S2)  # what an accelerometer reads standing still


@dataclass(frozen=True, slots=True)
class FlightGearPose:
    """Everything either FlightGear format carries for one vehicle at one instant (SI units, radians)."""

    sysid: int
    time_s: float  # simulated time of the sample
    lat_rad: float  # geodetic (WGS-84)
    lon_rad: float
    alt_msl_m: float
    agl_m: float  # above home ground (the scenario's ground plane)
    attitude_q: Quat  # body -> NED, scalar first
    roll_rad: float
    pitch_rad: float
    heading_rad: float  # true heading, [-pi, pi]
    euler_rates_rad_s: Vec3  # d(roll)/dt, d(pitch)/dt, d(heading)/dt
    body_rates_frd_rad_s: Vec3  # p, q, r
    velocity_ned_m_s: Vec3
    velocity_body_frd_m_s: Vec3
    specific_force_frd_m_s2: Vec3  # accelerometer reading at the CG
    rotor_rpm: float  # main rotor, 0 while disarmed
    on_ground: bool


def euler_rates(roll_rad: float, pitch_rad: float, body_rates_frd_rad_s: Vec3) -> Vec3:
    """3-2-1 Euler angle rates from body rates (singular at pitch +-90 deg: clamped there)."""
    p, q, r = body_rates_frd_rad_s
    sr, cr = math.sin(roll_rad), math.cos(roll_rad)
    cp = math.cos(pitch_rad)
    cp = math.copysign(max(abs(cp), 1e-6), cp)
    tp = math.sin(pitch_rad) / cp
    return (p + (q * sr + r * cr) * tp, q * cr - r * sr, (q * sr + r * cr) / cp)


def specific_force_frd(attitude_q: Quat, accel_ned_m_s2: Vec3) -> Vec3:
    """What an accelerometer reads: (acceleration - gravity) in body axes."""
    an, ae, ad = accel_ned_m_s2
    return rotate_ned_to_body(attitude_q, (an, ae, ad - GRAVITY_M_S2))


def pose_from_sample(sample: TruthSample, frame: LocalFrame, rotor_rpm: float,
                     previous: TruthSample | None = None) -> FlightGearPose:  # fmt: skip
    """The pose of one truth sample; `previous` (the same vehicle earlier) gives the acceleration.

    Without a previous sample, or on the ground, the specific force is the at-rest reading.
    """
    st = sample.state
    north, east, down = st.position_ned_m
    geo = frame.to_geodetic(north, east, down)
    roll, pitch, heading = euler_from_quat(st.attitude_q)
    force = AT_REST_FRD_M_S2
    if previous is not None and not st.on_ground:
        dt = (sample.time_usec - previous.time_usec) * 1e-6
        if dt > 0.0:
            v0, v1 = previous.state.velocity_ned_m_s, st.velocity_ned_m_s
            accel = ((v1[0] - v0[0]) / dt, (v1[1] - v0[1]) / dt, (v1[2] - v0[2]) / dt)
            force = specific_force_frd(st.attitude_q, accel)
    return FlightGearPose(
        sysid=sample.sysid,
        time_s=sample.time_usec * 1e-6,
        lat_rad=math.radians(geo.lat_deg),
        lon_rad=math.radians(geo.lon_deg),
        alt_msl_m=geo.alt_msl_m,
        agl_m=-down,
        attitude_q=st.attitude_q,
        roll_rad=roll,
        pitch_rad=pitch,
        heading_rad=heading,
        euler_rates_rad_s=euler_rates(roll, pitch, st.body_rates_frd_rad_s),
        body_rates_frd_rad_s=st.body_rates_frd_rad_s,
        velocity_ned_m_s=st.velocity_ned_m_s,
        velocity_body_frd_m_s=rotate_ned_to_body(st.attitude_q, st.velocity_ned_m_s),
        specific_force_frd_m_s2=force,
        rotor_rpm=rotor_rpm if sample.armed else 0.0,
        on_ground=st.on_ground,
    )
