"""ruav-sweep-compare: two results.csv paired run by run, the counts per family, bad input refused in one line."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from ruav_sim import metrics
from ruav_sim.sweep_compare import changed_runs, compare, load, main


def _write(path: Path, runs: list[dict]) -> Path:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=metrics.COLUMNS, restval="")
        w.writeheader()
        for r in runs:
            w.writerow({"avoider": "steering", "lane": "inprocess", "collisions": 0, "loops": 0, "vehicles": 2, **r})
    return path


def _run(case: str, success: int, clearance: float, path: float, **more: object) -> dict:
    return {"case": case, "family": case.rsplit("-s", 1)[0], "success": success, "min_clearance_m": clearance,
            "path_ratio": path, **more}  # fmt: skip


@pytest.fixture
def two(tmp_path: Path) -> tuple[Path, Path]:
    before = _write(tmp_path / "a.csv", [
        _run("mixed-s1-00000", 1, 0.5, 1.2),
        _run("mixed-s1-00001", 1, 2.0, 1.1, loops=1, vehicles=3),
        _run("crossing-s1-00002", 1, 1.5, 1.4, vehicles=8),
        _run("movers-s1-00003", 1, 3.0, 1.0),  # not in after: left out
    ])  # fmt: skip
    after = _write(tmp_path / "b.csv", [
        _run("mixed-s1-00000", 1, 1.5, 1.3),
        _run("mixed-s1-00001", 0, -0.2, 1.1, collisions=1, vehicles=3),
        _run("crossing-s1-00002", 1, 1.2, 1.2, vehicles=8),
        _run("static-known-s1-00004", 1, 2.0, 1.0),  # not in before
        _run("mixed-s1-00005", 0, math.nan, math.nan, error="timed out"),  # an error: not a run
    ])  # fmt: skip
    return before, after


def test_only_the_pairs_are_counted_per_family_and_for_all(two: tuple[Path, Path]) -> None:
    rows = {name: (a, b) for name, a, b in compare(load(two[0]), load(two[1]))}
    assert list(rows) == ["crossing", "mixed", "all"]
    a, b = rows["mixed"]
    assert (a.runs, a.successes, a.collision_runs, a.below_goal, a.looped_small) == (2, 2, 0, 1, 1)
    assert (b.runs, b.successes, b.collision_runs, b.below_goal, b.looped_small) == (2, 1, 1, 0, 0)
    assert a.path_ratio == pytest.approx(1.15) and b.path_ratio == pytest.approx(1.2)
    assert math.isnan(a.swap_path_ratio)
    a, b = rows["all"]
    assert a.runs == b.runs == 3
    assert (a.swap_path_ratio, b.swap_path_ratio) == (pytest.approx(1.4), pytest.approx(1.2))


def test_the_runs_worth_a_look_are_listed(two: tuple[Path, Path]) -> None:
    lines = changed_runs(load(two[0]), load(two[1]))
    cases = [line.split()[0] for line in lines]
    # the path moved by 0.2; below 1 m; looped, then failed
    assert cases == ["crossing-s1-00002", "mixed-s1-00000", "mixed-s1-00001"]
    assert "success 1 -> 0" in lines[2]
    assert "loops 1 -> 0" in lines[2]


def test_a_blank_column_reads_as_a_dash(tmp_path: Path) -> None:
    before = _write(tmp_path / "a.csv", [_run("mixed-s1-00000", 0, 0.5, 1.2, loops="")])
    after = _write(tmp_path / "b.csv", [_run("mixed-s1-00000", 1, 1.5, 1.3)])
    assert "loops - -> 0" in changed_runs(load(before), load(after))[0]


def test_the_command_prints_the_table(two: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(two[0]), str(two[1]), "--runs"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("3 paired runs")
    assert "| mixed | 2 | 2 -> 1 | 0 -> 1 | 1 -> 0 | 1 -> 0 |" in out


def test_bad_input_is_one_line(tmp_path: Path, two: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "missing.csv"), str(two[1])]) == 2
    other = tmp_path / "other.csv"
    other.write_text("name,value\nx,1\n")
    assert main([str(other), str(two[1])]) == 2
    disjoint = _write(tmp_path / "c.csv", [_run("movers-s9-00000", 1, 2.0, 1.0)])
    assert main([str(disjoint), str(two[1])]) == 1
    binary = tmp_path / "d.csv"
    binary.write_bytes(b"\xff\xfe\x00case\x00\n\x80\x81")
    assert main([str(binary), str(two[1])]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4
    assert "missing.csv" in err[0] and "not a ruav-sweep results.csv" in err[1] and "no run in both" in err[2]
    assert "d.csv" in err[3]
