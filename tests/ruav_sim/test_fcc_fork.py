"""An FCC forked from the fork server (ruav_sim.fcc_fork) runs ``ruav-fcc`` with its arguments: its output in its
log, its exit status as the process's, as ``python -m fcc`` with the same arguments gives them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ruav_sim.fcc_fork import ForkedFcc, fork_available


def test_a_forked_fcc_says_and_exits_as_ruav_fcc_does(tmp_path: Path) -> None:
    argv = ["--hil", str(tmp_path / "no-such-line"), "--sysid", "3"]
    env = {"OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}
    assert fork_available()
    forked = ForkedFcc(argv, tmp_path / "fcc3.log", env)
    assert forked.wait(timeout=120) == 2
    assert forked.poll() == 2
    ref = subprocess.run([sys.executable, "-m", "fcc", *argv], capture_output=True, text=True, timeout=120)
    assert ref.returncode == 2
    said = (tmp_path / "fcc3.log").read_text()
    assert said.strip() == (ref.stdout + ref.stderr).strip() and said.startswith("ruav-fcc: ")


def test_a_bad_sysid_is_refused_by_the_forked_fcc_too(tmp_path: Path) -> None:
    forked = ForkedFcc(["--hil", "x", "--sysid", "0"], tmp_path / "fcc.log", {})
    assert forked.wait(timeout=120) == 2
    assert (tmp_path / "fcc.log").read_text() == "ruav-fcc: --sysid 0: must be 1..250\n"
