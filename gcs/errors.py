"""The library's errors: each says in one line what failed, and carries the protocol's own code where there is one."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink


def enum_name(enum: str, value: int) -> str:
    """The MAVLink name of an enum value ('MAV_MISSION_DENIED'), or the number when the dialect does not know it."""
    entry = mavlink.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum}({value})"


def mission_type_name(mission_type: int) -> str:
    return {mavlink.MAV_MISSION_TYPE_MISSION: "mission", mavlink.MAV_MISSION_TYPE_FENCE: "fence",
            mavlink.MAV_MISSION_TYPE_RALLY: "rally", mavlink.MAV_MISSION_TYPE_ALL: "all plans"}.get(
        mission_type, f"mission type {mission_type}")  # fmt: skip


class GcsError(Exception):
    """Base of everything the library raises on purpose."""


class LinkError(GcsError):
    """A connection URL that cannot be opened."""


class NoVehicleError(GcsError):
    """No HEARTBEAT from the vehicle (or vehicles) asked for within the time allowed."""


class MissionError(GcsError):
    """A mission-protocol operation the vehicle refused: ``result`` is its MAV_MISSION_RESULT."""

    operation = "mission operation"

    def __init__(self, result: int, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION, seq: int | None = None,
                 sysid: int | None = None) -> None:  # fmt: skip
        self.result = result
        self.mission_type = mission_type
        self.seq = seq
        self.sysid = sysid
        at = f" at item {seq}" if seq is not None else ""
        who = f" by vehicle {sysid}" if sysid is not None else ""
        super().__init__(f"{mission_type_name(mission_type)} {self.operation} rejected{who}{at}: {self.result_name}")

    @property
    def result_name(self) -> str:
        return enum_name("MAV_MISSION_RESULT", self.result)


class MissionUploadError(MissionError):
    operation = "upload"


class MissionDownloadError(MissionError):
    operation = "download"


class MissionClearError(MissionError):
    operation = "clear"


class MissionTimeoutError(GcsError):
    """The vehicle stopped answering a mission transfer: every retry of one step went unanswered."""

    def __init__(self, operation: str, mission_type: int, step: str, retries: int, sysid: int) -> None:
        self.operation = operation
        self.mission_type = mission_type
        self.step = step
        self.retries = retries
        self.sysid = sysid
        super().__init__(f"{mission_type_name(mission_type)} {operation} with vehicle {sysid} timed out: no answer to "
                         f"{step} after {retries} retries")  # fmt: skip


class CommandError(GcsError):
    """A command the vehicle acknowledged with something else than MAV_RESULT_ACCEPTED."""

    def __init__(self, command: int, result: int, sysid: int | None = None) -> None:
        self.command = command
        self.result = result
        self.sysid = sysid
        who = f" by vehicle {sysid}" if sysid is not None else ""
        super().__init__(f"{self.command_name} refused{who}: {self.result_name}")

    @property
    def command_name(self) -> str:
        return enum_name("MAV_CMD", self.command)

    @property
    def result_name(self) -> str:
        return enum_name("MAV_RESULT", self.result)


class CommandTimeoutError(GcsError):
    """No COMMAND_ACK for a command after all its retries."""

    def __init__(self, command: int, retries: int, sysid: int) -> None:
        self.command = command
        self.retries = retries
        self.sysid = sysid
        super().__init__(f"{enum_name('MAV_CMD', command)}: no acknowledgement from vehicle {sysid} after "
                         f"{retries} retries")  # fmt: skip


class WaitTimeoutError(GcsError):
    """A state the caller waited for did not come in time."""


class PlanFileError(GcsError):
    """A plan file that cannot be read or written; the message names the file (and the line or item)."""
