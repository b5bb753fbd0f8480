"""hil_bridge.realtime_sched: the priority checked, applied to every thread, refused without permission.

Each application runs in a child process (never in pytest's own), which exits at once: no test leaves a SCHED_FIFO
process behind."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from hil_bridge.realtime_sched import (
    MAX_REALTIME_PRIORITY,
    MIN_REALTIME_PRIORITY,
    obtained_priority,
    parse_realtime_priority,
    realtime_priority_problem,
)

# A child that starts a thread, applies the priority, and prints what it obtained and what the kernel says of
# both threads. DROP (as root): no RLIMIT_RTPRIO and uid nobody, so no CAP_SYS_NICE either.
CHILD = """
import json, os, resource, sys, threading
from hil_bridge.realtime_sched import apply_realtime_priority, obtained_priority
if sys.argv[2] == "drop":
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    if os.geteuid() == 0:
        os.setgid(65534)
        os.setuid(65534)
started, stop = threading.Event(), threading.Event()
def idle():
    started.set()
    stop.wait()
t = threading.Thread(target=idle)
t.start()
started.wait()
outcome = apply_realtime_priority(int(sys.argv[1]))
print(json.dumps({"priority": outcome.priority, "warning": outcome.warning,
                  "main": obtained_priority(os.getpid()), "thread": obtained_priority(t.native_id)}))
stop.set()
"""


def run_child(priority: int, drop: bool) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(priority), "drop" if drop else "keep"],
                         capture_output=True, text=True, timeout=60, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_range_of_priorities() -> None:
    for ok in (MIN_REALTIME_PRIORITY, 10, MAX_REALTIME_PRIORITY):
        assert realtime_priority_problem(ok) is None
        assert parse_realtime_priority(str(ok)) == ok
    for bad in (0, -1, MAX_REALTIME_PRIORITY + 1):
        assert realtime_priority_problem(bad) == f"{bad} is outside 1..99 (SCHED_FIFO priorities)"
    for text in ("ten", "1.5", "", "100"):
        with pytest.raises(ValueError):
            parse_realtime_priority(text)


def test_this_process_runs_at_normal_priority() -> None:
    assert obtained_priority(os.getpid()) is None


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root (or CAP_SYS_NICE) to be granted")
def test_every_thread_gets_the_priority() -> None:
    assert run_child(3, drop=False) == {"priority": 3, "warning": None, "main": 3, "thread": 3}


def test_without_permission_a_one_line_warning_and_normal_priority() -> None:
    got = run_child(3, drop=True)
    assert got["priority"] is None and got["main"] is None and got["thread"] is None, got
    warning = got["warning"]
    assert warning.startswith("warning: --realtime-priority 3: Operation not permitted"), warning
    assert warning.endswith("; running at normal priority") and "\n" not in warning
