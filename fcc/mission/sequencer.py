"""Walking a mission plan: which navigation item is current, with DO_ items applied as they are passed.

The sequencer knows nothing of positions or time: the flight mode logic tells it when the current navigation
item is complete (``complete_current``), and it moves on, executing DO_CHANGE_SPEED and DO_JUMP items on the way
(DO_JUMP with its repeat count: -1 repeats forever, as the spec says).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fcc.mission.items import MissionCommand, MissionItem

MAX_DO_ITEMS_PER_STEP = 1000  # a plan of DO_JUMPs only must not spin forever


@dataclass
class MissionSequencer:
    items: tuple[MissionItem, ...]
    current_seq: int = 0
    speed_override_m_s: float | None = None
    reached: list[int] = field(default_factory=list)  # seq of every item reached, in order (MISSION_ITEM_REACHED)
    _jumps_done: dict[int, int] = field(default_factory=dict)

    @property
    def finished(self) -> bool:
        return self.current_seq >= len(self.items)

    def set_current(self, seq: int) -> bool:
        """DO_SET_MISSION_CURRENT / MISSION_SET_CURRENT: False when seq is outside the plan."""
        if not 0 <= seq < len(self.items):
            return False
        self.current_seq = seq
        self._jumps_done.clear()  # the spec: jump counters restart with a new current item
        return True

    def current_nav_item(self) -> MissionItem | None:
        """The navigation item to fly now (DO_ items before it are executed); None when the plan is finished."""
        for _ in range(MAX_DO_ITEMS_PER_STEP):
            if self.finished:
                return None
            item = self.items[self.current_seq]
            if item.is_nav:
                return item
            self._execute_do(item)
        self.current_seq = len(self.items)  # a loop of DO items only: stop instead of spinning
        return None

    def complete_current(self) -> None:
        if not self.finished:
            self.reached.append(self.current_seq)
            self.current_seq += 1

    def _execute_do(self, item: MissionItem) -> None:
        if item.kind is MissionCommand.DO_CHANGE_SPEED:
            if item.param2 > 0:
                self.speed_override_m_s = item.param2
            elif item.param2 == -1:
                self.speed_override_m_s = None  # back to the default speed
            self.current_seq += 1
        elif item.kind is MissionCommand.DO_JUMP:
            repeat = int(item.param2)
            done = self._jumps_done.get(item.seq, 0)
            if repeat < 0 or done < repeat:
                self._jumps_done[item.seq] = done + 1
                self.current_seq = int(item.param1)
            else:
                self.current_seq += 1
        else:
            self.current_seq += 1  # validated plans hold nothing else
