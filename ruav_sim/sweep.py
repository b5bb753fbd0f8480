"""``ruav-sweep``: Monte-Carlo sweeps of the avoidance algorithms on Dask distributed (docs/sweep.md).

    ruav-sweep --cases N --seed S --avoiders steering,apf,orca,none --out DIR [--family F] [--scenarios DIR]
               [--scheduler ADDRESS] [--hil] [--workers K]

Every case is flown with every avoider, one Dask task per run (``pure=False``: two runs are never merged). Without
``--scheduler`` a ``LocalCluster`` is started (one worker process per core, one thread each; ``--workers`` to
change the count); with one, the tasks go to that cluster. Rows stream into DIR/results.csv as runs finish; a
second call with the same DIR skips the runs already there. Then DIR/report.md and its figures are written.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import re
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fcc.avoidance import ALGORITHMS
from plant.scenario import ScenarioError, default_scenario, load_scenario, with_wind_flags
from ruav_sim import metrics
from ruav_sim.generator import FAMILIES, case_name, generate
from ruav_sim.runner import SETUP_AT_S

GIVEN = "given"  # the family of a case from --scenarios
TRACK_RATE_HZ = 2.0  # the positions kept per run for the report's trajectory plots
FCC_CYCLE = re.compile(r"cycle median (\d+) us p99 (\d+) us")  # in ruav-fcc's summary line as it exits


@dataclass(frozen=True, slots=True)
class Job:
    """One run: a case (a TOML file) flown with one avoider in one lane.

    ``wind`` and ``turbulence`` are the sweep's factors beyond the case itself (``--wind SPEED@FROM_DEG``,
    ``--turbulence LEVEL``, as ruav-sim takes them): laid over each case's [world] wind by both lanes, and written
    in the row's columns of the same names (empty: the case's own).
    """

    case: str
    family: str
    path: str  # the scenario file (generated cases are written to DIR/cases/)
    avoider: str
    hil: bool = False
    wind: str | None = None
    turbulence: str | None = None


def duration_for(scenario) -> float:  # noqa: ANN001 - plant.scenario.Scenario
    """Simulated seconds a run may take: set-up, climb and descent, and three times the slowest plan."""
    plan = max(v.planned_length_m / v.speed_m_s for v in scenario.vehicles)
    return min(400.0, SETUP_AT_S + 40.0 + 3.0 * plan)


def run_job(job: Job) -> dict:
    """Fly one run; its row (an ``error`` row when the scenario cannot be used or the run failed)."""
    wall0, cpu0 = time.monotonic(), time.process_time()
    base = {"case": job.case, "family": job.family, "avoider": job.avoider, "lane": "hil" if job.hil else "inprocess",
            "scenario": job.path, "wind": job.wind or "", "turbulence": job.turbulence or ""}  # fmt: skip
    try:
        scenario = with_wind_flags(load_scenario(job.path), job.wind, job.turbulence)
    except ScenarioError as exc:
        return {**base, "error": str(exc), "wall_s": round(time.monotonic() - wall0, 3)}
    try:
        if job.hil:
            summary, truth, cycle_us_p99 = _fly_hil(job, scenario)
            out = {**base, **metrics.row(summary, truth, scenario, None), "cycle_us_p99": cycle_us_p99, "error": ""}
        else:
            from ruav_sim.inprocess import fly

            res = fly(scenario, job.avoider, duration_s=duration_for(scenario))
            out = {**base, **metrics.row(res.summary, res.truth, scenario, res.avoider_ns), "error": ""}
            truth = res.truth
    except Exception as exc:  # noqa: BLE001 - a run that breaks is a row saying how, the sweep goes on
        last = traceback.extract_tb(exc.__traceback__)[-1]
        return {**base, "error": f"{type(exc).__name__}: {exc} ({Path(last.filename).name}:{last.lineno})",
                "wall_s": round(time.monotonic() - wall0, 3)}  # fmt: skip
    out["wall_s"] = round(time.monotonic() - wall0, 3)
    out["cpu_s"] = round(time.process_time() - cpu0, 3)  # this process's CPU: the in-process lane's whole cost
    out["_track"] = _track(truth)
    return out


def _fly_hil(job: Job, scenario):  # noqa: ANN001, ANN202
    from plant.truth_log import load_truth_log
    from ruav_sim.runner import SimOptions, run

    with tempfile.TemporaryDirectory(prefix="ruav-sweep-") as tmp:
        # strict lockstep: on a busy machine an FCC may answer later than the plant's default 0.5 s, and a step
        # taken without its answer would make the run depend on the load
        opts = SimOptions(avoider=job.avoider, quiet=True, duration_s=duration_for(scenario), answer_timeout_s=30.0,
                          wall_timeout_s=3600.0, wind=job.wind, turbulence=job.turbulence)  # fmt: skip
        summary = run(Path(job.path), Path(tmp), opts)
        truth = load_truth_log(Path(tmp) / "truth.npz")
        cycle_us_p99 = fcc_cycle_p99_us(Path(tmp))
    return summary, truth, cycle_us_p99


def fcc_cycle_p99_us(run_dir: Path) -> float:
    """The HIL lane's cost figure: the largest of the FCCs' cycle p99 (microseconds from a sensor sample in to its
    actuator command out: estimation, control, guidance and the avoider) in their exit lines in RUN_DIR/fccN.log;
    NaN when no FCC printed one (killed, or it never got a sample)."""
    p99 = [int(m.group(2)) for log in sorted(run_dir.glob("fcc*.log"))
           for m in FCC_CYCLE.finditer(log.read_text(errors="replace"))]  # fmt: skip
    return float(max(p99)) if p99 else math.nan


def _track(truth: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The positions at TRACK_RATE_HZ, in the truth log's columns (what ruav_sim.figures.trajectories reads)."""
    t = truth["time_s"]
    if not t.size:
        return {k: truth[k] for k in ("time_s", "sysid", "north_m", "east_m")}
    keep = np.floor(t * TRACK_RATE_HZ) != np.floor(np.r_[-1.0, t[:-1]] * TRACK_RATE_HZ)
    instants = np.unique(t[keep])
    sel = np.isin(t, instants)
    return {k: truth[k][sel].astype(np.float32) for k in ("time_s", "sysid", "north_m", "east_m")}


# --- the driver ------------------------------------------------------------------------------------------------


def parse_avoiders(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in ALGORITHMS]
    if bad or not names:
        raise ValueError(f"unknown avoider {bad[0]!r} (known: {', '.join(ALGORITHMS)})" if bad else "no avoider given")
    return names


def cases(args: argparse.Namespace, out: Path) -> list[tuple[str, str, str]]:
    """(case, family, path) for every case of the sweep; generated ones are written to DIR/cases/."""
    if args.scenarios is not None:
        files = sorted(Path(args.scenarios).glob("*.toml"))
        return [(p.stem, GIVEN, str(p.resolve())) for p in files]
    d = out / "cases"
    d.mkdir(parents=True, exist_ok=True)
    got = []
    for i in range(args.cases):
        family = args.family or FAMILIES[i % len(FAMILIES)]
        name = case_name(family, args.seed, i)
        path = d / f"{name}.toml"
        if not path.exists():
            path.write_text(generate(family, args.seed, i))
        got.append((name, family, str(path.resolve())))
    return got


def done_runs(results: Path) -> set[tuple[str, str]]:
    if not results.exists():
        return set()
    with results.open(newline="") as f:
        return {(r["case"], r["avoider"]) for r in csv.DictReader(f)}


class RowWriter:
    """Appends rows to results.csv as they come, flushed each time (a sweep stopped halfway keeps what it did)."""

    def __init__(self, path: Path) -> None:
        new = not path.exists() or path.stat().st_size == 0
        self._f = path.open("a", newline="")
        self._w = csv.DictWriter(self._f, fieldnames=metrics.COLUMNS, extrasaction="ignore", restval="")
        if new:
            self._w.writeheader()
            self._f.flush()

    def write(self, row: dict) -> None:
        self._w.writerow({k: _cell(v) for k, v in row.items()})
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def _cell(v: object) -> object:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return v


def _bar(done: int, total: int, failed: int, t0: float) -> None:
    width = 30
    k = int(width * done / total) if total else width
    rate = done / max(time.monotonic() - t0, 1e-9) * 3600.0
    print(f"\r  [{'#' * k}{'.' * (width - k)}] {done}/{total} runs, {failed} failed, {rate:.0f} runs/h",
          end="", file=sys.stderr, flush=True)


def execute(client, jobs: list[Job], writer: RowWriter, out: Path, fn=run_job) -> list[dict]:  # noqa: ANN001
    """Submit every job, write each row as its run ends.

    A worker that dies fails the runs it held (the scheduler is told to give up on the first death: KilledWorker);
    each such run is submitted once more, and a second death gives its error row. So a run that kills its worker
    is tried twice and reported, and a run that only shared the worker gets its second chance.
    """
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    futures = {client.submit(fn, job, pure=False): job for job in jobs}
    retried: set[Job] = set()
    rows, failed, t0 = [], 0, time.monotonic()
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    _bar(0, len(jobs), 0, t0)
    pending = as_completed(futures)
    for fut in pending:
        job = futures.pop(fut)
        try:
            row = fut.result()
        except KilledWorker as exc:
            if job not in retried:
                retried.add(job)
                again = client.submit(fn, job, pure=False)
                futures[again] = job
                pending.add(again)
                continue
            row = _lost(job, f"KilledWorker: the worker died twice running it ({exc})")
        except Exception as exc:  # noqa: BLE001 - a lost task (scheduler gone, cancelled): reported, the rest go on
            row = _lost(job, f"{type(exc).__name__}: {exc}")
        track = row.pop("_track", None)
        if track is not None:
            np.savez_compressed(runs_dir / f"{job.case}__{job.avoider}.npz", **track)
        failed += 1 if row.get("error") or not int(row.get("success", 0) or 0) else 0
        writer.write(row)
        rows.append(row)
        _bar(len(rows), len(jobs), failed, t0)
    print(file=sys.stderr)
    return rows


def _lost(job: Job, error: str) -> dict:
    return {"case": job.case, "family": job.family, "avoider": job.avoider, "scenario": job.path,
            "lane": "hil" if job.hil else "inprocess", "error": error}  # fmt: skip


def make_client(scheduler: str | None, workers: int | None):  # noqa: ANN201
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    # A worker that dies fails its runs at once (execute() submits each once more); and a worker is sent one run
    # at a time (saturation 1 with one thread), so a death takes no queued run with it.
    dask.config.set({"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0})
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None)  # fmt: skip
    return Client(cluster), cluster


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ruav-sweep", description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=10, help="generated cases (default 10)")
    p.add_argument("--seed", type=int, default=0, help="the generator's seed (default 0)")
    p.add_argument("--avoiders", default=",".join(ALGORITHMS), help="comma-separated OA_ALGO names")
    p.add_argument("--out", type=Path, required=True, help="output directory (a second call resumes)")
    p.add_argument("--family", choices=FAMILIES, help="only this family (default: all, in turn)")
    p.add_argument("--scenarios", type=Path, help="sweep these TOML files instead of generated cases")
    p.add_argument("--scheduler", help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--hil", action="store_true", help="fly through ruav-sim's processes over ptys")
    p.add_argument("--workers", type=int, help="LocalCluster workers (default: one per core)")
    p.add_argument("--wind", metavar="SPEED@FROM_DEG", help="fly every case in this steady wind (e.g. 5@270)")
    p.add_argument("--turbulence", metavar="LEVEL", help="and this Dryden turbulence: none, light, moderate, severe")
    args = p.parse_args(argv)
    try:
        avoiders = parse_avoiders(args.avoiders)
        with_wind_flags(default_scenario(1), args.wind, args.turbulence)  # a bad flag is one line, before any run
    except (ValueError, ScenarioError) as exc:
        print(f"ruav-sweep: {exc}", file=sys.stderr)
        return 2
    if args.cases < 0 or (args.workers is not None and args.workers < 1):
        print("ruav-sweep: --cases must be >= 0 and --workers >= 1", file=sys.stderr)
        return 2
    if args.scenarios is not None and not Path(args.scenarios).is_dir():
        print(f"ruav-sweep: {args.scenarios}: not a directory", file=sys.stderr)
        return 2
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.csv"
    done = done_runs(results)
    jobs = [Job(c, fam, path, a, args.hil, args.wind, args.turbulence)
            for c, fam, path in cases(args, out) for a in avoiders if (c, a) not in done]  # fmt: skip
    total = len(jobs) + len(done)
    print(f"ruav-sweep: {total} runs ({len(done)} already in {results}), avoiders {', '.join(avoiders)}, "
          f"lane {'hil' if args.hil else 'in-process'}", file=sys.stderr)  # fmt: skip
    if jobs:
        client, cluster = make_client(args.scheduler, args.workers)
        writer = RowWriter(results)
        try:
            execute(client, jobs, writer, out)
        finally:
            writer.close()
            client.close()
            if cluster is not None:
                cluster.close()
    from ruav_sim.sweep_report import write_report

    report = write_report(out)
    print(f"ruav-sweep: {results}, {report}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
