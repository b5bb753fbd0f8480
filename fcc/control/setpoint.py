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

from dataclasses import dataclass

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
