"""The world stepped in simulated time, without any I/O: vehicles, their sensors, obstacles, clearances.

``Simulation.outputs(step)`` gives what each vehicle's FCC receives at a step (HIL_SENSOR every step, HIL_GPS,
OBSTACLE_DISTANCE and ADSB_VEHICLE at their rates); ``Simulation.advance(commands)`` integrates every vehicle one
step with the actuators it was given. ``plant.node`` wires this to the HIL links; an in-process closed loop (tests,
tools) can drive it directly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from hil_bridge.contract import ActuatorCommand, HilValue
from hil_bridge.geo import LocalFrame
from hil_bridge.rates import DEFAULT_HIL_RATE_HZ
from plant.dynamics import CALM, Dynamics, RotorControls, RotorcraftState, SmallHelicopter, sanitize_controls
from plant.dynamics.heli import yaw_rad
from plant.dynamics.trim import quat_from_euler
from plant.scenario import Scenario
from plant.sensors import SensorParams, SensorSuite
from plant.wind import WindField
from plant.world import ClearanceMonitor, World

# Rates of the slower messages, as whole numbers of steps at the default 250 Hz; offsets spread them over steps
# so no single step carries every message at once.
GPS_RATE_HZ = 10.0
SCAN_RATE_HZ = 10.0
ADSB_RATE_HZ = 2.0

DISARMED = RotorControls()  # collective at its minimum: a vehicle without an FCC sits on the ground


@dataclass
class SimVehicle:
    """One vehicle's run-time record (mutable: it is the simulation's bookkeeping, not a message)."""

    sysid: int
    state: RotorcraftState
    sensors: SensorSuite
    controls: RotorControls = DISARMED
    armed: bool = False
    fixed_inputs: int = 0  # NaN or out-of-range actuator values clamped so far
    path_length_m: float = 0.0
    airborne_s: float = 0.0
    wind: WindField | None = None  # None: calm air


@dataclass(frozen=True, slots=True)
class TruthSample:
    """The plant's truth of one vehicle at one step, for logs and scoring (never sent to an FCC)."""

    time_usec: int
    sysid: int
    state: RotorcraftState
    controls: RotorControls
    armed: bool


@dataclass
class Simulation:
    scenario: Scenario
    rate_hz: float = DEFAULT_HIL_RATE_HZ
    seed: int = 0
    model: Dynamics = field(default_factory=SmallHelicopter)
    sensor_params: SensorParams = field(default_factory=SensorParams)

    def __post_init__(self) -> None:
        if not (self.rate_hz > 0.0 and math.isfinite(self.rate_hz)):
            raise ValueError(f"rate_hz must be positive, got {self.rate_hz}")
        self.dt_s = 1.0 / self.rate_hz
        self.step_usec = round(1e6 / self.rate_hz)
        self.frame = LocalFrame(self.scenario.home)
        self.world = World(self.scenario)
        self.clearance = ClearanceMonitor(self.world, self.model.vehicle_radius_m)
        root = np.random.SeedSequence(self.seed)
        streams = root.spawn(len(self.scenario.vehicles) + 1)
        self.scan_rng = np.random.default_rng(streams[-1])
        self.vehicles: list[SimVehicle] = []
        for spec, stream in zip(self.scenario.vehicles, streams, strict=False):
            yaw = math.radians(spec.start_heading_deg)
            state = RotorcraftState(
                position_ned_m=(spec.start_ne_m[0], spec.start_ne_m[1], 0.0),
                attitude_q=quat_from_euler(0.0, 0.0, yaw),
                on_ground=True,
            )
            sensors = SensorSuite(self.sensor_params, self.frame, np.random.default_rng(stream))
            self.vehicles.append(SimVehicle(spec.sysid, state, sensors))
        # --- wind (issue 14): one field per vehicle, its own stream; the model's own turbulence replaces ours
        wind_cfg = self.scenario.world.wind
        if self.model.makes_turbulence:
            wind_cfg = replace(wind_cfg, turbulence="none")
        if not wind_cfg.is_calm:
            for v, stream in zip(self.vehicles, root.spawn(len(self.vehicles)), strict=True):
                v.wind = WindField(wind_cfg, np.random.default_rng(stream))
        # --- end wind
        self.index_of = {v.sysid: i for i, v in enumerate(self.vehicles)}
        self.step_count = 0
        self.announce_reset = False  # set by whoever restarts a run: the next samples carry HIL_SENSOR's reset bit
        self._every_gps = max(1, round(self.rate_hz / GPS_RATE_HZ))
        self._every_scan = max(1, round(self.rate_hz / SCAN_RATE_HZ))
        self._every_adsb = max(1, round(self.rate_hz / ADSB_RATE_HZ))

    @property
    def time_usec(self) -> int:
        """Simulated time of the current step; the first sample is stamped one step after zero."""
        return (self.step_count + 1) * self.step_usec

    @property
    def time_s(self) -> float:
        return self.time_usec * 1e-6

    def outputs(self) -> dict[int, list[HilValue]]:
        """What each vehicle's FCC receives at the current step."""
        k = self.step_count
        t_us = self.time_usec
        t_s = t_us * 1e-6
        want_scan = k % self._every_scan == self._every_scan // 2
        want_adsb = k % self._every_adsb == self._every_adsb // 4
        positions = velocities = yaws = None
        if want_scan or want_adsb:
            positions = np.array([v.state.position_ned_m for v in self.vehicles])
            velocities = np.array([v.state.velocity_ned_m_s for v in self.vehicles])
            yaws = [yaw_rad(v.state.attitude_q) for v in self.vehicles]
        out: dict[int, list[HilValue]] = {}
        for i, v in enumerate(self.vehicles):
            wind = CALM if v.wind is None else v.wind.wind_ned_m_s
            sf = self.model.specific_force_frd_m_s2(v.state, v.controls, wind)
            sample = v.sensors.imu_sample(t_us, v.state, sf, wind)
            if self.announce_reset:
                sample = replace(sample, reset=True)
            values: list[HilValue] = [sample]
            fix = v.sensors.gps_fix(t_us, v.state)
            if fix is not None:
                values.append(fix)
            if want_scan:
                values.append(self.world.range_scan(t_us, t_s, i, positions[:, :2], yaws[i],
                                                    self.model.vehicle_radius_m, altitudes_m=-positions[:, 2],
                                                    rng=self.scan_rng))
            if want_adsb:
                values.extend(self.world.traffic_for(i, t_s, positions, velocities, self.frame))
            out[v.sysid] = values
        self.announce_reset = False
        return out

    def apply(self, sysid: int, command: ActuatorCommand) -> None:
        """Take an FCC's actuator command for its vehicle; bad values are fixed and counted, never integrated."""
        v = self.vehicles[self.index_of[sysid]]
        if command.armed:
            # A NaN channel (x != x) holds its last good value rather than jumping to mid travel.
            lat, lon = command.lateral_cyclic, command.longitudinal_cyclic
            ped, col = command.tail_pitch, command.collective
            prev = v.controls
            raw = RotorControls(
                prev.lateral_cyclic if lat != lat else lat,
                prev.longitudinal_cyclic if lon != lon else lon,
                prev.tail_pitch if ped != ped else ped,
                prev.collective if col != col else col,
            )
            nan_count = (lat != lat) + (lon != lon) + (ped != ped) + (col != col)
        else:  # PX4 sends zeros while disarmed; a disarmed rotor gives no lift whatever it says
            raw, nan_count = DISARMED, 0
        v.controls, fixed = sanitize_controls(raw)
        v.fixed_inputs += fixed + nan_count
        v.armed = command.armed

    def advance(self) -> None:
        """Integrate every vehicle one step with the controls it holds; record clearances."""
        dt = self.dt_s
        for v in self.vehicles:
            before = v.state
            if v.wind is None:
                v.state = self.model.step(before, v.controls, dt)
            else:  # wind held over the step, then moved on to the new position and speed
                v.state = self.model.step(before, v.controls, dt, v.wind.wind_ned_m_s)
                v.wind.advance(dt, -v.state.position_ned_m[2], v.state.velocity_ned_m_s)
            if not v.state.on_ground:
                v.airborne_s += dt
                v.path_length_m += math.hypot(
                    v.state.position_ned_m[0] - before.position_ned_m[0],
                    v.state.position_ned_m[1] - before.position_ned_m[1],
                )
        self.step_count += 1
        self.clearance.update(self.time_s, [v.state.position_ned_m for v in self.vehicles])

    def truth(self) -> list[TruthSample]:
        t = self.time_usec
        return [TruthSample(t, v.sysid, v.state, v.controls, v.armed) for v in self.vehicles]

    def run_step(self, commands: Mapping[int, ActuatorCommand]) -> None:
        """Apply the commands that came for this step, then advance (vehicles without one hold their last)."""
        for sysid, cmd in commands.items():
            self.apply(sysid, cmd)
        self.advance()
