"""Real-time scheduling of a bench process (``--realtime-priority PRIO``, docs/scale.md "Fifth round").

A real HIL bench runs its simulator and its flight computers under a real-time policy, so that a process woken by
its serial line runs at once instead of waiting behind whatever else the machine does. Here that is SCHED_FIFO at
a given priority for every thread of the process, set when its hot loop starts (the plant's steps, the FCC's
cycles), not at process start: start-up (imports, loading the compiled kernels) costs a CPU second or more per
process and, at FIFO, sixteen processes starting at once would take both cores from everything else.

Both loops block between steps (select, sleep), so a FIFO process does not starve the machine while it keeps up.
A plant that cannot keep up never sleeps; Linux's real-time throttling (``kernel.sched_rt_runtime_us``, 95 % by
default) still leaves the rest a share. Without permission (not root, no CAP_SYS_NICE, RLIMIT_RTPRIO too low) the
process warns in one line and runs on at normal priority; what it obtained is reported (None: normal priority).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

MIN_REALTIME_PRIORITY = 1
MAX_REALTIME_PRIORITY = 99
SUGGESTED_REALTIME_PRIORITY = 10  # the docs' value: above the kernel's defaults for user tasks, far below its own


@dataclass(frozen=True, slots=True)
class SchedOutcome:
    """What ``apply_realtime_priority`` obtained: the FIFO priority, or None (normal priority) and why."""

    priority: int | None
    warning: str | None = None


def realtime_priority_problem(priority: int) -> str | None:
    """Why ``priority`` cannot be a SCHED_FIFO priority, or None when it can."""
    if not MIN_REALTIME_PRIORITY <= priority <= MAX_REALTIME_PRIORITY:
        return f"{priority} is outside {MIN_REALTIME_PRIORITY}..{MAX_REALTIME_PRIORITY} (SCHED_FIFO priorities)"
    return None


def realtime_flag_problem(priority: int, realtime: bool) -> str | None:
    """Why a bench process (ruav-sim, ruav-plant) cannot take ``--realtime-priority priority``: out of range, or
    a lockstep run (``realtime`` False), which keeps no deadlines to be early for; None when it can."""
    return realtime_priority_problem(priority) if realtime else "needs --realtime"


def parse_realtime_priority(text: str) -> int:
    """The flag's value as a checked priority; ValueError with a one-line reason."""
    try:
        priority = int(text)
    except ValueError:
        raise ValueError(f"{text!r} is not an integer") from None
    if (problem := realtime_priority_problem(priority)) is not None:
        raise ValueError(problem)
    return priority


def _thread_ids() -> list[int]:
    """Every thread of this process (sched_setscheduler acts on one thread; 0 is the calling one)."""
    try:
        return sorted(int(tid) for tid in os.listdir("/proc/self/task"))
    except OSError:
        return [0]


def apply_realtime_priority(priority: int, flag: str = "--realtime-priority") -> SchedOutcome:
    """Put every thread of this process under SCHED_FIFO at ``priority`` (threads started later inherit it).

    On a refusal (EPERM and the like) nothing is changed and the outcome carries a one-line warning naming the
    flag and the cause; the caller prints it and runs on."""
    if (problem := realtime_priority_problem(priority)) is not None:
        raise ValueError(problem)
    param = os.sched_param(priority)
    done = []
    for tid in _thread_ids():
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            done.append(tid)
        except ProcessLookupError:
            continue  # a thread that ended meanwhile
        except OSError as exc:
            if done:  # some threads got it: back to normal, so that the outcome says what is true
                reset_to_normal()
            cause = exc.strerror or str(exc)
            if isinstance(exc, PermissionError):
                cause += " (needs root or CAP_SYS_NICE, or RLIMIT_RTPRIO >= the priority)"
            return SchedOutcome(None, f"warning: {flag} {priority}: {cause}; running at normal priority")
    return SchedOutcome(priority)


def reset_to_normal() -> None:
    """Every thread of this process back to SCHED_OTHER (best effort)."""
    for tid in _thread_ids():
        try:
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            continue


def obtained_priority(pid: int) -> int | None:
    """The SCHED_FIFO/SCHED_RR priority process ``pid`` (its main thread) runs at, or None (normal priority, or the
    process is gone)."""
    try:
        if os.sched_getscheduler(pid) not in (os.SCHED_FIFO, os.SCHED_RR):
            return None
        return os.sched_getparam(pid).sched_priority
    except OSError:
        return None
