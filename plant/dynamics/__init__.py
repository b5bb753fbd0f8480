"""Vehicle dynamics of the plant: the state, the airframe parameters, the `Dynamics` protocol and its models."""

from __future__ import annotations

from typing import Protocol

from plant.dynamics.controls import sanitize_controls
from plant.dynamics.heli import HeliLoads, SmallHelicopter
from plant.dynamics.params import X_CELL_60, HeliParams, blade_pitch_rad
from plant.dynamics.state import Quat, RotorControls, RotorcraftState, Vec3


class Dynamics(Protocol):
    """What the plant's world steps. Implementations: `SmallHelicopter` (custom model), `JSBSimHelicopter`."""

    @property
    def vehicle_radius_m(self) -> float:
        """Size for collision tests (the main-rotor radius)."""
        ...

    def step(self, state: RotorcraftState, controls: RotorControls, dt_s: float) -> RotorcraftState:
        """The state dt_s later with the controls held; no mutation of the arguments, no I/O, no globals.

        `SmallHelicopter.step` is a pure function. `JSBSimHelicopter` keeps one JSBSim instance per vehicle
        (JSBSim is stateful): deterministic for a given sequence of calls, and a state it did not return itself
        re-initializes an instance from that state.

        Controls are sanitized inside (NaN -> neutral, clamped to [-1, 1]); call `sanitize_controls` first to count.
        """
        ...

    def specific_force_frd_m_s2(self, state: RotorcraftState, controls: RotorControls) -> Vec3:
        """(total force - gravity) / mass in body FRD axes at this state: the ideal accelerometer reading.

        (0, 0, -g) at rest on level ground.
        """
        ...


__all__ = [
    "X_CELL_60",
    "Dynamics",
    "HeliLoads",
    "HeliParams",
    "Quat",
    "RotorControls",
    "RotorcraftState",
    "SmallHelicopter",
    "Vec3",
    "blade_pitch_rad",
    "sanitize_controls",
]
