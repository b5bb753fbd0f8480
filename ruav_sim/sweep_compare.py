"""Two sweeps of the same cases side by side, paired run by run: what a change bought and what it cost.

    ruav-sweep-compare BEFORE/results.csv AFTER/results.csv [--runs]

Runs are paired by (case, avoider, lane); only the pairs both files hold (without an error) are counted, so a
sweep still under way, or one over a subset of the cases (``ruav-sweep --scenarios``), compares on what it has.
Per family, and for all: successes, runs with a collision, successful runs below 1 m of clearance, looped runs
among <= 4 RUAVs (issue 12's figures), mean path/plan (and over the 8- and 16-RUAV runs) and mean clearance.
``--runs`` lists the pairs where either side failed, went below 1 m or looped, or the path moved by more than
0.15 x the plan. Every docs/sweep.md figure marked "paired" comes from this comparison.

A run flown twice on the same code flies the same (the sweep is deterministic per case); on different code
nearly every run flies differently, and single runs swing both ways: judge a change on the counts of a whole
family, not on one case.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from ruav_sim.sweep_report import number, read_rows

FAMILIES = ("static-known", "static-sensed", "crossing", "movers", "mixed")
CLEARANCE_GOAL_M = 1.0  # issue 12: every successful run keeps at least this
LOOPS_UP_TO = 4  # ... and none loops with this many RUAVs or fewer
SWAP_FROM = 8  # the 8- and 16-RUAV swaps get their own path figure
PATH_MOVED = 0.15  # --runs: a path/plan change this large is listed


class CompareError(Exception):
    """A results file that cannot be compared (missing, not a sweep's CSV)."""


Key = tuple[str, str, str]


@dataclass(frozen=True, slots=True)
class Figures:
    """One side's figures over a set of paired runs."""

    runs: int
    successes: int
    collision_runs: int
    below_goal: int  # successful runs below CLEARANCE_GOAL_M
    looped_small: int  # runs with <= LOOPS_UP_TO RUAVs that looped
    path_ratio: float  # mean flown/planned
    swap_path_ratio: float  # the same over runs with >= SWAP_FROM RUAVs (nan: none)
    clearance_m: float  # mean minimum clearance


def load(path: Path) -> dict[Key, dict]:
    """The runs of a results.csv without an error, by (case, avoider, lane)."""
    try:
        rows = read_rows(path)
    except OSError as e:
        raise CompareError(f"{path}: {e.strerror or e}") from e
    except (csv.Error, UnicodeDecodeError) as e:
        raise CompareError(f"{path}: not a CSV file ({e})") from e
    need = {"case", "avoider", "lane", "success", "min_clearance_m", "path_ratio", "vehicles"}
    if rows and not need <= set(rows[0]):
        raise CompareError(f"{path}: not a ruav-sweep results.csv (missing {', '.join(sorted(need - set(rows[0])))})")
    return {(r["case"], r["avoider"], r["lane"]): r for r in rows if not r.get("error")}


def family(key: Key) -> str:
    """The generated family of a case (its name up to the seed: ``crossing-s100-00002`` -> crossing)."""
    return key[0].rsplit("-s", 1)[0]


def _bad(r: dict) -> bool:
    return not number(r, "success") or _below(r) or _looped(r)


def _below(r: dict) -> bool:
    return bool(number(r, "success")) and number(r, "min_clearance_m") < CLEARANCE_GOAL_M


def _looped(r: dict) -> bool:
    return number(r, "vehicles") <= LOOPS_UP_TO and number(r, "loops") > 0


def _mean(xs: list[float]) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return sum(xs) / len(xs) if xs else math.nan


def figures(rows: list[dict]) -> Figures:
    swaps = [r for r in rows if number(r, "vehicles") >= SWAP_FROM]
    return Figures(
        runs=len(rows),
        successes=sum(bool(number(r, "success")) for r in rows),
        collision_runs=sum(number(r, "collisions") > 0 for r in rows),
        below_goal=sum(_below(r) for r in rows),
        looped_small=sum(_looped(r) for r in rows),
        path_ratio=_mean([number(r, "path_ratio") for r in rows]),
        swap_path_ratio=_mean([number(r, "path_ratio") for r in swaps]),
        clearance_m=_mean([number(r, "min_clearance_m") for r in rows]),
    )


def compare(before: dict[Key, dict], after: dict[Key, dict]) -> list[tuple[str, Figures, Figures]]:
    """(family, before's figures, after's) over the pairs, per family present and for all."""
    common = sorted(set(before) & set(after))
    names = [f for f in FAMILIES if any(family(k) == f for k in common)]
    names += sorted({family(k) for k in common} - set(FAMILIES))
    out = []
    for name in [*names, "all"]:
        keys = [k for k in common if name == "all" or family(k) == name]
        out.append((name, figures([before[k] for k in keys]), figures([after[k] for k in keys])))
    return out


def changed_runs(before: dict[Key, dict], after: dict[Key, dict]) -> list[str]:
    """The pairs worth a look: either side failed, went below the goal or looped, or the path moved a lot."""
    lines = []
    for k in sorted(set(before) & set(after)):
        a, b = before[k], after[k]
        moved = abs(number(a, "path_ratio") - number(b, "path_ratio")) > PATH_MOVED
        if _bad(a) or _bad(b) or moved:
            lines.append(f"{k[0]} ({k[1]}, {k[2]}): "
                         f"success {_arrow(number(a, 'success'), number(b, 'success'), '.0f')}, "
                         f"clearance {_arrow(number(a, 'min_clearance_m'), number(b, 'min_clearance_m'), '.2f')} m, "
                         f"path {_arrow(number(a, 'path_ratio'), number(b, 'path_ratio'), '.2f')}, "
                         f"loops {_arrow(number(a, 'loops'), number(b, 'loops'), '.0f')}")  # fmt: skip
    return lines


def _arrow(a: float, b: float, fmt: str) -> str:
    def one(x: float) -> str:
        return "-" if not math.isfinite(x) else format(x, fmt)

    return f"{one(a)} -> {one(b)}"


def table(rows: list[tuple[str, Figures, Figures]]) -> list[str]:
    out = ["| family | pairs | successes | collision runs | successes < 1 m | looped, <= 4 RUAVs | path/plan "
           "| 8-16 RUAVs path/plan | clearance mean (m) |", "|" + "---|" * 9]  # fmt: skip
    for name, a, b in rows:
        out.append(f"| {name} | {a.runs} | {a.successes} -> {b.successes} | {a.collision_runs} -> {b.collision_runs} "
                   f"| {a.below_goal} -> {b.below_goal} | {a.looped_small} -> {b.looped_small} "
                   f"| {_arrow(a.path_ratio, b.path_ratio, '.3f')} "
                   f"| {_arrow(a.swap_path_ratio, b.swap_path_ratio, '.3f')} "
                   f"| {_arrow(a.clearance_m, b.clearance_m, '.2f')} |")  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="ruav-sweep-compare", description=__doc__.split("\n")[0])
    ap.add_argument("before", type=Path, help="the reference sweep's results.csv")
    ap.add_argument("after", type=Path, help="the changed sweep's results.csv")
    ap.add_argument("--runs", action="store_true", help="list the pairs worth a look")
    args = ap.parse_args(argv)
    try:
        before, after = load(args.before), load(args.after)
    except CompareError as e:
        print(f"sweep_compare: {e}", file=sys.stderr)
        return 2
    pairs = len(set(before) & set(after))
    if not pairs:
        print(f"sweep_compare: no run in both files ({len(before)} and {len(after)} runs: same cases, avoider "
              "and lane?)", file=sys.stderr)  # fmt: skip
        return 1
    print(f"{pairs} paired runs ({len(before)} in {args.before}, {len(after)} in {args.after})")
    print("\n".join(table(compare(before, after))))
    if args.runs:
        print("\n".join(["", *changed_runs(before, after)]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
