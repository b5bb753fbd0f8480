"""The flight computer without its links: sensor messages in, actuator commands out, one cycle per HIL_SENSOR.

``FlightComputer`` wires the estimator, the commander (modes), guidance and the inner loops together. It runs on
simulated time alone (HIL_SENSOR.time_usec) and does no I/O, so a test can close the loop with the plant in one
process; ``fcc.node`` is the thin module that connects it to the HIL line and to GCSs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fcc.avoidance import (
    KNOWN,
    SENSED,
    TRAFFIC,
    ObstacleSet,
    ScanTracker,
    SteeringAvoider,
    TrafficTable,
    fuse,
    make_avoider,
    obstacles_from_fence,
)
from fcc.commander import Commander, CommanderParams, CommandResult, FlightMode
from fcc.control.controller import HeliController
from fcc.control.setpoint import Actuators, ControlSetpoint, carried
from fcc.estimation import Estimator
from fcc.estimation.innovation import Trust
from fcc.fcc_params import avoider_params, commander_params, estimator_config, make_registry
from fcc.mission import MissionItem
from fcc.nav_state import NavState
from fcc.params import ParamRegistry
from hil_bridge.contract import ActuatorCommand, GpsFix, HilValue, ObstacleScan, SensorSample, TrafficReport
from hil_bridge.lockstep import HilClock
from hil_bridge.runtime import slots_constructor

# Minimum collective, everything else centred: what a disarmed (or idling) helicopter's rotor is given.
IDLE = Actuators(0.0, 0.0, 0.0, -1.0)
MAX_SAMPLE_TIME_USEC = 2**53  # 285 years: a later HIL_SENSOR time is corrupt (and would overflow int64 maths)
CLOCK_RESYNC_SAMPLES = 250  # 1 s at 250 Hz
# Modes, mission, guidance and avoidance run at 50 Hz (as PX4's and ArduPilot's position and avoidance layers run
# slower than their rate loops); estimation and the control loops on every sample. They were half the FCC's
# cycle at 250 Hz (docs/scale.md).
GUIDANCE_PERIOD_USEC = 20_000
_new_command = slots_constructor(ActuatorCommand)  # ActuatorCommand(...) in field order, cheaper (per cycle)


@dataclass(frozen=True, slots=True)
class _Guidance:
    """One guidance cycle: when, what it asked, and the arming and mode it left."""

    time_usec: int
    setpoint: ControlSetpoint | None
    armed: bool
    mode: FlightMode


@dataclass
class CycleCounters:
    cycles: int = 0
    sensor_rejected: int = 0  # HIL_SENSOR refused by the clock or the estimator
    inputs_rejected: int = 0  # OBSTACLE_DISTANCE and ADSB_VEHICLE with impossible values
    clock_resyncs: int = 0  # the clock re-adopted from the stream after a bad timestamp had pushed it ahead


class FlightComputer:
    def __init__(self, params: ParamRegistry | None = None) -> None:
        self.params = params or make_registry()
        self.clock = HilClock()
        self.estimator = Estimator(estimator_config(self.params))
        self.commander = Commander(commander_params(self.params))
        self.controller = HeliController()
        self.counters = CycleCounters()
        self.nav: NavState | None = None
        self.last_output: Actuators = IDLE
        self._was_armed = False
        self._guidance: _Guidance | None = None  # the last guidance cycle's setpoint
        self._last_cycle_usec: int | None = None
        self._refused_run = 0  # consecutive samples the clock refused, advancing among themselves
        self._refused_last_usec: int | None = None
        self.last_gps: GpsFix | None = None  # the last fix received, for GPS_RAW_INT
        self.fence_items: tuple[MissionItem, ...] = ()  # the GCS's fence: its exclusion circles are known obstacles
        # The obstacle picture (docs/avoidance.md): rebuilt when one of its sources changes, not every cycle.
        self.known = ObstacleSet.empty()
        self._fence_grown: tuple[ObstacleSet, float, ObstacleSet] | None = None  # (fence, OA_FENCE_M, grown)
        self.tracker = ScanTracker()
        self.traffic = TrafficTable(radius_m=self.params.get("OA_ADSB_RAD_M"))
        self.commander.avoider = make_avoider(avoider_params(self.params))  # OA_ALGO
        self.commander.picture = ObstacleSet.empty()
        self._picture_stale = False  # scans or traffic came since the picture was built

    def apply_params(self) -> None:
        """Take new parameter values (after PARAM_SET or a file load) into the flight logic."""
        cp: CommanderParams = commander_params(self.params)
        self.commander.params = cp
        self.commander.speed_m_s = cp.cruise_speed_m_s
        self._apply_avoider()
        self.traffic.radius_m = self.params.get("OA_ADSB_RAD_M")
        self._rebuild_picture()
        self.estimator.reconfigure(estimator_config(self.params))

    def _apply_avoider(self) -> None:
        """The same algorithm takes its new parameters in place, keeping what it holds (an obstacle being passed
        stays held across a PARAM_SET of anything); another OA_ALGO starts afresh."""
        params = avoider_params(self.params)
        avoider = self.commander.avoider
        if avoider is not None and type(params) is type(avoider.params):
            if params != avoider.params:
                avoider.params = params
            return
        self.commander.avoider = make_avoider(params)

    @property
    def time_usec(self) -> int:
        return self.clock.time_usec or 0

    def deliver(self, value: HilValue) -> ActuatorCommand | None:
        """One value from the plant, whatever its kind; the answer when it was a HIL_SENSOR (a control cycle)."""
        if isinstance(value, SensorSample):
            return self.on_sensor(value)
        if isinstance(value, GpsFix):
            self.on_gps(value)
        elif isinstance(value, ObstacleScan):
            self.on_obstacle_scan(value)
        elif isinstance(value, TrafficReport):
            self.on_traffic(value)
        return None

    def on_gps(self, fix: GpsFix) -> None:
        self.last_gps = fix
        self.estimator.on_gps(fix)
        if self.commander.frame is None and self.estimator.frame is not None:
            self.commander.frame = self.estimator.frame
            self.set_fence(self.fence_items)  # a fence that came before the first fix can be placed now

    def on_obstacle_scan(self, scan: ObstacleScan) -> None:
        """OBSTACLE_DISTANCE: the range scan, placed with the estimate of now (the scan is fresh)."""
        nav = self.nav
        if nav is None or not nav.position_valid:
            return
        if not _scan_ok(scan):
            self.counters.inputs_rejected += 1
            return
        known = self.known if int(self.params.get("OA_SOURCES")) & KNOWN else None  # the fence's hits are its own
        self.tracker.update(scan, (nav.position_ned_m[0], nav.position_ned_m[1]), nav.yaw_rad, nav.time_usec, known)
        self._picture_stale = True

    def on_traffic(self, report: TrafficReport) -> None:
        """ADSB_VEHICLE: another RUAV or a transponder-equipped mover."""
        if self.estimator.frame is None or self.nav is None:
            return
        if not _traffic_ok(report):
            self.counters.inputs_rejected += 1
            return
        self.traffic.update(report, self.estimator.frame, self.nav.time_usec)
        self._picture_stale = True  # rebuilt once before the next cycle, not once per report of a burst

    def _rebuild_picture(self) -> None:
        self._picture_stale = False
        now = self.time_usec
        sources = int(self.params.get("OA_SOURCES"))
        self.commander.picture = fuse(  # None: a source left out (fuse takes it as empty; no set built for it)
            self._fence_avoided() if sources & KNOWN else None,
            self.tracker.obstacles(now) if sources & SENSED else None,
            self.traffic.obstacles(now) if sources & TRAFFIC else None,
            anchored_ids=self.tracker.anchored_ids(),
        )

    def _fence_avoided(self) -> ObstacleSet:
        """The fence's circles as the avoider sees them, grown by OA_FENCE_M: each is placed through the GPS fix,
        whose error (0.4 m per axis, correlated over 30 s) a scanned obstacle's relative position does not carry.
        The tracker's filter of the fence's own hits keeps the circles as they are."""
        grow = float(self.params.get("OA_FENCE_M"))
        cached = self._fence_grown
        if cached is None or cached[0] is not self.known or cached[1] != grow:
            cached = (self.known, grow, self.known.grown(grow))
            self._fence_grown = cached
        return cached[2]

    def on_sensor(self, sample: SensorSample) -> ActuatorCommand:
        """One control cycle; the answer carries the sample's time (lockstep matches on it)."""
        self.counters.cycles += 1
        if not self._sample_time_plausible(sample):
            self.counters.sensor_rejected += 1
            return self._answer(sample.time_usec, self.last_output)
        if self._picture_stale:  # at the clock of the reports' arrival, as if rebuilt on each
            self._rebuild_picture()
        if sample.reset:
            self._restart()
        if not self.clock.update(sample.time_usec, reset=sample.reset):
            self.counters.sensor_rejected += 1
            return self._answer(sample.time_usec, self.last_output)
        nav = self.estimator.on_sensor(sample)
        if nav is None:  # refused: fly on the last good estimate until the failsafe says otherwise
            self.counters.sensor_rejected += 1
            nav = self.nav
        if nav is None:
            return self._answer(sample.time_usec, IDLE)
        self.nav = nav
        cmd = self.commander
        cmd.check_estimate(self.estimator.trust == Trust.TRUSTED, sample.time_usec)
        setpoint = self._guidance_setpoint(nav, sample.time_usec)
        if cmd.armed and not self._was_armed:
            self.controller.reset()
        self._was_armed = cmd.armed
        dt = 0.0 if self._last_cycle_usec is None else (sample.time_usec - self._last_cycle_usec) * 1e-6
        self._last_cycle_usec = sample.time_usec
        if setpoint is None:
            out = IDLE
            self.controller.reset()
        else:
            out = self.controller.update(nav, setpoint, dt)
        self.last_output = out
        return self._answer(sample.time_usec, out)

    def _guidance_setpoint(self, nav: NavState, time_usec: int) -> ControlSetpoint | None:
        """The commander's setpoint: made afresh every GUIDANCE_PERIOD_USEC, or at once when the arming or the
        mode changed since (a GCS command between cycles); in between, the last one carried along its rates."""
        cmd, last = self.commander, self._guidance
        if (last is None or time_usec - last.time_usec >= GUIDANCE_PERIOD_USEC or time_usec < last.time_usec
                or (cmd.armed, cmd.mode) != (last.armed, last.mode)):  # fmt: skip
            setpoint = cmd.update(nav, self.estimator.gps_ok(time_usec), self.estimator.imu_failed)
            self._guidance = _Guidance(time_usec, setpoint, cmd.armed, cmd.mode)
            return setpoint
        if last.setpoint is None:
            return None
        return carried(last.setpoint, (time_usec - last.time_usec) * 1e-6)

    def _restart(self) -> None:
        """A simulation reset: nothing timed or placed before it may leak into the new run (a lockstep run must
        depend on the seed alone, not on how long this FCC ran before the plant restarted). The estimator resets
        itself on the same sample; the commander and the obstacle picture start again here, the GCS's plans stay.
        """
        self._last_cycle_usec = None  # time starts again
        self.nav = None
        self.last_gps = None
        self.last_output = IDLE
        self._was_armed = False
        self._guidance = None
        self.controller.reset()
        self.commander.restart()
        self.known = ObstacleSet.empty()  # placed again in the new origin with the first fix (on_gps)
        self.tracker = ScanTracker()
        self.traffic = TrafficTable(radius_m=self.params.get("OA_ADSB_RAD_M"))
        self.commander.picture = ObstacleSet.empty()
        self._picture_stale = False

    def _sample_time_plausible(self, sample: SensorSample) -> bool:
        """A corrupt or hostile timestamp must not take the clock (found by tools/mavfuzz.py): times beyond any
        run's are refused, and a clock pushed ahead by one such sample is re-adopted from the stream after
        CLOCK_RESYNC_SAMPLES samples in a row that it refused but that advance among themselves (a restart)."""
        if not 0 <= sample.time_usec <= MAX_SAMPLE_TIME_USEC:
            return False
        last = self.clock.time_usec
        if sample.reset or last is None or sample.time_usec > last:
            self._refused_run = 0
            return True
        prev = self._refused_last_usec
        self._refused_last_usec = sample.time_usec
        self._refused_run = self._refused_run + 1 if prev is not None and sample.time_usec > prev else 1
        if self._refused_run < CLOCK_RESYNC_SAMPLES:
            return True  # the clock refuses it and counts it, as before
        self._refused_run = 0
        self.counters.clock_resyncs += 1
        self.clock.time_usec = None  # adopt this sample's time afresh
        self.estimator.reset()
        self._last_cycle_usec = None
        return True

    def _answer(self, time_usec: int, out: Actuators) -> ActuatorCommand:
        return _new_command(time_usec, out.lateral_cyclic, out.longitudinal_cyclic, out.tail_pitch, out.collective,
                            self.commander.armed, True)  # fmt: skip

    def set_fence(self, items: tuple[MissionItem, ...]) -> None:
        self.fence_items = items
        frame = self.estimator.frame
        self.known = obstacles_from_fence(items, frame) if frame is not None and items else ObstacleSet.empty()
        self._rebuild_picture()

    # --- GCS-facing conveniences ------------------------------------------------------------------------------
    def arm(self) -> CommandResult:
        return self.commander.arm(self.estimator.converged)

    @property
    def mode(self) -> FlightMode:
        return self.commander.mode


def exercise_kernels() -> None:
    """The estimator's, the controller's and the movers' guard's numba kernels called once each, through the real
    code paths, so with the argument types the cycles pass (another type would compile again): they are compiled,
    or loaded from numba's cache, now (``fcc.node.warm_up_kernels``)."""
    est = Estimator()
    for k in range(2):  # the second sample is the first with a time step: the kernel's call
        est.on_sensor(SensorSample(k * 4000, (0.0, 0.0, -9.80665), (0.0, 0.0, 0.0), (0.2, 0.0, 0.4), 1013.25, 0.0,
                                   15.0))  # fmt: skip
    nav = NavState(0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    HeliController().update(nav, ControlSetpoint(), 0.004)
    # the steering behaviours' scans and guards: a pole and a RUAV dead ahead, so every kernel runs
    picture = ObstacleSet.build([(12.0, 0.0), (9.0, 2.0)], [1.0, 0.775], [(0.0, 0.0), (-4.0, 0.0)], [KNOWN, TRAFFIC])
    for obstacles in (picture, ObstacleSet.build([(12.0, 0.0)], [1.0])):
        SteeringAvoider().update((0.0, 0.0), (4.0, 0.0), (4.0, 0.0), obstacles, 0, 5.0, (40.0, 0.0))


def _scan_ok(scan: ObstacleScan) -> bool:
    """A range scan whose geometry is physical (found by mavfuzz); a distance may be NaN ("unknown") or +inf
    ("nothing within range", as the contract decodes it), never negative."""
    return (
        math.isfinite(scan.increment_deg) and 0.0 < scan.increment_deg <= 360.0
        and math.isfinite(scan.angle_offset_deg) and abs(scan.angle_offset_deg) <= 360.0
        and math.isfinite(scan.max_distance_m) and 0.0 <= scan.min_distance_m < scan.max_distance_m
        and not any(d < 0.0 for d in scan.distances_m)
    )  # fmt: skip


def _traffic_ok(r: TrafficReport) -> bool:
    """An ADS-B report of a place on Earth, moving at a possible speed (found by mavfuzz)."""
    values = (r.lat_deg, r.lon_deg, r.course_rad, r.ground_speed_m_s, r.climb_rate_m_s)
    return (
        all(math.isfinite(v) for v in values)
        and abs(r.lat_deg) <= 90.0 and abs(r.lon_deg) <= 180.0 and 0.0 <= r.ground_speed_m_s < 1000.0
        and (math.isfinite(r.altitude_msl_m) or math.isnan(r.altitude_msl_m))
    )  # fmt: skip
