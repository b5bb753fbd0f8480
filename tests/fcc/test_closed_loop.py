"""The FCC flying the plant in one process (no ptys): the flight cards of the FCC issue, on simulated time."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from fcc.commander import CommandResult, FlightMode
from plant.scenario import default_scenario
from tests.flight_harness import InProcessFlight, cross_track_m, wrap_deg

SQUARE = [(40.0, 0.0), (40.0, 40.0), (0.0, 40.0), (0.0, 0.0)]
WORST_YAW_DEG = 3.0  # 2.35 with the matched comparison, 4.26 without (docs/fcc.md)


def square_mission(f: InProcessFlight) -> tuple:
    items = [f.waypoint(0, 0.0, 0.0, 10.0, mavlink.MAV_CMD_NAV_TAKEOFF)]
    items += [f.waypoint(i + 1, n, e, 10.0) for i, (n, e) in enumerate(SQUARE)]
    items.append(f.waypoint(len(items), 0.0, 0.0, 0.0, mavlink.MAV_CMD_NAV_LAND))
    return tuple(items)


@pytest.fixture(scope="module")
def square_flight() -> InProcessFlight:
    """One flight shared by the square's cards: take off, fly the 40 m square at 5 m/s, land, disarm."""
    f = InProcessFlight(default_scenario(1), seed=11)
    fc = f.fcs[1]
    f.arm_when_ready(1)
    fc.commander.set_mission(square_mission(f))
    assert fc.commander.start_mission() is CommandResult.ACCEPTED
    landed = f.run_until(lambda: not fc.commander.armed, timeout_s=150.0)
    assert landed, f"still {fc.mode.name} after 150 s: {[e.text for e in fc.commander.events]}"
    return f


def test_take_off_to_10_m_and_hold_for_30_s() -> None:
    f = InProcessFlight(default_scenario(1), seed=3)
    fc = f.fcs[1]
    f.arm_when_ready(1)
    assert fc.commander.takeoff(10.0) is CommandResult.ACCEPTED
    assert f.run_until(lambda: fc.mode == FlightMode.HOLD, timeout_s=30.0), "take-off never completed"
    f.run_for(3.0)  # settle after the climb
    start = len(f.records[1].t_s)
    f.run_for(30.0)
    truth = f.records[1].arrays()["truth_ned"][start:]
    height_error = np.abs(-truth[:, 2] - 10.0)
    drift = np.linalg.norm(truth[:, :2] - truth[0, :2], axis=1)
    print(f"\n  hold: max height error {height_error.max():.3f} m, max horizontal drift {drift.max():.2f} m")
    assert height_error.max() < 0.5
    assert drift.max() < 2.0, "position hold keeps it near the take-off point (GPS error wanders ~0.4 m)"
    assert fc.commander.armed and fc.mode == FlightMode.HOLD
    assert not fc.nav.on_ground, "a steady hover is still, but not landed"
    assert fc.commander.disarm() is CommandResult.DENIED, "no disarm in flight without force"
    assert fc.commander.armed


def test_square_every_corner_reached(square_flight: InProcessFlight) -> None:
    f = square_flight
    fc = f.fcs[1]
    assert list(fc.commander.sequencer.reached) == [0, 1, 2, 3, 4, 5], "take-off, four corners, land"
    truth = f.records[1].arrays()["truth_ned"]
    for n, e in SQUARE:
        closest = np.min(np.hypot(truth[:, 0] - n, truth[:, 1] - e))
        assert closest < fc.commander.params.acceptance_radius_m, f"corner ({n}, {e}) missed by {closest:.2f} m"


def test_square_cross_track_rms_under_1_m(square_flight: InProcessFlight) -> None:
    rec = square_flight.records[1].arrays()
    ne = rec["truth_ned"][:, :2]
    height = -rec["truth_ned"][:, 2]
    legs = list(zip([(0.0, 0.0), *SQUARE[:-1]], SQUARE, strict=True))
    # from the first metre of the first leg to the last corner, at cruise height
    flying = (height > 8.0) & (np.hypot(ne[:, 0], ne[:, 1]) > 1.0)
    first, last = np.argmax(flying), len(flying) - np.argmax(flying[::-1]) - 1
    window = ne[first:last]
    xt = np.min(np.stack([cross_track_m(window, a, b) for a, b in legs]), axis=0)
    rms = float(np.sqrt(np.mean(xt**2)))
    speed = np.hypot(*np.gradient(window, rec["t_s"][first:last], axis=0).T)
    print(f"\n  square: RMS cross-track {rms:.2f} m, max {xt.max():.2f} m, top speed {speed.max():.1f} m/s")
    assert rms < 1.0
    assert speed.max() == pytest.approx(5.0, abs=0.75), "flown at the commanded 5 m/s"


def test_square_ends_landed_and_disarmed(square_flight: InProcessFlight) -> None:
    f = square_flight
    state = f.truth(1)
    assert state.on_ground and not f.fcs[1].commander.armed
    assert np.hypot(*state.position_ned_m[:2]) < 2.0, "landed where the LAND item said"
    texts = [e.text for e in f.fcs[1].commander.events]
    assert "Landed: disarmed" in texts


def test_estimator_errors_against_the_truth(square_flight: InProcessFlight) -> None:
    rec = square_flight.records[1].arrays()
    air = rec["airborne"]
    att_err = wrap_deg(np.degrees(rec["est_euler"][air] - rec["truth_euler"][air]))
    att_rms = np.sqrt(np.mean(att_err**2, axis=0))
    pos_err = rec["est_ned"][air] - rec["truth_ned"][air]
    pos_rms = np.sqrt(np.mean(np.sum(pos_err**2, axis=1)))
    worst = np.abs(att_err).max(axis=0)
    print(f"\n  estimator RMS: roll/pitch/yaw {np.round(att_rms, 2)} deg, worst {np.round(worst, 2)} deg, "
          f"position {pos_rms:.2f} m")  # fmt: skip
    assert np.all(att_rms < 2.0)
    assert pos_rms < 1.0
    # the accelerometer compared with GPS over the same delayed intervals keeps the tilt, and so the heading the
    # magnetometer reads through it, right in the turns (docs/fcc.md, "Attitude in turns")
    assert worst[2] < WORST_YAW_DEG


def test_same_seed_same_trajectory_other_seed_another() -> None:
    def fly(seed: int) -> np.ndarray:
        f = InProcessFlight(default_scenario(1), seed=seed)
        f.arm_when_ready(1)
        f.fcs[1].commander.takeoff(5.0)
        f.run_for(8.0)
        return f.records[1].arrays()["truth_ned"]

    a, b, c = fly(5), fly(5), fly(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
