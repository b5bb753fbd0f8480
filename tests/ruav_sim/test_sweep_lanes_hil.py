"""The two lanes of ruav-sweep agree: the same short cases flown in-process and through ruav-sim's processes over
ptys (--hil) give the same verdicts, and minimum clearances within LANE_TOLERANCE_M."""

from __future__ import annotations

from pathlib import Path

import pytest

from ruav_sim.sweep import Job, run_job

pytestmark = pytest.mark.hil

CASES = Path(__file__).resolve().parent / "cases"
# The HIL lane's sensors reach the FCC through MAVLink's fields (float32, degE7, mm), and its mission and fence
# through the mission protocol: the same flight to within this.
LANE_TOLERANCE_M = 0.3


@pytest.mark.parametrize(("case", "avoider"), [("pair", "steering"), ("post", "none"),
                                               pytest.param("pair", "none", marks=pytest.mark.slow),
                                               pytest.param("post", "steering", marks=pytest.mark.slow)])
def test_in_process_and_hil_lanes_agree(case: str, avoider: str) -> None:
    path = str(CASES / f"{case}.toml")
    fast = run_job(Job(case, "given", path, avoider))
    hil = run_job(Job(case, "given", path, avoider, hil=True))
    assert fast["error"] == "" and hil["error"] == "", (fast["error"], hil["error"])
    print(f"{case} {avoider}: min clearance in-process {fast['min_clearance_m']:.3f} m,",
          f"hil {hil['min_clearance_m']:.3f} m")
    assert (fast["lane"], hil["lane"]) == ("inprocess", "hil")
    assert fast["success"] == hil["success"]
    assert (fast["collisions"] > 0) == (hil["collisions"] > 0)
    assert abs(fast["min_clearance_m"] - hil["min_clearance_m"]) <= LANE_TOLERANCE_M, (fast, hil)
    assert abs(fast["path_ratio"] - hil["path_ratio"]) < 0.1
