"""Lockstep runs of several RUAVs depend on the seed alone: two ruav-sim runs of the paper's third case, flown at
the same time (so each loads the machine for the other), give identical truth logs.

Before the FCC forgot the freewheeling run at the plant's restart, such runs parted at t = 12.344 s, when both
RUAVs left the take-off for their first leg (docs/scale.md)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from plant.truth_log import COLUMNS, load_truth_log

pytestmark = pytest.mark.hil

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper_case3.toml"


def test_two_runs_of_two_ruavs_have_identical_truth_logs(tmp_path: Path) -> None:
    outs = [tmp_path / "a", tmp_path / "b"]
    procs = [subprocess.Popen([sys.executable, "-m", "ruav_sim", str(SCENARIO), "--out", str(out), "--duration-s",
                               "22"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for out in outs]  # fmt: skip
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert "Traceback" not in err, err
    a, b = (load_truth_log(out / "truth.npz") for out in outs)
    n = min(len(a["time_s"]), len(b["time_s"]))
    assert a["time_s"][n - 1] >= 20.0, "both runs went past the legs' start"
    assert set(a["sysid"][:n].tolist()) == {1.0, 2.0}
    for name in COLUMNS:
        diff = np.flatnonzero(a[name][:n] != b[name][:n])
        assert not diff.size, f"{name} parts at t = {a['time_s'][diff[0]]:.3f} s"
