"""Lockstep on both sides of the HIL link (docs/hil-link.md, "Clock and lockstep").

Plant side, ``LockstepServer``: send the sensors of step k to every FCC, then wait, bounded, until each has
answered with a HIL_ACTUATOR_CONTROLS stamped with step k's time; report the ones that were late. An FCC that has
never answered is freewheeling (sent to, not waited for): it may open its end late. One that misses
``max_consecutive_late`` steps in a row is dropped back to freewheeling, so a dead FCC costs the world one bounded
wait per step only that many times, not forever.

FCC side, ``HilClock``: the clock is the last HIL_SENSOR.time_usec; a sample that does not advance it is refused.
"""

from __future__ import annotations

import select
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.contract import ActuatorCommand, HilValue
from hil_bridge.endpoint import MavEndpoint
from hil_bridge.serial_line import LinkClosed


@dataclass(frozen=True, slots=True)
class StepReport:
    """What one lockstep step brought back, keyed by vehicle id."""

    time_usec: int
    answers: Mapping[int, ActuatorCommand]
    late: tuple[int, ...]  # waited for, did not answer within the bound
    messages: Mapping[int, Sequence[HilValue | mavlink.MAVLink_message]]  # everything else received (HEARTBEAT..)
    closed: tuple[int, ...] = ()  # links that hung up during this step


@dataclass
class VehicleLinkState:
    connected: bool = False  # has answered; waited for in lockstep
    consecutive_late: int = 0
    late_steps: int = 0
    stale_answers: int = 0  # answers for an earlier step, arriving after the wait for it ended
    late_answers: int = 0  # answers that came after the step following theirs was due (too late to be used)
    closed: bool = False
    last_answer: ActuatorCommand | None = None


@dataclass
class LockstepServer:
    endpoints: Mapping[int, MavEndpoint]
    answer_timeout_s: float = 0.5
    max_consecutive_late: int = 10
    step_usec: int = 0  # the step period: an answer older than one period before the step being sent is late
    vehicles: dict[int, VehicleLinkState] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for vid in self.endpoints:
            self.vehicles.setdefault(vid, VehicleLinkState())

    @property
    def connected(self) -> tuple[int, ...]:
        return tuple(v for v, s in self.vehicles.items() if s.connected and not s.closed)

    def step(self, time_usec: int, outgoing: Mapping[int, Sequence[HilValue]], *, wait: bool = True) -> StepReport:
        """Send each vehicle its values for the step at ``time_usec``; collect the answers to it.

        With ``wait`` False (freewheeling, real-time pacing) nothing is waited for; whatever has arrived is
        collected.
        """
        closed: list[int] = []
        for vid, values in outgoing.items():
            state = self.vehicles[vid]
            if state.closed:
                continue
            try:
                self.endpoints[vid].send_values(values)
            except LinkClosed:
                state.closed = True
                closed.append(vid)

        answers: dict[int, ActuatorCommand] = {}
        messages: dict[int, list[HilValue | mavlink.MAVLink_message]] = {vid: [] for vid in self.endpoints}
        awaited = {v for v in self.connected if v in outgoing} if wait else set()
        deadline = time.monotonic() + self.answer_timeout_s
        self._collect(time_usec, answers, messages, closed, self._readable(list(self.endpoints), 0.0))
        while awaited - answers.keys() - set(closed):
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                break
            pending = [v for v in sorted(awaited) if v not in answers and v not in closed]
            self._collect(time_usec, answers, messages, closed, self._readable(pending, remaining))

        late = tuple(sorted(v for v in awaited if v not in answers and v not in closed))
        for vid in late:
            state = self.vehicles[vid]
            state.late_steps += 1
            state.consecutive_late += 1
            if state.consecutive_late >= self.max_consecutive_late:
                state.connected = False  # back to freewheeling until it answers again
        for vid in answers:
            self.vehicles[vid].consecutive_late = 0
        return StepReport(time_usec, answers, late, messages, tuple(closed))

    def _readable(self, vids: Sequence[int], timeout_s: float) -> list[int]:
        """The vehicles whose lines hold bytes (or a hang-up), waiting up to ``timeout_s`` for the first."""
        fds = {self.endpoints[v].fileno(): v for v in vids if not self.vehicles[v].closed}
        try:
            ready, _, _ = select.select(list(fds), [], [], timeout_s)
        except (OSError, ValueError):
            ready = list(fds)  # a closed fd: let the read report it
        return [fds[fd] for fd in ready]

    def _collect(
        self,
        time_usec: int,
        answers: dict[int, ActuatorCommand],
        messages: dict[int, list[HilValue | mavlink.MAVLink_message]],
        closed: list[int],
        vids: Sequence[int],
    ) -> None:
        for vid in vids:
            state = self.vehicles[vid]
            if state.closed:
                continue
            try:
                received = self.endpoints[vid].poll_values()
            except LinkClosed:
                state.closed = True
                closed.append(vid)
                continue
            for cmd in received:
                if not isinstance(cmd, ActuatorCommand):
                    messages[vid].append(cmd)
                    continue
                state.last_answer = cmd
                if cmd.time_usec == time_usec:
                    answers[vid] = cmd
                    state.connected = True
                else:
                    state.stale_answers += 1
                    if cmd.time_usec < time_usec - self.step_usec:
                        state.late_answers += 1
                    if not state.connected and cmd.time_usec < time_usec:
                        state.connected = True  # it is alive and answering: wait for it from the next step on


class HilClock:
    """The FCC's clock: simulated time from HIL_SENSOR.time_usec, never the wall clock."""

    def __init__(self) -> None:
        self.time_usec: int | None = None
        self.rejected = 0  # samples that did not advance time
        self.resets = 0
        self.skipped = 0  # samples missing between two that came: steps of more than one period
        self.period_usec: int | None = None  # the plant's step, as the smallest advance seen

    def update(self, time_usec: int, *, reset: bool = False) -> bool:
        """Adopt a sample's time; False (and counted) when it would not move the clock forward."""
        if reset or self.time_usec is None:
            if reset:
                self.resets += 1
            self.time_usec = time_usec
            return True
        if time_usec <= self.time_usec:
            self.rejected += 1
            return False
        step = time_usec - self.time_usec
        if self.period_usec is None or step < self.period_usec:
            self.period_usec = step
        elif step * 2 > 3 * self.period_usec:
            self.skipped += round(step / self.period_usec) - 1
        self.time_usec = time_usec
        return True

    @property
    def now_s(self) -> float:
        return 0.0 if self.time_usec is None else self.time_usec * 1e-6
