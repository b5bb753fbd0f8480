"""The command protocol (devguide ``services/command.md``): COMMAND_LONG / COMMAND_INT and their COMMAND_ACK.

A command unanswered for ``timeout_s`` is sent again, ``retries`` times; a COMMAND_LONG retry carries
``confirmation`` one higher each time, which tells the vehicle it is a retransmission (ruav-fcc answers a repeat
of a command it has executed with the same result and does not execute it twice). MAV_RESULT_IN_PROGRESS is not
the end: the wait goes on (up to ``in_progress_timeout_s``) for the final ACK.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from gcs.errors import CommandTimeoutError, enum_name
from gcs.items import Target
from gcs.link import Link

M = mavlink
COMMAND_TIMEOUT_S = 1.5
COMMAND_RETRIES = 5
IN_PROGRESS_TIMEOUT_S = 30.0


@dataclass(frozen=True, slots=True)
class CommandAck:
    command: int
    result: int
    progress: int = 0
    result_param2: int = 0
    attempts: int = 1  # how many times the command went out before this answer

    @property
    def accepted(self) -> bool:
        return self.result == M.MAV_RESULT_ACCEPTED

    @property
    def result_name(self) -> str:
        return enum_name("MAV_RESULT", self.result)


def _params7(params: Sequence[float]) -> list[float]:
    p = [float(v) for v in params]
    if len(p) > 7:
        raise ValueError(f"a command has at most 7 parameters (got {len(p)})")
    return p + [0.0] * (7 - len(p))


def _wait_ack(link: Link, target: Target, command: int, send, timeout_s: float, retries: int,
              in_progress_timeout_s: float) -> CommandAck:  # fmt: skip
    me_sys, me_comp = link.source_system, link.source_component

    def match(m: mavlink.MAVLink_message) -> bool:
        return (m.get_type() == "COMMAND_ACK" and m.command == command and m.get_srcSystem() == target.sysid
                and getattr(m, "target_system", 0) in (0, me_sys)
                and getattr(m, "target_component", 0) in (0, me_comp))  # fmt: skip

    with link.subscribe(match) as sub:
        for attempt in range(retries + 1):
            send(attempt)
            deadline = time.monotonic() + timeout_s
            while True:
                m = sub.get(deadline - time.monotonic())
                if m is None:
                    break
                ack = CommandAck(command, m.result, m.progress, m.result_param2, attempt + 1)
                if m.result != M.MAV_RESULT_IN_PROGRESS:
                    return ack
                deadline = time.monotonic() + in_progress_timeout_s  # under way: wait for the final answer
        raise CommandTimeoutError(command, retries, target.sysid)


def command_long(link: Link, target: Target, command: int, params: Sequence[float] = (), *,
                 timeout_s: float = COMMAND_TIMEOUT_S, retries: int = COMMAND_RETRIES,
                 in_progress_timeout_s: float = IN_PROGRESS_TIMEOUT_S) -> CommandAck:  # fmt: skip
    p = _params7(params)

    def send(attempt: int) -> None:
        link.send(M.MAVLink_command_long_message(target.sysid, target.compid, command, min(attempt, 255), *p))

    return _wait_ack(link, target, command, send, timeout_s, retries, in_progress_timeout_s)


def command_int(link: Link, target: Target, command: int, params: Sequence[float] = (), *,
                frame: int = M.MAV_FRAME_GLOBAL_INT, lat_deg: float = math.nan, lon_deg: float = math.nan,
                z: float = math.nan, timeout_s: float = COMMAND_TIMEOUT_S, retries: int = COMMAND_RETRIES,
                in_progress_timeout_s: float = IN_PROGRESS_TIMEOUT_S) -> CommandAck:  # fmt: skip
    """COMMAND_INT: params 1-4, then a position (degrees; NaN: not given, sent as INT32_MAX as the spec says)."""
    p = _params7(params)[:4]
    x = 2**31 - 1 if math.isnan(lat_deg) else round(lat_deg * 1e7)
    y = 2**31 - 1 if math.isnan(lon_deg) else round(lon_deg * 1e7)

    def send(_attempt: int) -> None:
        link.send(M.MAVLink_command_int_message(target.sysid, target.compid, frame, command, 0, 0, *p, x, y, z))

    return _wait_ack(link, target, command, send, timeout_s, retries, in_progress_timeout_s)
