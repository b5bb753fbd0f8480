"""What the outer code (guidance, modes) asks of the controller, and what the controller answers.

Each axis takes a target, a rate, or both (the rate then is a feed-forward on top of holding the target):

| axis | target | rate | neither |
|---|---|---|---|
| horizontal | `position_ne_m` | `velocity_ne_m_s` | hold the position where it was dropped |
| vertical | `down_m` | `climb_rate_m_s` (+ up) | hold the height where it was dropped |
| heading | `yaw_rad` | `yaw_rate_rad_s` (+ right) | hold the heading where it was dropped |

A field that is not finite counts as absent (so a NaN from upstream holds, it does not fly). NED local frame,
origin at home: `down_m` is minus the height above home.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hil_bridge.runtime import slots_constructor

NE = tuple[float, float]


@dataclass(frozen=True, slots=True)
class ControlSetpoint:
    position_ne_m: NE | None = None  # horizontal target (north, east of the NED frame)
    velocity_ne_m_s: NE | None = None  # horizontal velocity (north, east); with a position: its feed-forward
    down_m: float | None = None  # height target, NED down (-10.0 is 10 m above home)
    climb_rate_m_s: float | None = None  # + up; with down_m: its feed-forward
    yaw_rad: float | None = None  # heading target
    yaw_rate_rad_s: float | None = None  # + right (clockwise from above); with yaw_rad: its feed-forward


HOLD = ControlSetpoint()  # hold position, height and heading where they are
_new_setpoint = slots_constructor(ControlSetpoint)  # ControlSetpoint(...) without the frozen __init__'s cost


def carried(sp: ControlSetpoint, elapsed_s: float) -> ControlSetpoint:
    """The setpoint ``elapsed_s`` after it was made, each target moved on by its own rate (its feed-forward).

    Guidance runs slower than the control loop that follows it (fcc.core): between two guidance cycles the
    controller tracks a target that keeps moving as commanded, not one that jumps at each guidance cycle.
    """
    if elapsed_s <= 0.0:
        return sp
    pos, vel, down, climb, yaw, yaw_rate = (sp.position_ne_m, sp.velocity_ne_m_s, sp.down_m, sp.climb_rate_m_s,
                                            sp.yaw_rad, sp.yaw_rate_rad_s)  # fmt: skip
    moved = False
    if pos is not None and vel is not None and math.isfinite(vel[0]) and math.isfinite(vel[1]):
        pos, moved = (pos[0] + vel[0] * elapsed_s, pos[1] + vel[1] * elapsed_s), True
    if down is not None and climb is not None and math.isfinite(climb):
        down, moved = down - climb * elapsed_s, True  # climb is + up, down is + down
    if yaw is not None and yaw_rate is not None and math.isfinite(yaw_rate):
        yaw, moved = math.remainder(yaw + yaw_rate * elapsed_s, math.tau), True
    return _new_setpoint(pos, vel, down, climb, yaw, yaw_rate) if moved else sp


@dataclass(frozen=True, slots=True)
class Actuators:
    """The four normalized channels, each in [-1, 1], named as RotorControls (HIL_ACTUATOR_CONTROLS 0-3)."""

    lateral_cyclic: float
    longitudinal_cyclic: float
    tail_pitch: float
    collective: float

    def as_tuple(self) -> tuple[float, float, float, float]:
        """In HIL_ACTUATOR_CONTROLS order: controls[0..3]."""
        return (self.lateral_cyclic, self.longitudinal_cyclic, self.tail_pitch, self.collective)
