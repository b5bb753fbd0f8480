"""FlightGear's native FDM packet, ``FGNetFDM`` version 24 (FlightGear's ``src/Network/net_fdm.hxx``).

One fixed-size record in network byte order (big-endian), fields in the header's order. FlightGear reads it with
``--fdm=null --native-fdm=socket,in,RATE,,PORT,udp`` and puts the aircraft where it says. docs/flightgear.md lists
what each field gets from the plant.
"""

from __future__ import annotations

import math
import struct

from plant.flightgear.pose import FlightGearPose

FG_NET_FDM_VERSION = 24
FG_MAX_ENGINES = 4
FG_MAX_WHEELS = 3
FG_MAX_TANKS = 4

M_TO_FT = 1.0 / 0.3048
M_S_TO_KT = 3600.0 / 1852.0
VISIBILITY_M = 25_000.0  # FlightGear ignores it on input; a clear day, as JSBSim's FlightGear output sends
MIN_AIRSPEED_FOR_ANGLES_M_S = 0.5  # below this alpha and beta are 0 (undefined at rest)

# version, padding; longitude, latitude, altitude; agl, phi, theta, psi, alpha, beta; phidot, thetadot, psidot,
# vcas, climb_rate, v_north, v_east, v_down, v_wind_body_north/east/down; A_X/Y/Z_pilot; stall_warning, slip_deg;
# num_engines, eng_state[4], then rpm, fuel_flow, fuel_px, egt, cht, mp_osi, tit, oil_temp, oil_px [4 each];
# num_tanks, fuel_quantity[4]; num_wheels, wow[3], gear_pos[3], gear_steer[3], gear_compression[3];
# cur_time, warp, visibility; elevator, elevator_trim_tab, left/right_flap, left/right_aileron, rudder, nose_wheel,
# speedbrake, spoilers.
FDM_FORMAT = ">II3d6f11f3f2fI4I36fI4fI3I9fIif10f"
FDM_STRUCT = struct.Struct(FDM_FORMAT)
FDM_SIZE = FDM_STRUCT.size  # 408 bytes


def aero_angles(velocity_body_frd_m_s: tuple[float, float, float]) -> tuple[float, float]:
    """Angle of attack and sideslip of the body velocity (still air), 0 when nearly at rest."""
    u, v, w = velocity_body_frd_m_s
    speed = math.sqrt(u * u + v * v + w * w)
    if speed < MIN_AIRSPEED_FOR_ANGLES_M_S:
        return 0.0, 0.0
    return math.atan2(w, u), math.asin(max(-1.0, min(1.0, v / speed)))


def pack_fdm(pose: FlightGearPose, unix_time_s: int = 0) -> bytes:
    """The FGNetFDM v24 packet of one vehicle (the rotor as engine 0, the skids as three wheels)."""
    vn, ve, vd = pose.velocity_ned_m_s
    ub, vb, wb = pose.velocity_body_frd_m_s
    ax, ay, az = pose.specific_force_frd_m_s2
    alpha, beta = aero_angles(pose.velocity_body_frd_m_s)
    airspeed_kt = math.sqrt(ub * ub + vb * vb + wb * wb) * M_S_TO_KT  # no wind, sea-level density: CAS = TAS
    running = pose.rotor_rpm > 0.0
    engines = [0.0] * (9 * FG_MAX_ENGINES)  # rpm, fuel_flow, fuel_px, egt, cht, mp_osi, tit, oil_temp, oil_px
    engines[0] = pose.rotor_rpm
    wow = 1 if pose.on_ground else 0
    return FDM_STRUCT.pack(
        FG_NET_FDM_VERSION, 0,
        pose.lon_rad, pose.lat_rad, pose.alt_msl_m,
        pose.agl_m, pose.roll_rad, pose.pitch_rad, pose.heading_rad, alpha, beta,
        *pose.euler_rates_rad_s,
        airspeed_kt, -vd * M_TO_FT, vn * M_TO_FT, ve * M_TO_FT, vd * M_TO_FT,
        ub * M_TO_FT, vb * M_TO_FT, wb * M_TO_FT,
        ax * M_TO_FT, ay * M_TO_FT, az * M_TO_FT,
        0.0, 0.0,
        1, 2 if running else 0, 0, 0, 0, *engines,
        0, *([0.0] * FG_MAX_TANKS),
        FG_MAX_WHEELS, *([wow] * FG_MAX_WHEELS), *([1.0] * FG_MAX_WHEELS), *([0.0] * (2 * FG_MAX_WHEELS)),
        unix_time_s & 0xFFFFFFFF, 0, VISIBILITY_M,
        *([0.0] * 10),
    )  # fmt: skip
