"""Vehicle dynamics of the plant: the state, the airframe parameters, the `Dynamics` protocol and its models."""

from __future__ import annotations

from typing import Protocol

from plant.dynamics.controls import sanitize_controls
from plant.dynamics.heli import HeliLoads, SmallHelicopter
from plant.dynamics.params import X_CELL_60, HeliParams, blade_pitch_rad
from plant.dynamics.state import CALM, Quat, RotorControls, RotorcraftState, Vec3


class Dynamics(Protocol):
    """What the plant's world steps. Implementations: `SmallHelicopter` (custom model), `JSBSimHelicopter`."""

    @property
    def vehicle_radius_m(self) -> float:
        """Size for collision tests (the main-rotor radius)."""
        ...

    @property
    def makes_turbulence(self) -> bool:
        """True when the model adds its own turbulence to the wind it is given (JSBSim's Milspec Dryden); the
        world then passes the steady wind and gusts only."""
        ...

    def step(
        self, state: RotorcraftState, controls: RotorControls, dt_s: float, wind_ned_m_s: Vec3 = CALM
    ) -> RotorcraftState:
        """The state dt_s later with the controls and the wind held; no mutation of the arguments, no I/O, no globals.

        wind_ned_m_s: the air mass's velocity at the vehicle (NED, where the air goes); the aerodynamics see the
        velocity through the air, the ground velocity minus this.

        `SmallHelicopter.step` is a pure function. `JSBSimHelicopter` keeps one JSBSim instance per vehicle
        (JSBSim is stateful): deterministic for a given sequence of calls, and a state it did not return itself
        re-initializes an instance from that state.

        Controls are sanitized inside (NaN -> neutral, clamped to [-1, 1]); call `sanitize_controls` first to count.
        """
        ...

    def specific_force_frd_m_s2(
        self, state: RotorcraftState, controls: RotorControls, wind_ned_m_s: Vec3 = CALM
    ) -> Vec3:
        """(total force - gravity) / mass in body FRD axes at this state in this wind: the ideal accelerometer.

        (0, 0, -g) at rest on level ground.
        """
        ...


__all__ = [
    "CALM",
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
