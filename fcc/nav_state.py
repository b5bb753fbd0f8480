"""What the estimator hands the controllers each cycle: the vehicle's estimated state, as a frozen value.

The FCC never sees the plant's truth; in tests a truth-derived NavState may stand in for the estimator's output.
Frames: NED local (origin at home), body FRD, quaternion scalar-first body -> NED; SI units, radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def euler_from_quat(q: Quat) -> Vec3:
    """(roll, pitch, yaw) in radians, ZYX (yaw-pitch-roll) convention, from a body->NED quaternion."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


@dataclass(frozen=True, slots=True)
class NavState:
    time_usec: int
    position_ned_m: Vec3
    velocity_ned_m_s: Vec3
    attitude_q: Quat
    body_rates_frd_rad_s: Vec3
    on_ground: bool = False  # the estimator's belief (landed detector), not the plant's flag
    position_valid: bool = True  # horizontal position is known (GPS fused recently)

    @property
    def euler_rad(self) -> Vec3:
        return euler_from_quat(self.attitude_q)

    @property
    def yaw_rad(self) -> float:
        return self.euler_rad[2]
