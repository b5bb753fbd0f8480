"""DIR/report.md and its figures from a sweep's DIR/results.csv (``ruav-sweep`` writes them after every call).

    python -m ruav_sim.sweep_report DIR

Figures (PNG, in DIR): ``success.png`` (success rate per avoider and family), ``clearance_cdf.png`` (CDF of the
minimum clearance per avoider), ``ratios.png`` (path/plan and time/plan distributions), ``smoothness.png`` (mean
|yaw rate| and loops), and ``worst_N.png``: the trajectories of the worst runs (failures first, then the smallest
clearances; three per avoider, none left out), drawn by ``ruav_sim.figures.trajectories`` from the positions
each run kept (DIR/runs/).
"""

from __future__ import annotations

import csv
import math
import sys
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from plant.scenario import ScenarioError, load_scenario  # noqa: E402
from ruav_sim.figures import trajectories  # noqa: E402

WORST = 3  # runs drawn per avoider (not for none: it is the control, its failures are the point)


def number(r: dict, k: str) -> float:
    """Column k of a results row as a float (nan: empty or not a number)."""
    v = r.get(k, "")
    try:
        return float(v) if v not in ("", None) else math.nan
    except ValueError:
        return math.nan


def read_rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _order(values: list[str], preferred: tuple[str, ...]) -> list[str]:
    return [v for v in preferred if v in values] + sorted(v for v in set(values) if v not in preferred)


def stats(rows: list[dict]) -> dict[str, float]:
    ok = [r for r in rows if not r.get("error")]
    clear = np.array([number(r, "min_clearance_m") for r in ok])
    clear = clear[np.isfinite(clear)]

    def mean(k: str) -> float:
        a = np.array([number(r, k) for r in ok])
        a = a[np.isfinite(a)]
        return float(a.mean()) if a.size else math.nan

    return {
        "runs": len(rows), "errors": len(rows) - len(ok),
        "success": float(np.mean([number(r, "success") for r in ok])) if ok else math.nan,
        "collisions": float(np.sum([number(r, "collisions") for r in ok])) if ok else math.nan,
        "clear_mean": float(clear.mean()) if clear.size else math.nan,
        "clear_p5": float(np.percentile(clear, 5)) if clear.size else math.nan,
        "path": mean("path_ratio"), "time": mean("time_ratio"), "loops": mean("loops"),
        "smooth": mean("smoothness"), "cost": mean("cycle_us_p99"), "wall": mean("wall_s"), "sim": mean("sim_s"),
        "cpu": mean("cpu_s"),
    }  # fmt: skip


def _f(x: float, fmt: str = ".2f") -> str:
    return "-" if not math.isfinite(x) else format(x, fmt)


def table(rows: list[dict], avoiders: list[str], families: list[str]) -> list[str]:
    head = ("| avoider | family | runs | success | collisions | clearance mean (m) | clearance p5 (m) | path/plan "
            "| time/plan | loops | mean abs yaw rate (deg/s) | cycle p99 (us)* | wall s/run | CPU s/run | errors |")
    out = [head, "|" + "---|" * 15]
    for a in avoiders:
        for fam in [*families, "all"]:
            sel = [r for r in rows if r["avoider"] == a and (fam == "all" or r["family"] == fam)]
            if not sel:
                continue
            s = stats(sel)
            name = f"**{fam}**" if fam == "all" else fam
            out.append(f"| {a} | {name} | {s['runs']} | {_f(100 * s['success'], '.0f')}% "
                       f"| {_f(s['collisions'], '.0f')} | {_f(s['clear_mean'])} | {_f(s['clear_p5'])} "
                       f"| {_f(s['path'])} | {_f(s['time'])} | {_f(s['loops'])} | {_f(s['smooth'], '.1f')} "
                       f"| {_f(s['cost'], '.0f')} | {_f(s['wall'], '.1f')} | {_f(s['cpu'], '.1f')} "
                       f"| {s['errors']} |")  # fmt: skip
    out.append("")
    out.append("\\* cycle p99: the avoider's own call in the in-process lane, the FCC's whole cycle (estimation, "
               "control, guidance and the avoider) in the --hil lane (docs/sweep.md): compare within one lane.")
    return out


def _figures(rows: list[dict], avoiders: list[str], families: list[str], out: Path) -> list[str]:
    ok = [r for r in rows if not r.get("error")]
    names = []
    fig, ax = plt.subplots(figsize=(9, 4.5))
    w = 0.8 / max(len(avoiders), 1)
    for i, a in enumerate(avoiders):
        vals = [stats([r for r in ok if r["avoider"] == a and r["family"] == f])["success"] for f in families]
        ax.bar(np.arange(len(families)) + i * w, [100 * v if math.isfinite(v) else 0 for v in vals], w, label=a)
    ax.set_xticks(np.arange(len(families)) + 0.4 - w / 2, families)
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 105)
    ax.set_title("success rate (every mission complete, no collision) per avoider and family")
    ax.legend()
    ax.grid(True, axis="y", alpha=0.3)
    names.append(_save(fig, out / "success.png"))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for a in avoiders:
        c = np.sort([number(r, "min_clearance_m") for r in ok if r["avoider"] == a])
        c = c[np.isfinite(c)]
        if c.size:
            ax.step(c, np.arange(1, c.size + 1) / c.size, where="post", label=a)
    ax.axvline(0.0, color="k", linewidth=0.8)
    ax.axvline(1.0, color="k", linestyle=":", linewidth=0.8)
    ax.set_xlabel("minimum clearance of the run (m; < 0: contact, dotted: the 1 m judged margin)")
    ax.set_ylabel("fraction of runs")
    ax.set_title("CDF of minimum clearance")
    ax.legend()
    ax.grid(True, alpha=0.3)
    names.append(_save(fig, out / "clearance_cdf.png"))

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, key, label in ((axes[0], "path_ratio", "path / plan"), (axes[1], "time_ratio", "time / plan")):
        data = [[v for v in (number(r, key) for r in ok if r["avoider"] == a) if math.isfinite(v)] for a in avoiders]
        ax.boxplot([d or [math.nan] for d in data], tick_labels=avoiders, showfliers=True)
        ax.set_title(label)
        ax.grid(True, axis="y", alpha=0.3)
    names.append(_save(fig, out / "ratios.png"))

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    data = [[v for v in (number(r, "smoothness") for r in ok if r["avoider"] == a) if math.isfinite(v)]
            for a in avoiders]
    axes[0].boxplot([d or [math.nan] for d in data], tick_labels=avoiders)
    axes[0].set_title("smoothness: mean |yaw rate| (deg/s)")
    loops = [np.mean([number(r, "loops") for r in ok if r["avoider"] == a] or [math.nan]) for a in avoiders]
    axes[1].bar(avoiders, loops)
    axes[1].set_title("loops: extra full turns of heading per run (mean)")
    for ax in axes:
        ax.grid(True, axis="y", alpha=0.3)
    names.append(_save(fig, out / "smoothness.png"))
    return names


def _save(fig, path: Path) -> str:  # noqa: ANN001
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path.name


def worst(rows: list[dict], k: int = WORST) -> list[dict]:
    ok = [r for r in rows if not r.get("error")]

    def badness(r: dict) -> tuple[float, float]:
        c = number(r, "min_clearance_m")
        return (number(r, "success"), c if math.isfinite(c) else math.inf)

    return sorted(ok, key=badness)[:k]


def _why(r: dict) -> str:
    parts = []
    if number(r, "collisions") > 0:
        parts.append(f"{int(number(r, 'collisions'))} collision(s)")
    if not number(r, "success") and not number(r, "collisions") > 0:
        parts.append("mission not complete")
    return ", ".join(parts) or "success"


def write_report(out: Path) -> Path:
    rows = read_rows(out / "results.csv") if (out / "results.csv").exists() else []
    avoiders = _order([r["avoider"] for r in rows], ("steering", "apf", "orca", "none"))
    families = _order([r["family"] for r in rows], ("static-known", "static-sensed", "crossing", "movers", "mixed"))
    lines = [f"# Sweep report: {out}", "", f"{len(rows)} runs; lanes: {', '.join(sorted({r['lane'] for r in rows}))}.",
             "Columns and their definitions: docs/sweep.md. Smoothness is the mean absolute yaw rate (deg/s).", ""]
    if rows:
        lines += table(rows, avoiders, families) + [""]
        lines += [f"![{n}]({n})" for n in _figures(rows, avoiders, families, out)] + [""]
        lines += ["## Worst runs", "",
                  "| run | avoider | family | verdict | min clearance (m) | path/plan | loops | figure |",
                  "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        picked = [r for a in avoiders if a != "none" for r in worst([x for x in rows if x["avoider"] == a])]
        for i, r in enumerate(picked, start=1):
            fig = _worst_figure(r, out, i)
            lines.append(f"| {r['case']} | {r['avoider']} | {r['family']} | {_why(r)} "
                         f"| {_f(number(r, 'min_clearance_m'))} | {_f(number(r, 'path_ratio'))} | {r.get('loops', '')} "
                         f"| {f'![{fig}]({fig})' if fig else '-'} |")  # fmt: skip
        lines += ["", "Reproduce one: `ruav-sim SCENARIO --avoider NAME` (the case files are in cases/)."]
        errors = [r for r in rows if r.get("error")]
        if errors:
            lines += ["", "## Errors", "", "| run | avoider | error |", "|---|---|---|"]
            lines += [f"| {r['case']} | {r['avoider']} | {r['error']} |" for r in errors]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _worst_figure(r: dict, out: Path, i: int) -> str | None:
    track = out / "runs" / f"{r['case']}__{r['avoider']}.npz"
    if not track.exists() or not r.get("scenario"):
        return None
    try:
        scenario = load_scenario(r["scenario"])
    except ScenarioError:
        return None
    with np.load(track) as data:
        truth = {k: data[k].astype(float) for k in data.files}
    name = f"worst_{i}.png"
    trajectories(truth, replace(scenario, name=f"{r['case']} with {r['avoider']}"), out / name)
    plt.close("all")
    return name


if __name__ == "__main__":
    print(write_report(Path(sys.argv[1])))
