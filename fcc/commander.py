"""Flight modes, arming and failsafes: what the vehicle should do this cycle, as a ControlSetpoint.

Pure of I/O: the node feeds it the estimate, the time (simulated, from HIL_SENSOR) and the GCS's commands; it
answers with a setpoint (None while disarmed) and queues events (STATUSTEXT lines, MISSION_ITEM_REACHED). The
modes, and the number each has in HEARTBEAT.custom_mode (docs/fcc.md):

| mode | custom_mode | what it does |
|---|---|---|
| STANDBY | 1 | on the ground; disarmed, or armed and idle (auto-disarm after ``COM_DISARM_S``) |
| TAKEOFF | 2 | climb vertically to the take-off altitude, then HOLD (or go on with the mission) |
| MISSION | 3 | fly the stored items in order, each reached within ``NAV_ACC_RAD_M`` |
| HOLD | 4 | hold the position, height and heading where it was entered |
| RTL | 5 | climb to ``RTL_ALT_M`` (if lower), fly home, land |
| LAND | 6 | descend where it is, disarm on touchdown |

Failsafes (each reaction documented in docs/fcc.md): GPS lost in flight -> LAND without position hold; IMU data
garbage (the estimator's ``imu_failed``) -> LAND on the last good estimate; GCS link lost (after one was seen) ->
RTL unless flying a mission (``FS_GCS_ACT``); HIL link silent -> nothing can be flown without sensors, so the FCC
reports it and, when sensors come back after a gap, re-enters HOLD.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace
from enum import Enum

from fcc.avoidance import AvoiderProtocol, ObstacleSet
from fcc.control.setpoint import ControlSetpoint
from fcc.guidance import GuidanceParams, leg_guidance, passed_finish_line
from fcc.mission import MissionItem, MissionSequencer
from fcc.mission.items import MissionCommand
from fcc.nav_state import NavState
from fcc.severity import Severity
from hil_bridge.geo import GeoPoint, LocalFrame
from hil_bridge.mavlink_policy import FlightMode  # the modes' table, shared with the gcs library

NE = tuple[float, float]
CORNER_MIN_SPEED_M_S = 1.0


@dataclass(frozen=True, slots=True)
class CommanderParams:
    """Flight-logic parameters (registered in fcc.fcc_params with these defaults and ranges)."""

    cruise_speed_m_s: float = 5.0
    max_side_speed_m_s: float = 5.0
    acceptance_radius_m: float = 2.0
    acceptance_alt_m: float = 1.0
    # A waypoint flown through also counts as reached past its finish line within this of it (0: off); an
    # avoidance detour that passes it wider than the acceptance radius then goes on instead of turning back.
    finish_radius_m: float = 10.0
    takeoff_alt_m: float = 10.0
    climb_rate_m_s: float = 1.5
    land_speed_m_s: float = 0.8
    land_slow_speed_m_s: float = 0.4  # below land_slow_height_m
    land_slow_height_m: float = 2.0
    # A landing's descent begins within the acceptance radius once the vehicle has slowed to this, or is within
    # land_entry_radius_m of the point: handed over at speed, the position hold's slow pull (0.3 /s) asked for far
    # less than the braking flown, the speed loop's integrator wound up nose-up and the vehicle then backed 1.4 m off.
    land_entry_speed_m_s: float = 0.5
    land_entry_radius_m: float = 0.5
    rtl_alt_m: float = 15.0
    disarm_after_idle_s: float = 10.0
    touchdown_s: float = 1.0
    gcs_failsafe_action: int = 2  # 0 none, 1 RTL always, 2 RTL unless in a mission
    guidance: GuidanceParams = GuidanceParams()
    estimate_hold_s: float = 5.0  # HOLD this long on an untrusted estimate, then LAND (FS_EKF_HOLD_S)
    restart_leg_after_avoid: bool = True  # the leg restarts where the avoider lets go (NAV_OA_RESTART)


class CommandResult(Enum):
    """What the commander answers a request with; the GCS endpoint maps it to MAV_RESULT."""

    ACCEPTED = "accepted"
    DENIED = "denied"  # not now, and not until something changes (not armed, no mission, bad value)
    TEMPORARILY_REJECTED = "temporarily rejected"  # busy: try again shortly


@dataclass(frozen=True, slots=True)
class Event:
    severity: Severity
    text: str


class Commander:
    def __init__(self, params: CommanderParams | None = None) -> None:
        self.params = params or CommanderParams()
        self.mode = FlightMode.STANDBY
        self.armed = False
        self.frame: LocalFrame | None = None  # the estimator's origin, to place lat/lon items
        self.home_ned_m: tuple[float, float, float] | None = None
        self.mission: tuple[MissionItem, ...] = ()
        self.sequencer = MissionSequencer(())
        self.events: deque[Event] = deque(maxlen=64)
        self.reached: deque[int] = deque(maxlen=64)  # MISSION_ITEM_REACHED to send
        self.speed_m_s = self.params.cruise_speed_m_s
        self.nav: NavState | None = None
        self.gps_ok = False
        self.imu_failed = False
        self._hold_point: tuple[float, float, float, float] | None = None  # n, e, d, yaw
        self._leg_start: NE | None = None
        self._leg_origin: NE | None = None  # where the leg began as planned (the avoidance restarts _leg_start)
        self._avoiding = False  # the avoider's command was flown last cycle
        self._target_down: float | None = None  # ramped height target
        self._takeoff_then_mission = False
        self._loiter_until_usec: int | None = None
        self._idle_since_usec: int | None = None
        self._touchdown_since_usec: int | None = None
        self._rtl_phase = ""
        self._land_point: NE | None = None
        self._dt_s = 0.0
        # Obstacle avoidance (fcc.avoidance), given by the flight computer: the avoider OA_ALGO selects and the
        # obstacle picture.
        self.avoider: AvoiderProtocol | None = None
        self.picture: ObstacleSet | None = None
        self._untrusted_since_usec: int | None = None  # the estimate failsafe (check_estimate)

    # --- inputs from the node ---------------------------------------------------------------------------------
    def say(self, text: str, severity: Severity = Severity.INFO) -> None:
        self.events.append(Event(severity, text))

    def set_mission(self, items: tuple[MissionItem, ...]) -> None:
        """A new accepted plan replaces the old one; a mission being flown restarts at its first item."""
        self.mission = items
        self.sequencer = MissionSequencer(items)
        if self.mode == FlightMode.MISSION:
            self._enter(FlightMode.HOLD, "mission replaced: holding")

    def restart(self) -> None:
        """The plant restarted the simulation (HIL_SENSOR's reset bit): the vehicle is back at its start and time
        begins again, so forget everything placed or timed in the old run; the plans and parameters stay."""
        if self.armed:
            self._disarm("Simulation restarted: disarmed")
        self.mode = FlightMode.STANDBY
        self.frame = None  # the estimator's new origin is adopted with its first fix
        self.home_ned_m = None
        self.sequencer = MissionSequencer(self.mission)
        self.nav = None
        self.gps_ok = self.imu_failed = False
        self._hold_point = self._leg_start = self._leg_origin = self._target_down = self._land_point = None
        self._avoiding = False
        self._loiter_until_usec = self._idle_since_usec = self._touchdown_since_usec = None
        self._untrusted_since_usec = None
        self._takeoff_then_mission = False
        self._rtl_phase = ""
        self._dt_s = 0.0
        if self.avoider is not None:
            self.avoider.reset()

    def prearm_failure(self) -> str | None:
        """Why arming is refused now, or None."""
        if self.nav is None:
            return "no estimate yet"
        if not self.gps_ok:
            return "no GPS fix"
        if self.imu_failed:
            return "IMU data invalid"
        if not self.nav.on_ground:
            return "not landed"
        return None

    def arm(self, converged: bool) -> CommandResult:
        if self.armed:
            return CommandResult.ACCEPTED
        why = self.prearm_failure() or (None if converged else "estimator not converged")
        if why is not None:
            self.say(f"Arming denied: {why}", Severity.CRITICAL)
            return CommandResult.DENIED
        assert self.nav is not None
        self.armed = True
        self.home_ned_m = self.nav.position_ned_m  # home is where the vehicle armed
        self._idle_since_usec = self.nav.time_usec
        self.mode = FlightMode.STANDBY
        self.say("Armed")
        return CommandResult.ACCEPTED

    def disarm(self, force: bool = False) -> CommandResult:
        if not self.armed:
            return CommandResult.ACCEPTED
        if not force and self.nav is not None and not self.nav.on_ground:
            self.say("Disarm denied: in flight (use force)", Severity.WARNING)
            return CommandResult.DENIED
        self._disarm("Disarmed")
        return CommandResult.ACCEPTED

    def takeoff(self, altitude_m: float | None = None) -> CommandResult:
        """NAV_TAKEOFF: climb to ``altitude_m`` above home (NaN or None: TAKEOFF_ALT_M)."""
        if altitude_m is not None and math.isfinite(altitude_m) and not 1.0 <= altitude_m <= 500.0:
            return CommandResult.DENIED
        if not self.armed or self.nav is None or not self.gps_ok:
            self.say("Takeoff denied: not armed", Severity.WARNING)
            return CommandResult.DENIED
        alt = altitude_m if altitude_m is not None and math.isfinite(altitude_m) else self.params.takeoff_alt_m
        self._start_takeoff(alt, then_mission=False)
        return CommandResult.ACCEPTED

    def set_mode(self, mode: FlightMode) -> CommandResult:
        if mode == self.mode:
            return CommandResult.ACCEPTED
        if not self.armed:
            if mode == FlightMode.STANDBY:
                return CommandResult.ACCEPTED
            self.say(f"{mode.name} denied: not armed", Severity.WARNING)
            return CommandResult.DENIED
        if self.nav is None:
            return CommandResult.TEMPORARILY_REJECTED
        if mode == FlightMode.MISSION:
            return self.start_mission()
        if mode == FlightMode.TAKEOFF:
            return self.takeoff(None)
        if mode in (FlightMode.HOLD, FlightMode.RTL) and not self.gps_ok:
            self.say(f"{mode.name} denied: no GPS", Severity.WARNING)
            return CommandResult.DENIED
        if mode == FlightMode.STANDBY:
            return CommandResult.DENIED if not self.nav.on_ground else CommandResult.ACCEPTED
        self._enter(mode, f"Mode {mode.name}")
        return CommandResult.ACCEPTED

    def start_mission(self, first_seq: int | None = None) -> CommandResult:
        if not self.armed or self.nav is None:
            self.say("Mission denied: not armed", Severity.WARNING)
            return CommandResult.DENIED
        if not self.mission:
            self.say("Mission denied: no mission", Severity.WARNING)
            return CommandResult.DENIED
        if first_seq is not None and not self.sequencer.set_current(first_seq):
            return CommandResult.DENIED
        if self.sequencer.finished:
            self.sequencer = MissionSequencer(self.mission)
        if self.nav.on_ground:  # a mission from the ground starts with a climb
            first = self.sequencer.current_nav_item()
            alt = self.params.takeoff_alt_m
            if first is not None and first.kind is MissionCommand.TAKEOFF:
                alt = self._item_height_m(first)
            self._start_takeoff(alt, then_mission=True)
            return CommandResult.ACCEPTED
        self._enter(FlightMode.MISSION, "Mission started")
        return CommandResult.ACCEPTED

    def set_current(self, seq: int) -> CommandResult:
        if not self.sequencer.set_current(seq):
            return CommandResult.DENIED
        self._leg_start = self._leg_origin = None
        self._loiter_until_usec = None
        return CommandResult.ACCEPTED

    def change_speed(self, speed_m_s: float) -> CommandResult:
        if not (math.isfinite(speed_m_s) and 0.0 < speed_m_s <= 20.0):
            return CommandResult.DENIED
        self.speed_m_s = speed_m_s
        return CommandResult.ACCEPTED

    def reposition(self, north_m: float, east_m: float, down_m: float | None) -> CommandResult:
        """DO_REPOSITION: hold at a new point (the current height when down_m is None)."""
        if not self.armed or self.nav is None or self.nav.on_ground or not self.gps_ok:
            return CommandResult.DENIED
        d = self.nav.position_ned_m[2] if down_m is None else down_m
        self.mode = FlightMode.HOLD
        self._hold_point = (north_m, east_m, d, self.nav.yaw_rad)
        self.say("Repositioning")
        return CommandResult.ACCEPTED

    def gcs_lost(self) -> None:
        action = self.params.gcs_failsafe_action
        if not self.armed or self.nav is None or self.nav.on_ground or action == 0:
            return
        if action == 2 and self.mode == FlightMode.MISSION:
            self.say("GCS link lost: continuing the mission", Severity.WARNING)
            return
        if self.mode not in (FlightMode.RTL, FlightMode.LAND):
            self._enter(FlightMode.RTL, "GCS link lost: returning", Severity.CRITICAL)

    def hil_resumed(self) -> None:
        """Sensors came back after a silence: whatever was under way, hold first."""
        if self.armed and self.nav is not None and not self.nav.on_ground and self.mode not in (
            FlightMode.LAND, FlightMode.RTL
        ):  # fmt: skip
            self._enter(FlightMode.HOLD, "HIL link back: holding", Severity.WARNING)

    # --- the estimate failsafe -------------------------------------------------------------------------------
    def check_estimate(self, trusted: bool, now_usec: int) -> None:
        """The estimator stopped trusting its estimate (repeated resets): HOLD at once; LAND if it has not
        recovered after ``estimate_hold_s``. Recovery is announced; a landing under way goes on."""
        airborne = self.armed and self.nav is not None and not self.nav.on_ground
        if trusted:
            if self._untrusted_since_usec is not None:
                self._untrusted_since_usec = None
                self.say("Estimate recovered", Severity.NOTICE)
            return
        if self._untrusted_since_usec is None:
            self._untrusted_since_usec = now_usec
            if airborne and self.mode not in (FlightMode.HOLD, FlightMode.LAND):
                self._enter(FlightMode.HOLD, "Estimate diverged: holding", Severity.CRITICAL)
            return
        waited_s = (now_usec - self._untrusted_since_usec) * 1e-6
        if airborne and self.mode != FlightMode.LAND and waited_s >= self.params.estimate_hold_s:
            self._enter(FlightMode.LAND, "Estimate not recovered: landing", Severity.EMERGENCY)

    # --- the cycle --------------------------------------------------------------------------------------------
    def update(self, nav: NavState, gps_ok: bool, imu_failed: bool) -> ControlSetpoint | None:
        """The setpoint for this cycle, or None when the rotor must be at minimum (disarmed or idle)."""
        self._dt_s = 0.0 if self.nav is None else min(max((nav.time_usec - self.nav.time_usec) * 1e-6, 0.0), 0.1)
        self.nav = nav
        self._failsafes(gps_ok, imu_failed)
        if not self.armed:
            return None
        mode = self.mode
        if mode == FlightMode.STANDBY:
            return self._standby(nav)
        if mode == FlightMode.TAKEOFF:
            return self._takeoff(nav)
        if mode == FlightMode.MISSION:
            return self._mission(nav)
        if mode == FlightMode.HOLD:
            return self._hold(nav)
        if mode == FlightMode.RTL:
            return self._rtl(nav)
        return self._land(nav)

    # --- modes ------------------------------------------------------------------------------------------------
    def _standby(self, nav: NavState) -> ControlSetpoint | None:
        if self._idle_since_usec is None:
            self._idle_since_usec = nav.time_usec
        if (nav.time_usec - self._idle_since_usec) * 1e-6 >= self.params.disarm_after_idle_s:
            self._disarm("Disarmed: idle on the ground")
        return None

    def _start_takeoff(self, altitude_m: float, then_mission: bool) -> None:
        nav = self.nav
        assert nav is not None
        home_d = self.home_ned_m[2] if self.home_ned_m is not None else 0.0
        self._hold_point = (nav.position_ned_m[0], nav.position_ned_m[1], home_d - altitude_m, nav.yaw_rad)
        self._target_down = nav.position_ned_m[2]
        self._takeoff_then_mission = then_mission
        self.mode = FlightMode.TAKEOFF
        self._idle_since_usec = None
        self.say(f"Takeoff to {altitude_m:.1f} m")

    def _takeoff(self, nav: NavState) -> ControlSetpoint:
        assert self._hold_point is not None
        n, e, d_goal, yaw = self._hold_point
        d_sp = self._ramp_down(nav, d_goal, self.params.climb_rate_m_s)
        if abs(nav.position_ned_m[2] - d_goal) < self.params.acceptance_alt_m * 0.5:
            if self._takeoff_then_mission:
                first = self.sequencer.current_nav_item()
                if first is not None and first.kind is MissionCommand.TAKEOFF:
                    self._item_reached()
                self._enter(FlightMode.MISSION, "Mission started")
            else:
                self._enter(FlightMode.HOLD, "Takeoff complete")
                self._hold_point = (n, e, d_goal, yaw)  # hold the take-off height, not where it was reached
        climbing = d_sp > d_goal
        return ControlSetpoint(position_ne_m=(n, e), down_m=d_sp,
                               climb_rate_m_s=self.params.climb_rate_m_s if climbing else None, yaw_rad=yaw)

    def _hold(self, nav: NavState) -> ControlSetpoint:
        if self._hold_point is None:
            self._hold_point = (*nav.position_ned_m, nav.yaw_rad)
        n, e, d, yaw = self._hold_point
        return ControlSetpoint(position_ne_m=(n, e) if self.gps_ok else None,
                               velocity_ne_m_s=None if self.gps_ok else (0.0, 0.0), down_m=d, yaw_rad=yaw)

    def _mission(self, nav: NavState) -> ControlSetpoint:
        item = self.sequencer.current_nav_item()
        if self.sequencer.speed_override_m_s is not None:
            self.speed_m_s = self.sequencer.speed_override_m_s
        if item is None:
            self._enter(FlightMode.HOLD, "Mission complete")
            return self._hold(nav)
        cmd = item.kind
        if cmd is MissionCommand.RETURN_TO_LAUNCH:
            self._item_reached()
            self._enter(FlightMode.RTL, "Mission: return to launch")
            return self._rtl(nav)
        if cmd is MissionCommand.TAKEOFF:  # already airborne: climb to its height where we are
            self._item_reached()
            return self._hold(nav)
        n, e = self._item_ne(item, nav)
        d_goal = self._item_down(item, nav)
        if cmd is MissionCommand.LOITER_UNLIM:
            return self._fly_to(nav, (n, e), d_goal, stop=True)
        if self._leg_start is None:
            self._leg_start = (nav.position_ned_m[0], nav.position_ned_m[1])
        if self._leg_origin is None:
            self._leg_origin = self._leg_start
        stop = self._stops_at(item)
        end_speed = 0.0 if stop else self._corner_speed(item, (n, e), nav)
        sp = self._fly_to(nav, (n, e), d_goal, stop=True, end_speed_m_s=end_speed)
        dist = math.hypot(n - nav.position_ned_m[0], e - nav.position_ned_m[1])
        radius = item.param2 if cmd is MissionCommand.WAYPOINT and item.param2 > 0 else \
            self.params.acceptance_radius_m
        # A waypoint flown through is passed at its finish line as well (ArduPlane's, bounded by NAV_FINISH_RAD_M).
        passed = not stop and passed_finish_line(self._leg_origin, (n, e),
                                                 (nav.position_ned_m[0], nav.position_ned_m[1]),
                                                 self.params.finish_radius_m)  # fmt: skip
        arrived = (dist <= radius or passed) and abs(nav.position_ned_m[2] - d_goal) <= self.params.acceptance_alt_m
        if cmd is MissionCommand.LAND:
            if self._ready_to_land(nav, dist, radius):
                self._item_reached()
                self._land_point = (n, e)
                self._enter(FlightMode.LAND, "Mission: landing")
            return sp
        if not arrived:
            return sp
        hold_s = item.param1 if cmd in (MissionCommand.WAYPOINT, MissionCommand.LOITER_TIME) else 0.0
        if hold_s > 0.0:
            if self._loiter_until_usec is None:
                self._loiter_until_usec = nav.time_usec + int(hold_s * 1e6)
            if nav.time_usec < self._loiter_until_usec:
                return ControlSetpoint(position_ne_m=(n, e), down_m=d_goal, yaw_rad=sp.yaw_rad)
        self._item_reached()
        self._leg_start = self._leg_origin = (n, e)
        return sp

    def _rtl(self, nav: NavState) -> ControlSetpoint:
        home = self.home_ned_m or (0.0, 0.0, 0.0)
        rtl_down = min(home[2] - self.params.rtl_alt_m, nav.position_ned_m[2])  # never descend to return
        if self._rtl_phase == "":
            self._rtl_phase = "climb"
            self._target_down = nav.position_ned_m[2]
            self._hold_point = (*nav.position_ned_m[:2], rtl_down, nav.yaw_rad)
        if self._rtl_phase == "climb":
            assert self._hold_point is not None
            n, e, d_goal, yaw = self._hold_point
            d_sp = self._ramp_down(nav, d_goal, self.params.climb_rate_m_s)
            if nav.position_ned_m[2] - d_goal < self.params.acceptance_alt_m:
                self._rtl_phase = "return"
                self._leg_start = (nav.position_ned_m[0], nav.position_ned_m[1])
            return ControlSetpoint(position_ne_m=(n, e), down_m=d_sp, yaw_rad=yaw)
        if self._rtl_phase == "return":
            assert self._hold_point is not None
            d_goal = self._hold_point[2]
            sp = self._fly_to(nav, (home[0], home[1]), d_goal, stop=True)
            dist = math.hypot(home[0] - nav.position_ned_m[0], home[1] - nav.position_ned_m[1])
            if self._ready_to_land(nav, dist, self.params.acceptance_radius_m):
                self._land_point = (home[0], home[1])
                self._enter(FlightMode.LAND, "RTL: landing at home")
            return sp
        return self._land(nav)

    def _ready_to_land(self, nav: NavState, dist_m: float, radius_m: float) -> bool:
        """Whether a landing point ``dist_m`` away is reached: within the acceptance radius, and slowed there or on
        the point itself (the braking to it is flown to its end, not cut short by the position hold)."""
        p = self.params
        speed = math.hypot(nav.velocity_ned_m_s[0], nav.velocity_ned_m_s[1])
        return dist_m <= radius_m and (speed <= p.land_entry_speed_m_s or dist_m <= p.land_entry_radius_m)

    def _land(self, nav: NavState) -> ControlSetpoint | None:
        if self._land_point is None:
            self._land_point = (nav.position_ned_m[0], nav.position_ned_m[1])
            self._touchdown_since_usec = None
        home_d = self.home_ned_m[2] if self.home_ned_m is not None else 0.0
        height = home_d - nav.position_ned_m[2]
        p = self.params
        rate = p.land_slow_speed_m_s if height < p.land_slow_height_m else p.land_speed_m_s
        # Touchdown: the estimator says landed, or it stopped sinking while asked to descend, near the ground.
        stopped = abs(nav.velocity_ned_m_s[2]) < 0.15 and height < 1.0
        if nav.on_ground or stopped:
            if self._touchdown_since_usec is None:
                self._touchdown_since_usec = nav.time_usec
            if (nav.time_usec - self._touchdown_since_usec) * 1e-6 >= p.touchdown_s:
                self._disarm("Landed: disarmed")
                return None
        else:
            self._touchdown_since_usec = None
        if self.gps_ok:
            return ControlSetpoint(position_ne_m=self._land_point, climb_rate_m_s=-rate, yaw_rad=None)
        return ControlSetpoint(velocity_ne_m_s=(0.0, 0.0), climb_rate_m_s=-rate)

    # --- helpers ----------------------------------------------------------------------------------------------
    def _stops_at(self, item: MissionItem) -> bool:
        """Whether the vehicle comes to rest at ``item``: the last item that moves it, anything but a plain
        waypoint, a waypoint with a hold time. The others are flown through."""
        return item.seq == self._last_nav_seq() or item.kind is not MissionCommand.WAYPOINT or item.param1 > 0

    def _corner_speed(self, item: MissionItem, corner: NE, nav: NavState) -> float:
        """How fast to pass a waypoint the mission turns at: cruise when straight on, 1 m/s at 90 deg or more;
        and never faster than the next leg can brake to a stop when the next item is one (a LAND on the waypoint
        itself: zero, the vehicle stops there instead of overshooting into the landing)."""
        following = [it for it in self.mission[item.seq + 1:] if it.is_nav and it.has_position]
        start = self._leg_start or (nav.position_ned_m[0], nav.position_ned_m[1])
        if not following:
            return 0.0
        nxt = self._item_ne(following[0], nav)
        next_leg_m = math.hypot(nxt[0] - corner[0], nxt[1] - corner[1])
        brake = math.inf
        if self._stops_at(following[0]):
            brake = math.sqrt(2.0 * self.params.guidance.decel_m_s2 * next_leg_m)
        if next_leg_m < 1e-3:
            return 0.0 if brake < math.inf else self.speed_m_s  # no next leg: no turn to slow for
        a = math.atan2(corner[1] - start[1], corner[0] - start[0])
        b = math.atan2(nxt[1] - corner[1], nxt[0] - corner[0])
        turn = abs(math.remainder(b - a, 2.0 * math.pi))
        return min(brake, max(CORNER_MIN_SPEED_M_S, self.speed_m_s * math.cos(min(turn, math.pi / 2))))

    def _fly_to(
        self, nav: NavState, target: NE, d_goal: float, stop: bool, end_speed_m_s: float = 0.0
    ) -> ControlSetpoint:
        start = self._leg_start or (nav.position_ned_m[0], nav.position_ned_m[1])
        g = self.params.guidance
        if g.stop_at_end != stop or g.end_speed_m_s != end_speed_m_s:
            g = replace(g, stop_at_end=stop, end_speed_m_s=end_speed_m_s)
        out = leg_guidance(start, target, (nav.position_ned_m[0], nav.position_ned_m[1]),
                           (nav.velocity_ned_m_s[0], nav.velocity_ned_m_s[1]), nav.yaw_rad, self.speed_m_s,
                           min(self.params.max_side_speed_m_s, self.speed_m_s), g)  # fmt: skip
        d_sp = self._ramp_down(nav, d_goal, self.params.climb_rate_m_s)
        far = out.distance_to_end_m > self.params.acceptance_radius_m
        velocity, yaw = out.velocity_ne_m_s, (out.yaw_rad if far else None)
        if self.avoider is not None and self.picture is not None and len(self.picture):
            avoid = self.avoider.update((nav.position_ned_m[0], nav.position_ned_m[1]),
                                        (nav.velocity_ned_m_s[0], nav.velocity_ned_m_s[1]), velocity, self.picture,
                                        nav.time_usec, max_speed_m_s=self.speed_m_s, goal_ne_m=target)  # fmt: skip
            if avoid.active:
                velocity = avoid.velocity_ne_m_s
                if math.hypot(*velocity) > 0.5 and _within_quarter(velocity, out.velocity_ne_m_s):
                    yaw = math.atan2(velocity[1], velocity[0])  # the nose along the avoiding course
                # else the nose stays on the leg: a helicopter that brakes, backs off or sidesteps does not turn
                # round to face the way it gives way, and back again (a full turn of heading per encounter)
            avoiding = avoid.active
        else:
            avoiding = False
        if self._avoiding and not avoiding and self.params.restart_leg_after_avoid:
            # The avoidance is over: the leg goes on from here, straight for its end, not back onto the line it
            # left (the return swung across the line and back; ArduPilot re-originates its leg the same way).
            self._leg_start = (nav.position_ned_m[0], nav.position_ned_m[1])
        self._avoiding = avoiding
        return ControlSetpoint(velocity_ne_m_s=velocity, down_m=d_sp, yaw_rad=yaw)

    def _ramp_down(self, nav: NavState, d_goal: float, rate_m_s: float) -> float:
        """A height target that moves toward the goal at ``rate_m_s`` (a smooth climb, not a step)."""
        if self._target_down is None:
            self._target_down = nav.position_ned_m[2]
        step = rate_m_s * self._dt_s
        cur = self._target_down
        cur = max(cur - step, d_goal) if d_goal < cur else min(cur + step, d_goal)
        self._target_down = cur
        return cur

    def _last_nav_seq(self) -> int:
        """The last item that moves the vehicle: it is flown to a stop, the others are flown through."""
        return max((it.seq for it in self.mission if it.is_nav), default=-1)

    def _item_ne(self, item: MissionItem, nav: NavState) -> NE:
        if not item.has_position or self.frame is None:
            return nav.position_ned_m[0], nav.position_ned_m[1]
        n, e, _ = self.frame.to_ned(GeoPoint(item.lat_deg, item.lon_deg, self.frame.home.alt_msl_m))
        return n, e

    def _item_height_m(self, item: MissionItem) -> float:
        """The item's altitude as height above home."""
        if item.z_above_home or self.frame is None:
            return item.z
        home_d = self.home_ned_m[2] if self.home_ned_m is not None else 0.0
        return item.z - (self.frame.home.alt_msl_m - home_d)

    def _item_down(self, item: MissionItem, nav: NavState) -> float:
        if item.kind is MissionCommand.LAND:
            return nav.position_ned_m[2]  # fly there at the present height, then descend
        home_d = self.home_ned_m[2] if self.home_ned_m is not None else 0.0
        return home_d - self._item_height_m(item)

    def _item_reached(self) -> None:
        seq = self.sequencer.current_seq
        self.sequencer.complete_current()
        self.reached.append(seq)
        self._loiter_until_usec = None

    def _enter(self, mode: FlightMode, text: str, severity: Severity = Severity.INFO) -> None:
        self.mode = mode
        if self.avoider is not None:
            self.avoider.reset()
        self._hold_point = None
        self._target_down = None
        self._rtl_phase = ""
        self._touchdown_since_usec = None
        if mode != FlightMode.LAND:
            self._land_point = None
        if mode == FlightMode.MISSION:
            self._leg_start = self._leg_origin = None
        self.say(text, severity)

    def _disarm(self, text: str) -> None:
        self.armed = False
        self.mode = FlightMode.STANDBY
        self._idle_since_usec = None
        self.say(text)

    def _failsafes(self, gps_ok: bool, imu_failed: bool) -> None:
        airborne = self.armed and self.nav is not None and not self.nav.on_ground
        if self.gps_ok and not gps_ok and airborne and self.mode != FlightMode.LAND:
            self._enter(FlightMode.LAND, "GPS lost: landing", Severity.CRITICAL)
        if imu_failed and not self.imu_failed and airborne and self.mode != FlightMode.LAND:
            self._enter(FlightMode.LAND, "IMU data invalid: landing", Severity.EMERGENCY)
        self.gps_ok = gps_ok
        self.imu_failed = imu_failed


def _within_quarter(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether the velocities a and b (NE) point less than 90 deg apart (b zero: any a)."""
    return a[0] * b[0] + a[1] * b[1] > 0.0 or b == (0.0, 0.0)
