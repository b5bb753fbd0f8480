"""One vehicle on a link: its telemetry, its plans (mission protocol) and commands, by standard MAVLink only."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence

from pymavlink.dialects.v20 import common as mavlink

from gcs import commands, mission
from gcs.commands import CommandAck
from gcs.errors import CommandError, NoVehicleError, WaitTimeoutError
from gcs.files import Plan
from gcs.items import MissionItem, MissionType, Target
from gcs.link import Link, Subscription
from gcs.mission import DEFAULT_TIMEOUTS, Progress, Timeouts
from gcs.telemetry import VehicleState

M = mavlink
FORCE_DISARM_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2: disarm even in flight


def wait_vehicles(link: Link, sysids: Iterable[int], timeout_s: float = 10.0) -> dict[int, Vehicle]:
    """The vehicles with these system ids, once each has sent a HEARTBEAT (NoVehicleError after timeout_s)."""
    wanted = sorted(set(sysids))
    deadline = time.monotonic() + timeout_s
    with link.telemetry.changed:
        while True:
            have = set(link.telemetry.sysids())
            if all(s in have for s in wanted):
                break
            left = deadline - time.monotonic()
            if left <= 0:
                missing = ", ".join(str(s) for s in wanted if s not in have)
                raise NoVehicleError(f"no heartbeat from vehicle {missing} on {link.url} within {timeout_s:g} s")
            link.telemetry.changed.wait(left)
    return {s: Vehicle(link, s) for s in wanted}


def wait_vehicle(link: Link, sysid: int | None = None, timeout_s: float = 10.0) -> Vehicle:
    """The vehicle ``sysid`` on ``link``, or the only vehicle heard when ``sysid`` is None."""
    if sysid is not None:
        return wait_vehicles(link, [sysid], timeout_s)[sysid]
    deadline = time.monotonic() + timeout_s
    with link.telemetry.changed:
        while not link.telemetry.sysids():
            left = deadline - time.monotonic()
            if left <= 0:
                raise NoVehicleError(f"no vehicle heard on {link.url} within {timeout_s:g} s")
            link.telemetry.changed.wait(left)
    heard = link.telemetry.sysids()
    if len(heard) > 1:
        raise NoVehicleError(f"several vehicles on {link.url} ({', '.join(map(str, heard))}): choose one")
    return Vehicle(link, heard[0])


class Vehicle:
    def __init__(self, link: Link, sysid: int, compid: int | None = None,
                 timeouts: Timeouts = DEFAULT_TIMEOUTS) -> None:  # fmt: skip
        self.link = link
        self.sysid = sysid
        self.timeouts = timeouts
        if compid is None:
            state = link.telemetry.snapshot(sysid)
            compid = state.compid if state is not None else M.MAV_COMP_ID_AUTOPILOT1
        self.compid = compid

    @property
    def target(self) -> Target:
        return Target(self.sysid, self.compid)

    def __repr__(self) -> str:
        return f"Vehicle(sysid={self.sysid}, compid={self.compid}, link={self.link.url!r})"

    # --- telemetry --------------------------------------------------------------------------------------------
    @property
    def state(self) -> VehicleState:
        s = self.link.telemetry.snapshot(self.sysid)
        if s is None:
            raise NoVehicleError(f"vehicle {self.sysid} has not been heard on {self.link.url}")
        return s

    def wait(self, predicate: Callable[[VehicleState], bool], timeout_s: float, what: str = "the state asked for",
             ) -> VehicleState:  # fmt: skip
        """The first state for which ``predicate`` holds (WaitTimeoutError after ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        cond = self.link.telemetry.changed
        while True:
            s = self.link.telemetry.snapshot(self.sysid)
            if s is not None and predicate(s):
                return s
            left = deadline - time.monotonic()
            if left <= 0:
                raise WaitTimeoutError(f"vehicle {self.sysid}: {what} did not come within {timeout_s:g} s")
            with cond:
                cond.wait(min(left, 0.5))

    def latest(self, kind: str) -> mavlink.MAVLink_message | None:
        """The vehicle's last message of this type (``"HEARTBEAT"``, ``"GLOBAL_POSITION_INT"``, ...), or None."""
        return self.link.telemetry.latest(self.sysid, kind)

    def messages(self, types: Iterable[str]) -> Subscription:
        """A subscription to this vehicle's messages of these types (use as a context manager)."""
        return self.link.subscribe_types(types, self.sysid)

    # --- plans ------------------------------------------------------------------------------------------------
    def upload(self, items: Sequence[MissionItem], mission_type: int = MissionType.MISSION,
               progress: Progress | None = None) -> None:  # fmt: skip
        mission.upload(self.link, self.target, mission_type, items, self.timeouts, progress)

    def download(self, mission_type: int = MissionType.MISSION,
                 progress: Progress | None = None) -> tuple[MissionItem, ...]:  # fmt: skip
        return mission.download(self.link, self.target, mission_type, self.timeouts, progress)

    def clear(self, mission_type: int = MissionType.ALL) -> None:
        mission.clear(self.link, self.target, mission_type, self.timeouts)

    def upload_mission(self, items: Sequence[MissionItem], progress: Progress | None = None) -> None:
        self.upload(items, MissionType.MISSION, progress)

    def upload_fence(self, items: Sequence[MissionItem]) -> None:
        self.upload(items, MissionType.FENCE)

    def upload_rally(self, items: Sequence[MissionItem]) -> None:
        self.upload(items, MissionType.RALLY)

    def upload_plan(self, plan: Plan, progress: Progress | None = None) -> None:
        """The mission, and the fence and rally points where the plan has them (None: left as they are)."""
        self.upload(plan.mission, MissionType.MISSION, progress)
        if plan.fence is not None:
            self.upload(plan.fence, MissionType.FENCE)
        if plan.rally is not None:
            self.upload(plan.rally, MissionType.RALLY)

    def download_plan(self) -> Plan:
        return Plan(self.download(MissionType.MISSION), self.download(MissionType.FENCE),
                    self.download(MissionType.RALLY))  # fmt: skip

    # --- commands ---------------------------------------------------------------------------------------------
    def command_long(self, command: int, *params: float, timeout_s: float = commands.COMMAND_TIMEOUT_S,
                     retries: int = commands.COMMAND_RETRIES) -> CommandAck:  # fmt: skip
        """Send a COMMAND_LONG and return its acknowledgement, whatever the result."""
        return commands.command_long(self.link, self.target, command, params, timeout_s=timeout_s, retries=retries)

    def command(self, command: int, *params: float, timeout_s: float = commands.COMMAND_TIMEOUT_S,
                retries: int = commands.COMMAND_RETRIES) -> CommandAck:  # fmt: skip
        """A COMMAND_LONG that must be accepted (CommandError otherwise)."""
        ack = self.command_long(command, *params, timeout_s=timeout_s, retries=retries)
        if not ack.accepted:
            raise CommandError(command, ack.result, self.sysid)
        return ack

    def command_int(self, command: int, *params: float, frame: int = M.MAV_FRAME_GLOBAL_INT, lat_deg: float = math.nan,
                    lon_deg: float = math.nan, z: float = math.nan) -> CommandAck:  # fmt: skip
        return commands.command_int(self.link, self.target, command, params, frame=frame, lat_deg=lat_deg,
                                    lon_deg=lon_deg, z=z)  # fmt: skip

    def arm(self) -> CommandAck:
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def disarm(self, force: bool = False) -> CommandAck:
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM_MAGIC if force else 0)

    def takeoff(self, altitude_m: float) -> CommandAck:
        """MAV_CMD_NAV_TAKEOFF, param7 = ``altitude_m`` (ruav-fcc and ArduPilot: above home; PX4: AMSL)."""
        return self.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, altitude_m)

    def land(self) -> CommandAck:
        return self.command(M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)

    def return_to_launch(self) -> CommandAck:
        return self.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    def start_mission(self, first_seq: int = 0, last_seq: int = 0) -> CommandAck:
        return self.command(M.MAV_CMD_MISSION_START, first_seq, last_seq)

    def set_mode(self, custom_mode: int) -> CommandAck:
        return self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)

    def set_current_item(self, seq: int) -> CommandAck:
        return self.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, seq)

    def change_speed(self, speed_m_s: float, ground: bool = True) -> CommandAck:
        return self.command(M.MAV_CMD_DO_CHANGE_SPEED, 1 if ground else 0, speed_m_s, -1)

    def request_message(self, msg_id: int) -> CommandAck:
        return self.command(M.MAV_CMD_REQUEST_MESSAGE, msg_id)

    def set_message_interval(self, msg_id: int, interval_s: float | None) -> CommandAck:
        """Stream ``msg_id`` every ``interval_s`` seconds (None: the vehicle's default, 0 or less: stop)."""
        us = 0 if interval_s is None else (-1 if interval_s <= 0 else interval_s * 1e6)
        return self.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, us)
