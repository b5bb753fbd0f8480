"""``--realtime-priority PRIO`` on ruav-sim, ruav-plant and ruav-fcc (hil_bridge.realtime_sched, docs/scale.md):
checked before anything runs, the priority obtained is what the kernel reports and what the summaries say, and
without permission a one-line warning and normal priority.

The processes started here stop on their own (--duration-s) and are killed in ``finally`` otherwise: no test leaves
a SCHED_FIFO process behind. The priorities are low (3, 2): they never take the machine from anything that matters.
"""

from __future__ import annotations

import ctypes
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fcc import node as fcc_node
from hil_bridge.realtime_sched import obtained_priority
from plant import node as plant_node
from ruav_sim import runner

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
PR_CAPBSET_DROP, CAP_SYS_NICE = 24, 23  # <linux/prctl.h>, <linux/capability.h>


def without_permission() -> None:
    """In the child before exec: no RLIMIT_RTPRIO, and (as root) CAP_SYS_NICE dropped from the bounding set, so the
    program exec'd has it in no set at all. Root stays root: the files stay readable."""
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    if os.geteuid() == 0 and ctypes.CDLL(None, use_errno=True).prctl(PR_CAPBSET_DROP, CAP_SYS_NICE, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def fifo_seen(proc: subprocess.Popen[str], timeout_s: float = 60.0) -> int | None:
    """The SCHED_FIFO priority the process reaches (its loop sets it after start-up), or None if it ends first."""
    deadline = time.monotonic() + timeout_s
    while proc.poll() is None and time.monotonic() < deadline:
        if (got := obtained_priority(proc.pid)) is not None:
            return got
        time.sleep(0.02)
    return None


def finish(proc: subprocess.Popen[str]) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("argv, problem", [
    (["--realtime", "--realtime-priority", "0"], "0 is outside 1..99 (SCHED_FIFO priorities)"),
    (["--realtime", "--realtime-priority", "100"], "100 is outside 1..99 (SCHED_FIFO priorities)"),
    (["--realtime", "--realtime-priority", "-5"], "-5 is outside 1..99 (SCHED_FIFO priorities)"),
    (["--realtime-priority", "10"], "needs --realtime"),
    (["--lockstep", "--realtime-priority", "10"], "needs --realtime"),
])  # fmt: skip
def test_ruav_sim_refuses_a_bad_priority_in_one_line(argv: list[str], problem: str, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture) -> None:  # fmt: skip
    assert runner.main([str(SCENARIOS / "paper_case1.toml"), "--out", str(tmp_path / "out"), *argv]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"ruav-sim: --realtime-priority: {problem}"]
    assert not (tmp_path / "out").exists()  # nothing ran


def test_ruav_plant_and_ruav_fcc_refuse_a_bad_priority_in_one_line(tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture) -> None:  # fmt: skip
    assert plant_node.main(["--pty-dir", str(tmp_path), "--realtime-priority", "10"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == ["ruav-plant: --realtime-priority: needs --realtime"]
    assert plant_node.main(["--pty-dir", str(tmp_path), "--realtime", "--realtime-priority", "0"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "ruav-plant: --realtime-priority: 0 is outside 1..99 (SCHED_FIFO priorities)"]
    assert fcc_node.main(["--hil", str(tmp_path / "none"), "--realtime-priority", "100"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "ruav-fcc: --realtime-priority: 100 is outside 1..99 (SCHED_FIFO priorities)"]


def test_the_fccs_run_one_below_the_plant() -> None:
    assert [runner.fcc_priority(p) for p in (1, 2, 10, 99)] == [1, 1, 9, 98]


def start_plant(tmp_path: Path, drop: bool = False) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "plant", "--pty-dir", str(tmp_path / "pty"), "--realtime", "--realtime-priority", "3",
         "--duration-s", "2", "--summary-json", str(tmp_path / "plant_summary.json")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=without_permission if drop else None,
    )  # fmt: skip


@pytest.mark.hil
@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root (or CAP_SYS_NICE) to be granted")
def test_the_plant_steps_under_sched_fifo_and_says_so(tmp_path: Path) -> None:
    plant = start_plant(tmp_path)
    seen = fifo_seen(plant)
    out, err = finish(plant)
    assert plant.returncode == 0, err
    assert seen == 3
    assert json.loads((tmp_path / "plant_summary.json").read_text())["realtime_priority"] == 3
    assert out.strip().splitlines()[-1].endswith("; SCHED_FIFO priority 3"), out
    assert "--realtime-priority" not in err


@pytest.mark.hil
def test_the_plant_without_permission_warns_once_and_steps_at_normal_priority(tmp_path: Path) -> None:
    plant = start_plant(tmp_path, drop=True)
    seen = fifo_seen(plant)
    out, err = finish(plant)
    assert plant.returncode == 0, err
    assert seen is None
    assert json.loads((tmp_path / "plant_summary.json").read_text())["realtime_priority"] is None
    warnings = [line for line in err.splitlines() if "--realtime-priority" in line]
    assert len(warnings) == 1, err
    assert warnings[0].startswith("ruav-plant: warning: --realtime-priority 3: Operation not permitted"), warnings
    assert warnings[0].endswith("; running at normal priority")
    assert out.strip().splitlines()[-1].endswith("; normal priority (SCHED_FIFO refused)"), out


@pytest.mark.hil
@pytest.mark.parametrize("drop", [False, True])
def test_the_fcc_cycles_under_sched_fifo_or_warns(drop: bool, tmp_path: Path) -> None:
    if not drop and os.geteuid() != 0:
        pytest.skip("SCHED_FIFO needs root (or CAP_SYS_NICE) to be granted")
    master, slave = os.openpty()  # a HIL line with no plant on it: the FCC waits for sensors
    try:
        fcc = subprocess.Popen(
            [sys.executable, "-m", "fcc", "--hil", os.ttyname(slave), "--gcs", "udpout:127.0.0.1:9",
             "--realtime-priority", "3", "--duration-s", "2"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=without_permission if drop else None,
        )  # fmt: skip
        seen = fifo_seen(fcc)
        out, err = finish(fcc)
    finally:
        os.close(slave)
        os.close(master)
    assert fcc.returncode == 0, err
    summary = out.strip().splitlines()[-1]
    if drop:
        assert seen is None
        assert summary.endswith("; normal priority (SCHED_FIFO refused)"), summary
        (warning,) = [line for line in err.splitlines() if "--realtime-priority" in line]
        assert warning.startswith("ruav-fcc: warning: --realtime-priority 3: Operation not permitted"), warning
    else:
        assert seen == 3
        assert summary.endswith("; SCHED_FIFO priority 3"), summary


@pytest.mark.hil  # 14 s on the loaded two-core machine
@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root (or CAP_SYS_NICE) to be granted")
def test_ruav_sim_reports_the_priorities_obtained(tmp_path: Path) -> None:
    out = tmp_path / "out"
    # 10 s: the plant counts the FCCs' start-up (freewheeling) in its --duration-s, and the set-up pause is at 6 s
    options = runner.SimOptions(lockstep=False, realtime_priority=3, duration_s=10.0, quiet=True, figures=False)
    summary = runner.run(SCENARIOS / "paper_case1.toml", out, options)
    assert (summary["realtime_priority_requested"], summary["realtime_priority"],
            summary["fcc_realtime_priority"]) == (3, 3, 2)  # fmt: skip
    on_disk = json.loads((out / "summary.json").read_text())
    assert (on_disk["realtime_priority"], on_disk["fcc_realtime_priority"]) == (3, 2)
    assert (out / "fcc1.log").read_text().strip().splitlines()[-1].endswith("; SCHED_FIFO priority 2")


@pytest.mark.hil
@pytest.mark.slow  # 22 s beside the suite; the plant's and the FCC's own no-permission tests are not slow
def test_ruav_sim_without_permission_warns_and_records_normal_priority(tmp_path: Path) -> None:
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "ruav_sim", str(SCENARIOS / "paper_case1.toml"), "--realtime",
                          "--realtime-priority", "3", "--duration-s", "10", "--out", str(out)],
                         capture_output=True, text=True, timeout=300, preexec_fn=without_permission)  # fmt: skip
    assert run.returncode in (0, 1), run.stderr  # 1: the mission is not complete in 10 s
    warnings = [line for line in run.stderr.splitlines() if "--realtime-priority" in line]
    assert warnings == ["ruav-plant: warning: --realtime-priority 3: Operation not permitted (needs root or "
                        "CAP_SYS_NICE, or RLIMIT_RTPRIO >= the priority); running at normal priority"], run.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["realtime_priority_requested"], summary["realtime_priority"],
            summary["fcc_realtime_priority"]) == (3, None, None)  # fmt: skip
    assert "SCHED_FIFO priority obtained: plant none (normal), FCCs none" in run.stdout
    fcc_log = (out / "fcc1.log").read_text()
    assert fcc_log.count("ruav-fcc: warning: --realtime-priority 2: Operation not permitted") == 1, fcc_log
