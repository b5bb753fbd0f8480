"""Every shipped scenario, flown as on the bench: ruav-sim starts the plant and one FCC per vehicle as processes
over ptys and plays the ground station over UDP. Lockstep runs depend on the seed alone, so these are exact.
With the steering behaviours off the same scenarios collide: the avoidance is what keeps them apart."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from plant.scenario import load_scenario
from tests.flight_harness import fly_scenario

pytestmark = pytest.mark.hil

# The 16-RUAV swap (tools/bench_scale.py's largest circle) is the capacity bench's scenario: one run takes several
# minutes of wall time on two cores, and how well 16 RUAVs avoid one another at the centre is an open question of
# the avoidance, so it is flown by the bench and reported there, not held to zero collisions here.
BENCH_ONLY = {"sixteen_swap"}
SCENARIOS = sorted(p for p in Path(__file__).resolve().parent.parent.joinpath("scenarios").glob("*.toml")
                   if p.stem not in BENCH_ONLY)  # fmt: skip
SAFETY_MARGIN_M = 1.0  # docs/cli.md: ruav-sim's margin


def _default_only(names: set[str]) -> list:
    """Every scenario, those not in ``names`` marked slow: the default run (CI) flies the main job's scenario and
    one collision check, ``pytest -m slow`` (or ``-m hil``) the rest; each takes a minute or two on two cores."""
    return [pytest.param(p, marks=() if p.stem in names else pytest.mark.slow, id=p.stem) for p in SCENARIOS]


@pytest.mark.parametrize("scenario", _default_only({"paper_case3"}))
def test_scenario_flies_clear_and_completes(scenario: Path, tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "ruav_sim", str(scenario), "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=900)  # fmt: skip
    assert "Traceback" not in out.stderr, out.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["collisions"] == 0, out.stdout
    for v in summary["vehicles"]:
        assert v["mission_complete"], f"veh{v['sysid']}: {out.stdout[-2000:]}"
        assert v["collisions"] == 0
        assert v["min_clearance_m"] is not None and v["min_clearance_m"] >= SAFETY_MARGIN_M, v
        assert v["path_length_m"] >= 0.95 * v["planned_length_m"], "it flew the mission, not a shortcut"
    assert out.returncode == 0, out.stderr
    for name in ("trajectories.png", "time_series.png", "truth.npz", "veh1.tlog"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.parametrize("scenario", _default_only({"paper_case1"}))
def test_without_avoidance_the_scenario_collides(scenario: Path) -> None:
    f = fly_scenario(load_scenario(scenario), avoidance=False)
    assert f.sim.clearance.summary().collisions > 0, "avoidance is what keeps these scenarios apart"
