"""The truth log is on disk, numpy-readable, at least once a second of wall clock: a killed run keeps its log."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from plant.scenario import default_scenario
from plant.simulation import Simulation
from plant.truth_log import COLUMNS, TruthLog, load_truth_log, part_path


def _fill(log: TruthLog, steps: int, vehicles: int = 1) -> None:
    sim = Simulation(default_scenario(vehicles), seed=1)
    for _ in range(steps):
        sim.run_step({})
        log.record(sim.truth())


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_log_is_readable_while_running_and_complete_after_close(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"truth{suffix}"
    sim = Simulation(default_scenario(2), seed=1)
    log = TruthLog(path, rate_hz=50.0, flush_every_s=0.05)
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline or log.flushes < 3:
        sim.run_step({})
        log.record(sim.truth())
    mid = load_truth_log(path)  # as a reader would find it if the plant died now
    assert mid["time_s"].size == log._flushed_rows > 0 and set(np.unique(mid["sysid"])) == {1, 2}
    whole = log.as_arrays()
    n = mid["time_s"].size
    assert all(np.array_equal(mid[k], whole[k][:n]) for k in COLUMNS), "what is on disk is the log's beginning"
    log.close()
    final = load_truth_log(path)
    assert all(np.array_equal(final[k], whole[k]) for k in COLUMNS)
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name], "no part or temporary file left"


def test_a_flush_appends_only_the_new_rows(tmp_path: Path) -> None:
    """The part file grows by the new rows' bytes at each flush: a flush costs its new rows, not the whole log."""
    log = TruthLog(tmp_path / "t.npz", flush_every_s=3600.0)
    sizes = []
    assert not part_path(log.path).exists(), "no part before the first flush"
    for _ in range(3):
        _fill(log, 250)
        before = len(log._rows) - log._flushed_rows
        log.flush()
        sizes.append((before, part_path(log.path).stat().st_size))
    grown = [b - a for (_, a), (_, b) in zip(sizes, sizes[1:], strict=False)]
    assert sizes[0][1] == 128 + sizes[0][0] * len(COLUMNS) * 8, "the first part appears with its rows"
    assert grown == [rows * len(COLUMNS) * 8 for rows, _ in sizes[1:]]
    assert sorted(p.name for p in tmp_path.iterdir()) == [part_path(log.path).name], "no temporary file left"
    assert load_truth_log(log.path)["time_s"].size == len(log._rows)


def test_a_kill_between_the_rows_and_the_count_leaves_the_previous_flush(tmp_path: Path) -> None:
    """Rows appended but the header not yet rewritten (the process killed in between): the reader sees the rows
    of the previous flush, whole."""
    log = TruthLog(tmp_path / "t.npz", flush_every_s=3600.0)
    _fill(log, 100)
    log.flush()
    flushed = log.as_arrays()
    with part_path(log.path).open("ab") as f:
        f.write(b"\x01" * (8 * len(COLUMNS) * 3 + 5))  # rows and a torn one, never counted
    seen = load_truth_log(log.path)
    assert all(np.array_equal(seen[k], flushed[k]) for k in COLUMNS)


def test_a_new_log_removes_what_a_previous_run_left(tmp_path: Path) -> None:
    """A killed run's part, or an older run's log, at the same path would mix two runs for a reader."""
    first = TruthLog(tmp_path / "t.npz", flush_every_s=3600.0)
    _fill(first, 100)
    first.flush()  # killed here: its part stays
    (tmp_path / "t.npz").write_bytes(b"an older run")
    (tmp_path / "t.npz.part.npy.tmp").write_bytes(b"a first flush killed before it appeared")
    second = TruthLog(tmp_path / "t.npz", flush_every_s=3600.0)
    assert list(tmp_path.iterdir()) == []
    _fill(second, 10)
    second.close()
    assert load_truth_log(tmp_path / "t.npz")["time_s"].size == len(second._rows)


def test_a_log_without_a_path_stays_in_memory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The sweep's in-process lane keeps its truth in memory: nothing is written, even past a flush interval."""
    monkeypatch.chdir(tmp_path)
    log = TruthLog(None, rate_hz=50.0, flush_every_s=0.0)
    _fill(log, 50)
    log.close()
    assert log.as_arrays()["time_s"].size > 0 and list(tmp_path.iterdir()) == []
