"""A windy flight over real ptys (issue 14): `ruav-plant --wind 8@270 --turbulence light` and `ruav-fcc`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from plant.truth_log import load_truth_log
from tests.test_fly_hil import Rig

pytestmark = pytest.mark.hil


def test_take_off_hold_land_in_8_m_s_wind_with_light_turbulence_over_ptys(tmp_path: Path) -> None:
    rig = Rig(tmp_path, "--wind", "8@270", "--turbulence", "light", "--seed", "2")
    try:
        rig.arm()
        assert rig.command(22, 0, 0, 0, 0, 0, 0, 10.0) == 0
        rig.wait(lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == 4, 120)  # HOLD: take-off complete
        hold_start = rig.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT", 10).time_boot_ms
        rig.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT" and m.time_boot_ms > hold_start + 23_000, 120)
        assert rig.command(21) == 0  # LAND
        rig.wait(lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & 128, 120)  # disarmed on touchdown
        rig.stop()
    finally:
        rig.kill()
    truth = load_truth_log(rig.truth)
    t, height, ground = truth["time_s"], -truth["down_m"], truth["on_ground"] > 0.5
    hold = (t > hold_start / 1000 + 3.0) & (t < hold_start / 1000 + 23.0)
    assert hold.sum() > 500
    assert np.abs(height[hold] - 10.0).max() < 0.5, "height held within 0.5 m in gusty air"
    horizontal = np.hypot(truth["north_m"][hold], truth["east_m"][hold])
    assert horizontal.max() < 3.0, "held near the take-off point against 8 m/s (GPS wander included)"
    airborne = np.flatnonzero(~ground)
    last_airborne = airborne[-1]
    assert ground[last_airborne + 1 :].all(), "landed once and stayed down"
    # The vertical speed at the last sample in the air, + down: under 1 m/s either way (a gust can leave it rising
    # by a millimetre a second as it settles; the instant of LAND is the wall clock's, so it varies by run).
    assert abs(truth["vd_m_s"][last_airborne]) < 1.0, "touchdown slower than 1 m/s"
    qx, qy = truth["qx"], truth["qy"]
    tilt_deg = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (qx**2 + qy**2), -1.0, 1.0)))
    low = (~ground) & (height < 2.0)
    assert tilt_deg[low].max() < 15.0, "no tip-over near the ground"
    touch_m_s = truth["vd_m_s"][last_airborne]
    print(f"\n  ptys, 8 m/s + light: height error {np.abs(height[hold] - 10.0).max():.2f} m, horizontal "
          f"{horizontal.max():.2f} m, touchdown {touch_m_s:.2f} m/s, tilt below 2 m {tilt_deg[low].max():.1f} deg")
    assert truth["armed"][-1] == 0.0
