"""ruav-sweep end to end on a real Dask LocalCluster: two short given cases and a malformed one, two avoiders;
rows streamed to results.csv, the malformed file reported by file and key in its rows, the report and figures
written, a second call resuming (nothing run again), an unknown avoider refused before anything runs, and a worker
that dies on a run losing only that run (retried once, then reported)."""

from __future__ import annotations

import csv
import os
import shutil
from pathlib import Path

import pytest

from ruav_sim.sweep import Job, RowWriter, execute, main, make_client, run_job

CASES = Path(__file__).resolve().parent / "cases"


def rows(out: Path) -> list[dict]:
    with (out / "results.csv").open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def swept(tmp_path_factory: pytest.TempPathFactory) -> Path:
    given = tmp_path_factory.mktemp("given")
    for p in CASES.glob("*.toml"):
        shutil.copy(p, given / p.name)
    (given / "broken.toml").write_text((CASES / "post.toml").read_text().replace("speed_m_s = 4.0", 'speed_m_s = "4"'))
    out = tmp_path_factory.mktemp("sweep")
    assert main(["--scenarios", str(given), "--avoiders", "steering,none", "--out", str(out), "--workers", "2"]) == 0
    return out


def test_every_run_is_a_row_with_the_verdicts(swept: Path) -> None:
    got = {(r["case"], r["avoider"]): r for r in rows(swept)}
    assert set(got) == {(c, a) for c in ("post", "pair", "broken") for a in ("steering", "none")}
    for case in ("post", "pair"):
        steer, blind = got[(case, "steering")], got[(case, "none")]
        assert steer["error"] == "" and blind["error"] == ""
        assert steer["success"] == "1" and float(steer["min_clearance_m"]) >= 1.0, steer
        assert blind["success"] == "0" and int(blind["collisions"]) >= 1, "without avoidance it collides"
        assert float(steer["path_ratio"]) > 1.0 and float(steer["time_ratio"]) > 1.0
        assert float(steer["smoothness"]) > 0.0 and steer["loops"] == "0"
        assert float(steer["cycle_us_p99"]) > 0.0 and float(steer["sim_s"]) > 6.0 and float(steer["wall_s"]) > 0.0
        assert steer["lane"] == "inprocess" and steer["family"] == "given"


def test_a_malformed_scenario_is_reported_by_file_and_key(swept: Path) -> None:
    for r in rows(swept):
        if r["case"] == "broken":
            assert "broken.toml: vehicle[1].speed_m_s: expected a number" in r["error"], r["error"]
            assert r["success"] == ""


def test_report_and_figures(swept: Path) -> None:
    report = (swept / "report.md").read_text()
    assert "| steering | given | 3 | 100% |" in report, report  # 2 flown, 1 error row
    assert "| none | given | 3 | 0% |" in report
    assert "## Worst runs" in report and "## Errors" in report
    for name in ("success.png", "clearance_cdf.png", "ratios.png", "smoothness.png", "worst_1.png"):
        assert (swept / name).stat().st_size > 1000, name
    assert len(list((swept / "runs").glob("*.npz"))) == 4


def test_a_second_call_resumes(swept: Path) -> None:
    before = (swept / "results.csv").read_text()
    given = Path(rows(swept)[0]["scenario"]).parent
    assert main(["--scenarios", str(given), "--avoiders", "none,steering", "--out", str(swept)]) == 0
    assert (swept / "results.csv").read_text() == before, "nothing run again"


def test_unknown_avoider_is_one_line_before_anything_runs(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "never"
    assert main(["--cases", "1", "--avoiders", "steering,rrt", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "ruav-sweep: unknown avoider 'rrt' (known: none, steering, apf, orca, paper)"
    assert not out.exists()


def die_on_case_die(job: Job) -> dict:
    """A run that kills its worker process (when the case is 'die'), counting its attempts in a file."""
    if job.case == "die":
        with open(job.path, "a") as f:
            f.write("attempt\n")
        os._exit(3)
    return {"case": job.case, "family": job.family, "avoider": job.avoider, "lane": "inprocess", "success": 1,
            "error": ""}  # fmt: skip


def test_a_worker_that_dies_loses_only_its_run(tmp_path: Path) -> None:
    attempts = tmp_path / "attempts.txt"
    jobs = [Job("die", "given", str(attempts), "none"), Job("fine", "given", "unused.toml", "none")]
    client, cluster = make_client(None, 2)
    writer = RowWriter(tmp_path / "results.csv")
    try:
        got = {r["case"]: r for r in execute(client, jobs, writer, tmp_path, fn=die_on_case_die)}
    finally:
        writer.close()
        client.close()
        cluster.close()
    assert got["fine"]["error"] == "" and got["fine"]["success"] == 1
    assert "KilledWorker" in got["die"]["error"]
    assert attempts.read_text().count("attempt") == 2, "retried once, then reported"
    assert len(rows(tmp_path)) == 2


def test_wind_flags_are_checked_before_anything_runs_and_reach_the_run(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "never"
    assert main(["--cases", "1", "--avoiders", "none", "--wind=-3@90", "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip().startswith("ruav-sweep: command line: --wind: ")
    assert main(["--cases", "1", "--avoiders", "none", "--turbulence", "gale", "--out", str(out)]) == 2
    assert "--turbulence" in capsys.readouterr().err
    assert not out.exists()
    # a run's row names the wind it was flown in; a broken case's row too, so nothing is lost
    broken = tmp_path / "broken.toml"
    broken.write_text("[[vehicle]]\nsysid = 'one'\n")
    row = run_job(Job("broken", "given", str(broken), "none", wind="5@270", turbulence="light"))
    assert (row["wind"], row["turbulence"]) == ("5@270", "light") and "broken.toml" in row["error"]
