"""Inner loops of the helicopter (paper eq. 18-21): attitude by cyclic, heading by tail pitch, height by
collective, speed and position by attitude commands. Pure and clock-free; gains from tools/design_gains.py."""

from fcc.control.controller import HeliController, LoopState
from fcc.control.gains import (
    DEFAULT_GAINS,
    AttitudeLoopGains,
    HeadingLoopGains,
    HeliGains,
    PositionLoopGains,
    SpeedLoopGains,
    TrimFeedForward,
    VerticalLoopGains,
)
from fcc.control.setpoint import HOLD, Actuators, ControlSetpoint

__all__ = [
    "DEFAULT_GAINS",
    "HOLD",
    "Actuators",
    "AttitudeLoopGains",
    "ControlSetpoint",
    "HeadingLoopGains",
    "HeliController",
    "HeliGains",
    "LoopState",
    "PositionLoopGains",
    "SpeedLoopGains",
    "TrimFeedForward",
    "VerticalLoopGains",
]
