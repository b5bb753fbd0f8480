"""The links fuzzed (tools/mavfuzz.py): 20,000 frames per port (the FCC's UDP GCS port, its HIL line) and mode
(signing on, off), against a real ruav-fcc process; after each batch of 2,000 the FCC is asked, through the gcs
library, for its mode, arming, mission, fence and every parameter. Process-level, so hil-marked (about 25 s per
GCS run and 60 s per HIL run on the shared 2-core machine)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.hil
ROOT = Path(__file__).resolve().parents[1]
FRAMES = 20_000


def load_mavfuzz():
    spec = importlib.util.spec_from_file_location("mavfuzz", ROOT / "tools" / "mavfuzz.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["mavfuzz"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


mavfuzz = load_mavfuzz()


def test_fuzzer_is_seeded_and_covers_the_dialect() -> None:
    a, b = mavfuzz.MavFuzzer(5), mavfuzz.MavFuzzer(5)
    frames = list(a.frames(3000))
    assert frames == list(b.frames(3000)), "one seed, one sequence"
    assert frames != list(mavfuzz.MavFuzzer(6).frames(3000))
    assert all(a.kinds[k] > 100 for k in ("garbage", "truncated", "flipped")) and a.kinds["well_framed"] > 1500
    assert all(a.well_framed(cls) for cls in mavfuzz.MESSAGE_CLASSES), "every type of the dialect packs"
    assert len(mavfuzz.MESSAGE_CLASSES) > 200


@pytest.mark.parametrize("port,signing", [("gcs", True), ("gcs", False), ("hil", False), ("hil", True)])
def test_fuzzed_fcc_stays_up_and_keeps_its_state(tmp_path: Path, port: str, signing: bool) -> None:
    r = mavfuzz.fuzz_campaign(port, FRAMES, seed=1, tmp=tmp_path, signing=signing)
    print(f"\n  {r.line()}; unanswered steps {r.steps_unanswered}\n  {r.fcc_summary}")
    assert r.sent == FRAMES and r.batches == FRAMES // 2000
    assert r.crashes == 0 and r.hangs == 0, r.problems
    assert r.non_finite_estimates == 0 and r.params_out_of_range == 0, r.problems
    if signing or port == "hil":
        assert r.state_changes == 0, r.problems  # unsigned frames are refused; the HIL line carries no commands
    assert "Traceback" not in "".join(r.problems), r.problems
