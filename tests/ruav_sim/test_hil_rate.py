"""The HIL step rate (``ruav-sim --hil-rate-hz``, ``ruav-plant --rate-hz``): checked before anything runs, and a
slower bench flies the same mission as the default 250 Hz one (docs/scale.md)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from hil_bridge.rates import DEFAULT_HIL_RATE_HZ, MAX_HIL_RATE_HZ, MIN_HIL_RATE_HZ, hil_rate_problem
from plant import node as plant_node
from plant.scenario import load_scenario
from ruav_sim import runner
from ruav_sim.inprocess import fly

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_the_range_of_rates() -> None:
    for ok in (MIN_HIL_RATE_HZ, 100.0, DEFAULT_HIL_RATE_HZ, MAX_HIL_RATE_HZ):
        assert hil_rate_problem(ok) is None
    for bad in (0.0, -250.0, MIN_HIL_RATE_HZ - 0.1, MAX_HIL_RATE_HZ + 1.0, math.nan, math.inf):
        assert "outside 50..1000 Hz" in (hil_rate_problem(bad) or "")


@pytest.mark.parametrize("argv", [["--hil-rate-hz", "20"], ["--hil-rate-hz", "nan"]])
def test_ruav_sim_refuses_a_bad_rate_in_one_line(argv: list[str], tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:  # fmt: skip
    assert runner.main([str(SCENARIOS / "paper_case1.toml"), "--out", str(tmp_path / "out"), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ruav-sim: --hil-rate-hz: "), err
    assert not (tmp_path / "out").exists()  # nothing ran


def test_ruav_plant_refuses_a_bad_rate_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert plant_node.main(["--pty-dir", str(tmp_path), "--rate-hz", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["ruav-plant: --rate-hz: 0 Hz is outside 50..1000 Hz"]


def test_at_100_hz_the_paper_case_1_mission_flies_as_at_250_hz() -> None:
    """The estimator, the control loops and the sensors' noise follow the sample interval, not a sample count."""
    scenario = load_scenario(SCENARIOS / "paper_case1.toml")
    runs = {rate: fly(scenario, hil_rate_hz=rate).summary for rate in (250.0, 100.0)}
    for rate, s in runs.items():
        assert s["hil_rate_hz"] == rate
        (v,) = s["vehicles"]
        assert v["mission_complete"] and v["collisions"] == 0, (rate, v)
        assert v["min_clearance_m"] >= 1.0, (rate, v)
    a, b = (runs[r]["vehicles"][0] for r in (250.0, 100.0))
    assert abs(a["path_length_m"] - b["path_length_m"]) < 0.02 * a["planned_length_m"], (a, b)
    assert abs(a["flight_time_s"] - b["flight_time_s"]) < 3.0, (a, b)


@pytest.mark.hil
def test_ruav_sim_at_100_hz_runs_every_process_at_that_rate(tmp_path: Path) -> None:
    out = tmp_path / "out"
    options = runner.SimOptions(duration_s=12.0, quiet=True, figures=False, hil_rate_hz=100.0)
    summary = runner.run(SCENARIOS / "paper_case1.toml", out, options)
    assert summary["hil_rate_hz"] == 100.0
    plant = json.loads((out / "plant_summary.json").read_text())
    assert plant["hil_rate_hz"] == 100.0
    m = re.search(r"ruav-fcc: (\d+) cycles, sim ([0-9.]+) s.*skipped (\d+)", (out / "fcc1.log").read_text())
    assert m is not None
    cycles, sim_s, skipped = int(m.group(1)), float(m.group(2)), int(m.group(3))
    # one FCC cycle per HIL_SENSOR: 100 per simulated second, and a few more from before the plant's restart at
    # t = 0 (how many is a wall-clock matter); a 250 Hz run has 250 per second
    assert 100.0 * sim_s <= cycles < 150.0 * sim_s, (cycles, sim_s)
    # samples lost between two that came: none on a machine to itself; on a loaded one the plant's answer timeout
    # lets a few go (a wall-clock matter, 356 of 1,500 once beside three sweeps), never a rate's worth
    assert skipped < 0.5 * cycles, (skipped, cycles)
