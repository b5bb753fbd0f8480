"""Flight cards in wind (issue 14), in one process: the FCC is never told the wind and holds up.

The hover card flies on noiseless sensors: the GPS error model alone wanders the truth about 1 m from the
estimate in calm air (sigma 0.4 m per axis, 30 s correlation), so on real sensors a 1 m bound would measure the
GPS, not the wind. The square and the take-off/landing cards fly on the default (noisy) sensors.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fcc.commander import CommandResult, FlightMode
from plant.scenario import Scenario, default_scenario
from plant.sensors import SensorParams
from plant.wind import WindConfig
from tests.fcc.test_closed_loop import SQUARE, square_mission
from tests.flight_harness import InProcessFlight, cross_track_m


def windy(speed_m_s: float, from_deg: float, turbulence: str = "none") -> Scenario:
    s = default_scenario(1)
    return replace(s, world=replace(s.world, wind=WindConfig(speed_m_s, from_deg, turbulence)))


def test_hover_60_s_in_5_m_s_wind_with_light_turbulence() -> None:
    f = InProcessFlight(windy(5.0, 270.0, "light"), seed=3, sensor_params=SensorParams.noiseless())
    fc = f.fcs[1]
    f.arm_when_ready(1)
    start_ne = np.array(f.truth(1).position_ned_m[:2])
    assert fc.commander.takeoff(10.0) == CommandResult.ACCEPTED
    assert f.run_until(lambda: fc.mode == FlightMode.HOLD, timeout_s=40.0), "take-off never completed"
    f.run_for(5.0)
    first = len(f.records[1].t_s)
    f.run_for(60.0)
    truth = f.records[1].arrays()["truth_ned"][first:]
    horizontal = np.linalg.norm(truth[:, :2] - start_ne, axis=1)  # the hold point is the take-off point
    vertical = np.abs(-truth[:, 2] - 10.0)
    print(f"\n  hover in 5 m/s + light: max horizontal {horizontal.max():.2f} m (RMS "
          f"{np.sqrt(np.mean(horizontal**2)):.2f}), max vertical {vertical.max():.2f} m")  # fmt: skip
    assert horizontal.max() < 1.0
    assert vertical.max() < 0.5
    assert fc.mode == FlightMode.HOLD and fc.commander.armed


@pytest.fixture(scope="module")
def windy_square() -> InProcessFlight:
    f = InProcessFlight(windy(5.0, 270.0), seed=11)
    fc = f.fcs[1]
    f.arm_when_ready(1)
    fc.commander.set_mission(square_mission(f))
    assert fc.commander.start_mission() == CommandResult.ACCEPTED
    landed = f.run_until(lambda: not fc.commander.armed, timeout_s=200.0)
    assert landed, f"still {fc.mode.name} after 200 s: {[e.text for e in fc.commander.events]}"
    return f


def test_square_in_5_m_s_wind(windy_square: InProcessFlight) -> None:
    f = windy_square
    fc = f.fcs[1]
    assert list(fc.commander.sequencer.reached) == [0, 1, 2, 3, 4, 5], "take-off, four corners, land"
    rec = f.records[1].arrays()
    ne, height = rec["truth_ned"][:, :2], -rec["truth_ned"][:, 2]
    for n, e in SQUARE:
        closest = np.min(np.hypot(ne[:, 0] - n, ne[:, 1] - e))
        assert closest < fc.commander.params.acceptance_radius_m, f"corner ({n}, {e}) missed by {closest:.2f} m"
    legs = list(zip([(0.0, 0.0), *SQUARE[:-1]], SQUARE, strict=True))
    flying = (height > 8.0) & (np.hypot(ne[:, 0], ne[:, 1]) > 1.0)
    first, last = np.argmax(flying), len(flying) - np.argmax(flying[::-1]) - 1
    xt = np.min(np.stack([cross_track_m(ne[first:last], a, b) for a, b in legs]), axis=0)
    rms = float(np.sqrt(np.mean(xt**2)))
    print(f"\n  square in 5 m/s from 270: RMS cross-track {rms:.2f} m, max {xt.max():.2f} m")
    assert rms < 1.5


def test_take_off_and_land_in_8_m_s_wind() -> None:
    """No tip-over (roll and pitch within 15 deg below 2 m), touchdown slower than 1 m/s, landed upright."""
    f = InProcessFlight(windy(8.0, 270.0), seed=5)
    fc = f.fcs[1]
    v = f.sim.vehicles[0]
    f.arm_when_ready(1)
    low_tilt: list[float] = []
    touchdown: list[tuple[float, float, float]] = []
    prev = [v.state]

    def watch() -> None:
        s = v.state
        if -s.position_ned_m[2] < 2.0 and f.records[1].truth_euler:
            roll, pitch, _ = f.records[1].truth_euler[-1]
            low_tilt.append(max(abs(roll), abs(pitch)))
        if not prev[0].on_ground and s.on_ground:
            touchdown.append(prev[0].velocity_ned_m_s)
        prev[0] = s

    assert fc.commander.takeoff(10.0) == CommandResult.ACCEPTED
    assert f.run_until(lambda: watch() or fc.mode == FlightMode.HOLD, timeout_s=40.0)
    f.run_for(5.0)
    prev[0] = v.state
    assert fc.commander.set_mode(FlightMode.LAND) == CommandResult.ACCEPTED
    assert f.run_until(lambda: watch() or not fc.commander.armed, timeout_s=60.0), "never landed and disarmed"
    assert len(touchdown) == 1, "one touchdown, no bounce"
    vd = touchdown[0][2]
    print(f"\n  8 m/s from 270: touchdown {vd:.2f} m/s down, max tilt below 2 m {np.degrees(max(low_tilt)):.1f} deg")
    assert 0.0 < vd < 1.0
    assert np.degrees(max(low_tilt)) < 15.0
    assert v.state.on_ground and np.hypot(*v.state.position_ned_m[:2]) < 3.0
