"""Divergence detection (fcc.estimation.innovation): the FCC starved of sensor samples as a loaded machine starves
it, and estimates pushed off the truth by hand; the checks detect, reset and recover, and the failsafe holds then
lands when the estimate cannot be trusted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcc.commander import CommandResult, FlightMode
from fcc.estimation.attitude import quat_multiply
from fcc.estimation.innovation import Trust
from fcc.severity import Severity
from plant.scenario import default_scenario
from tests.fcc.test_closed_loop import square_mission
from tests.flight_harness import InProcessFlight, StarvedFlight

# The starved square must end within this of where the FCC believes it is, and never be further off than WORST.
FINAL_GAP_M = 1.5
WORST_GAP_M = 6.0


def test_starved_fcc_flies_the_square_and_ends_where_it_believes() -> None:
    """Bursts of 50-600 ms, three a second, half the samples of each lost: before the checks (and before gaps up
    to 1 s were integrated rather than restarting the attitude from a thrust-reading accelerometer) this flight
    went 1.4 km away."""
    f = StarvedFlight(default_scenario(1), seed=11, starve_seed=7)
    fc = f.fcs[1]
    f.arm_when_ready(1)
    fc.commander.set_mission(square_mission(f))
    assert fc.commander.start_mission() == CommandResult.ACCEPTED
    landed = f.run_until(lambda: not fc.commander.armed, timeout_s=200.0)
    rec = f.records[1].arrays()
    gap = np.linalg.norm(rec["est_ned"] - rec["truth_ned"], axis=1)
    c = fc.estimator.divergence.counters
    print(f"\n  starved: {f.bursts} bursts, {f.samples_late} samples late, {f.samples_dropped} lost; divergences "
          f"detected {c.resets} recovered {c.recovered} untrusted {c.untrusted}; worst gap {gap.max():.2f} m, "
          f"final {gap[-1]:.2f} m")  # fmt: skip
    assert f.bursts > 50 and f.samples_dropped > 2000, "the FCC was starved"
    assert landed, [e.text for e in fc.commander.events]
    assert gap[-1] < FINAL_GAP_M
    assert gap.max() < WORST_GAP_M
    assert np.hypot(*f.truth(1).position_ned_m[:2]) < 3.0, "landed at the square's start"
    # each divergence detected is either recovered (2 s of passing checks after its reset) or handed to the
    # estimate failsafe (untrusted: HOLD, then LAND); none is left to fly on unnoticed
    assert c.recovered + c.untrusted >= c.resets, "every divergence detected was recovered or handed to the failsafe"


@pytest.fixture
def hover() -> InProcessFlight:
    f = InProcessFlight(default_scenario(1), seed=3)
    fc = f.fcs[1]
    f.arm_when_ready(1)
    assert fc.commander.takeoff(10.0) == CommandResult.ACCEPTED
    assert f.run_until(lambda: fc.mode == FlightMode.HOLD, timeout_s=30.0)
    f.run_for(3.0)
    return f


def _reset_within(f: InProcessFlight, why: str, timeout_s: float) -> float:
    est = f.fcs[1].estimator
    before, t0 = est.divergence.counters.resets, f.sim.time_s
    assert f.run_until(lambda: est.divergence.counters.resets > before, timeout_s), f"no {why} reset"
    assert est.divergence.last_reset_why == why
    return f.sim.time_s - t0


def test_height_believed_on_the_ground_is_reset_to_the_baro(hover: InProcessFlight) -> None:
    f, est = hover, hover.fcs[1].estimator
    est.nav.position_ned_m[2] += 10.5  # the fly-away's belief: on the ground while flying at 10 m
    took_s = _reset_within(f, "baro", 2.0)
    assert took_s == pytest.approx(est.config.gates.reset_after_s, abs=0.05)
    assert -f.truth(1).position_ned_m[2] > 7.0, "it never came near the ground"
    f.run_for(3.0)
    assert abs(est.nav.position_ned_m[2] - f.truth(1).position_ned_m[2]) < 0.5
    assert est.divergence.counters.recovered == 1 and est.trust == Trust.TRUSTED


def test_position_off_by_30_m_is_reset_to_gps(hover: InProcessFlight) -> None:
    f, est = hover, hover.fcs[1].estimator
    est.nav.position_ned_m[0] += 30.0
    took_s = _reset_within(f, "GPS position", 2.0)
    assert took_s < est.config.gates.reset_after_s + 0.2
    f.run_for(3.0)
    assert abs(f.estimate_in_plant_frame(1)[0] - f.truth(1).position_ned_m[0]) < 1.0
    assert np.hypot(*f.truth(1).position_ned_m[:2]) < 10.0, "the false belief did not fly it away"


def _false_roll(f: InProcessFlight, deg: float) -> None:
    est = f.fcs[1].estimator
    h = math.radians(deg) / 2.0
    est.attitude.q = quat_multiply(est.attitude.q, (math.cos(h), math.sin(h), 0.0, 0.0))


def _roll_error_deg(f: InProcessFlight) -> float:
    rec = f.records[1].arrays()
    return float(np.degrees(rec["est_euler"][-1, 0] - rec["truth_euler"][-1, 0]))


def test_attitude_tilted_40_deg_is_realigned(hover: InProcessFlight) -> None:
    """Since the accelerometer is compared with GPS over the same delayed intervals the filter itself takes 40 deg
    out within two seconds, hovering or not (it used to need the tilt check's reset: 35 deg left after 1.6 s)."""
    f = hover
    _false_roll(f, 40.0)
    f.run_for(2.0)
    assert abs(_roll_error_deg(f)) < 10.0
    f.run_for(6.0)
    rec = f.records[1].arrays()
    roll_err = np.degrees(rec["est_euler"][-250:, 0] - rec["truth_euler"][-250:, 0])
    print(f"\n  roll error after the realignment: {np.abs(roll_err).max():.1f} deg")
    assert np.abs(roll_err).max() < 3.0
    assert f.run_until(lambda: np.hypot(*f.truth(1).position_ned_m[:2]) < 2.0, 20.0), "back over the hold point"


def test_attitude_tilted_90_deg_is_reset_by_the_tilt_check(hover: InProcessFlight) -> None:
    """Beyond what the filter corrects in a second, the tilt check resets roll and pitch to the GPS's (the
    velocity the false tilt integrates may be reset first)."""
    est = hover.fcs[1].estimator
    _false_roll(hover, 90.0)
    assert hover.run_until(lambda: est.divergence.last_reset_why == "tilt", 2.0), "no tilt reset"
    assert abs(_roll_error_deg(hover)) < 20.0


def test_repeated_divergence_holds_then_lands_with_statustext(hover: InProcessFlight) -> None:
    f = hover
    fc = f.fcs[1]
    est = fc.estimator
    fc.commander.set_mode(FlightMode.RTL)
    for _ in range(est.config.gates.untrusted_resets):
        est.nav.position_ned_m[2] += 8.0
        _reset_within(f, "baro", 2.0)
    assert est.trust == Trust.UNTRUSTED
    f.step()
    assert fc.mode == FlightMode.HOLD
    events = list(fc.commander.events)
    assert any(e.text == "Estimate diverged: holding" and e.severity == Severity.CRITICAL for e in events)
    assert f.run_until(lambda: fc.mode == FlightMode.LAND, fc.commander.params.estimate_hold_s + 0.1)
    assert any(e.text == "Estimate not recovered: landing" for e in fc.commander.events)
    assert f.run_until(lambda: not fc.commander.armed, 30.0), "landed and disarmed"
