"""The truth log is on disk, numpy-readable, at least once a second of wall clock: a killed run keeps its log."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from plant.scenario import default_scenario
from plant.simulation import Simulation
from plant.truth_log import TruthLog, load_truth_log


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_log_is_readable_while_running_and_complete_after_close(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"truth{suffix}"
    sim = Simulation(default_scenario(2), seed=1)
    log = TruthLog(path, rate_hz=50.0, flush_every_s=0.05)
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline or log.flushes < 3:
        sim.run_step({})
        log.record(sim.truth())
    if log._writer is not None:  # a rewrite under way finishes; the file is whole before and after it
        log._writer.join()
    mid = load_truth_log(path)  # as a reader would find it if the plant died now
    assert mid["time_s"].size > 0 and set(np.unique(mid["sysid"])) == {1, 2}
    whole = log.as_arrays()
    n = mid["time_s"].size
    assert np.array_equal(mid["north_m"], whole["north_m"][:n]), "what is on disk is the log's beginning"
    log.close()
    final = load_truth_log(path)
    assert all(np.array_equal(final[k], whole[k]) for k in whole)
    assert not (tmp_path / f"truth{suffix}.tmp").exists()


def test_flush_cost_is_new_rows_plus_a_background_write(tmp_path: Path) -> None:
    """The simulation's thread converts only the rows since the last flush; a rewrite still running is skipped."""
    log = TruthLog(tmp_path / "t.npz", flush_every_s=3600.0)
    sim = Simulation(default_scenario(1), seed=1)
    for _ in range(500):
        sim.run_step({})
        log.record(sim.truth())
    log.flush()
    log.flush()  # at once again: the first rewrite may still be under way
    assert log.flushes + log.flushes_skipped == 2
    assert log._flushed_rows == len(log._rows)
    log.close()
    assert load_truth_log(tmp_path / "t.npz")["time_s"].size == len(log._rows)


def test_a_log_without_a_path_stays_in_memory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The sweep's in-process lane keeps its truth in memory: nothing is written, even past a flush interval."""
    monkeypatch.chdir(tmp_path)
    log = TruthLog(None, rate_hz=50.0, flush_every_s=0.0)
    sim = Simulation(default_scenario(1), seed=1)
    for _ in range(50):
        sim.run_step({})
        log.record(sim.truth())
    log.close()
    assert log.as_arrays()["time_s"].size > 0 and list(tmp_path.iterdir()) == []
