"""The HIL lane's cost column: ``cycle_us_p99`` from the FCC processes' own exit lines (fccN.log)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ruav_sim.sweep import Job, fcc_cycle_p99_us, run_job

CASES = Path(__file__).resolve().parent / "cases"


def test_the_slowest_fccs_p99_is_the_runs_and_a_missing_line_is_empty(tmp_path: Path) -> None:
    (tmp_path / "fcc1.log").write_text("ruav-fcc: HIL link reopened (veh1)\nruav-fcc: 9000 cycles, sim 36.00 s, "
                                       "cycle median 180 us p99 612 us; mode LAND, armed False; hil rx 9001\n")
    (tmp_path / "fcc2.log").write_text("ruav-fcc: 9000 cycles, sim 36.00 s, cycle median 190 us p99 1408 us; ...\n")
    (tmp_path / "fcc3.log").write_text("ruav-fcc: killed before its summary\n")
    assert fcc_cycle_p99_us(tmp_path) == 1408.0
    assert math.isnan(fcc_cycle_p99_us(tmp_path / "nothing-here"))


@pytest.mark.hil
def test_a_hil_run_has_its_fccs_cycle_p99() -> None:
    row = run_job(Job("post", "given", str(CASES / "post.toml"), "steering", hil=True))
    assert row["error"] == "" and row["lane"] == "hil"
    assert math.isfinite(row["cycle_us_p99"]) and row["cycle_us_p99"] > 0.0
