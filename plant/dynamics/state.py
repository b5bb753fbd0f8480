"""The rotorcraft's state and controls as frozen values (no positional arrays).

Frames: NED (north, east, down) for position and velocity, origin at home; body FRD (forward, right, down).
The attitude quaternion is scalar-first and rotates body vectors into NED (MAVLink's convention).
Plain Python floats in tuples: one vehicle's 3-vectors are far cheaper this way than as small numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
CALM: Vec3 = (0.0, 0.0, 0.0)  # no wind: the air mass at rest in the NED frame


@dataclass(frozen=True, slots=True)
class RotorcraftState:
    """Everything the dynamics integrate, in SI units."""

    position_ned_m: Vec3 = (0.0, 0.0, 0.0)
    velocity_ned_m_s: Vec3 = (0.0, 0.0, 0.0)
    attitude_q: Quat = (1.0, 0.0, 0.0, 0.0)  # body -> NED, scalar first
    body_rates_frd_rad_s: Vec3 = (0.0, 0.0, 0.0)  # p, q, r
    flapping_rad: tuple[float, float] = (0.0, 0.0)  # a1s (longitudinal, + tilts aft), b1s (lateral, + tilts right)
    inflow_m_s: float = 0.0  # main-rotor induced velocity w_i, positive down through the disc
    on_ground: bool = True
    tail_inflow_m_s: float = 0.0  # tail-rotor induced velocity, positive to the right (the wake, against its thrust)


@dataclass(frozen=True, slots=True)
class RotorControls:
    """Pilot inputs, each normalized to [-1, 1] (HIL_ACTUATOR_CONTROLS controls[0..3]).

    Signs follow the body moments they command (FRD, as PX4's torque setpoints): a positive input gives a positive
    moment about its axis.
    """

    lateral_cyclic: float = 0.0  # + rolls right (positive L)
    longitudinal_cyclic: float = 0.0  # + pitches nose up, aft stick (positive M)
    tail_pitch: float = 0.0  # + yaws right, nose clockwise seen from above (positive N)
    collective: float = -1.0  # + climbs; -1 is the lowest blade pitch
