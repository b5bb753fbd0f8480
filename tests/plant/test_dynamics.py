"""The custom helicopter model: trim, open-loop hover, control signs, ground contact, input guard, purity."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from plant.dynamics import Dynamics, HeliParams, RotorControls, RotorcraftState, SmallHelicopter, sanitize_controls
from plant.dynamics.trim import INPUT_NAMES, STATE_NAMES, euler_from_quat, hover_trim, linearize

DT_S = 0.004
G = HeliParams().gravity_m_s2


@pytest.fixture(scope="module")
def model() -> SmallHelicopter:
    return SmallHelicopter()


@pytest.fixture(scope="module")
def trim() -> tuple[RotorControls, RotorcraftState]:
    return hover_trim()


def run(model: SmallHelicopter, state: RotorcraftState, controls: RotorControls, duration_s: float) -> RotorcraftState:
    for _ in range(round(duration_s / DT_S)):
        state = model.step(state, controls, DT_S)
    return state


def offset(controls: RotorControls, **deltas: float) -> RotorControls:
    return replace(controls, **{k: getattr(controls, k) + v for k, v in deltas.items()})


def test_model_satisfies_protocol(model: SmallHelicopter) -> None:
    dyn: Dynamics = model
    assert dyn.vehicle_radius_m == pytest.approx(0.775)
    assert HeliParams().vehicle_radius_m == HeliParams().main_rotor_radius_m


def test_hover_trim_is_an_equilibrium(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, state = trim
    for value in (controls.lateral_cyclic, controls.longitudinal_cyclic, controls.tail_pitch, controls.collective):
        assert -1.0 < value < 1.0
    assert not state.on_ground and state.position_ned_m[2] == pytest.approx(-10.0)
    d = model.airborne_derivative(state, controls)
    assert max(abs(v) for v in d[3:6]) < 1e-8  # NED accelerations
    assert max(abs(v) for v in d[10:15]) < 1e-8  # angular accelerations, flapping rates
    roll, pitch, _ = euler_from_quat(state.attitude_q)
    assert abs(roll) < math.radians(10) and abs(pitch) < math.radians(10)  # "small" roll/pitch attitude


def test_hover_thrust_balances_weight(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, state = trim
    loads = model.loads(state, controls)
    weight_n = model.params.mass_kg * G
    download_n = loads.fuselage_force_frd_n[2]  # eq. 11: the wake pushes the fuselage down (~2 % of the weight)
    assert download_n > 0.0
    assert loads.main_rotor_thrust_n == pytest.approx(weight_n + download_n, rel=0.01)
    assert loads.main_rotor_thrust_n == pytest.approx(weight_n, rel=0.03)
    # tail rotor cancels the main-rotor torque
    assert loads.tail_rotor_thrust_n * model.params.tail_arm_m == pytest.approx(loads.main_rotor_torque_n_m, rel=0.01)


def test_open_loop_hover_holds_10_s(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, start = trim
    end = run(model, start, controls, 10.0)
    drift_m = math.dist(end.position_ned_m, start.position_ned_m)
    assert drift_m < 0.5
    assert not end.on_ground


@pytest.mark.parametrize(
    ("delta", "check"),
    [
        ({"collective": 0.1}, lambda s: s.velocity_ned_m_s[2] < -0.05),  # climbs: z_ned rate < 0
        ({"collective": -0.1}, lambda s: s.velocity_ned_m_s[2] > 0.05),
        ({"lateral_cyclic": 0.1}, lambda s: s.body_rates_frd_rad_s[0] > 0.05),  # rolls right
        ({"lateral_cyclic": -0.1}, lambda s: s.body_rates_frd_rad_s[0] < -0.05),
        ({"longitudinal_cyclic": 0.1}, lambda s: s.body_rates_frd_rad_s[1] > 0.05),  # pitches nose up
        ({"longitudinal_cyclic": -0.1}, lambda s: s.body_rates_frd_rad_s[1] < -0.05),
        ({"tail_pitch": 0.1}, lambda s: s.body_rates_frd_rad_s[2] > 0.05),  # yaws right
        ({"tail_pitch": -0.1}, lambda s: s.body_rates_frd_rad_s[2] < -0.05),
    ],
)
def test_control_signs(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState], delta, check) -> None:
    controls, state = trim
    assert check(run(model, state, offset(controls, **delta), 0.2))


def test_more_collective_climbs(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, state = trim
    end = run(model, state, offset(controls, collective=0.1), 1.0)
    assert end.position_ned_m[2] < state.position_ned_m[2] - 0.3


def test_resting_on_ground_stays_put(model: SmallHelicopter) -> None:
    state = RotorcraftState(position_ned_m=(3.0, -2.0, 0.0), attitude_q=(math.cos(0.4), 0.0, 0.0, math.sin(0.4)))
    controls = RotorControls(lateral_cyclic=0.3, longitudinal_cyclic=-0.2, tail_pitch=0.5, collective=-1.0)
    for _ in range(round(10.0 / DT_S)):
        state = model.step(state, controls, DT_S)
        assert state.on_ground
        assert state.position_ned_m == (3.0, -2.0, 0.0)
        assert state.velocity_ned_m_s == (0.0, 0.0, 0.0)
        assert state.body_rates_frd_rad_s == (0.0, 0.0, 0.0)
    assert state.attitude_q == pytest.approx((math.cos(0.4), 0.0, 0.0, math.sin(0.4)), abs=1e-12)  # yaw kept
    assert model.specific_force_frd_m_s2(state, controls) == pytest.approx((0.0, 0.0, -G), abs=1e-12)


def test_ground_at_given_height() -> None:
    model = SmallHelicopter(ground_z_ned_m=-5.0)
    state = RotorcraftState(position_ned_m=(0.0, 0.0, -7.0), on_ground=False)  # 2 m above that ground
    state = run(model, state, RotorControls(), 3.0)
    assert state.on_ground and state.position_ned_m[2] == -5.0 and state.velocity_ned_m_s == (0.0, 0.0, 0.0)


def test_specific_force_in_hover_is_minus_g(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]):
    controls, state = trim
    f = np.array(model.specific_force_frd_m_s2(state, controls))
    qw, qx, qy, qz = state.attitude_q
    g_body = np.array([2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]) * G
    assert f == pytest.approx(-g_body, abs=1e-6)  # unaccelerated: the rotor holds exactly gravity


def test_collective_lifts_off_the_ground(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    hover, _ = trim
    state = RotorcraftState()
    state = run(model, state, replace(hover, collective=-1.0), 1.0)  # spool on the ground
    assert state.on_ground
    state = run(model, state, replace(hover, collective=hover.collective + 0.2), 1.0)
    assert not state.on_ground
    assert state.position_ned_m[2] < -0.5 and state.velocity_ned_m_s[2] < 0.0


def test_descent_lands_and_stays(model: SmallHelicopter) -> None:
    hover, state = hover_trim(altitude_m=1.0)
    controls = offset(hover, collective=-0.1)  # sinks at ~1 m/s (open loop: no attitude hold, so keep it short)
    for _ in range(round(3.0 / DT_S)):
        state = model.step(state, controls, DT_S)
        if state.on_ground:
            break
    assert state.on_ground and state.position_ned_m[2] == 0.0
    assert state.velocity_ned_m_s == (0.0, 0.0, 0.0) and state.body_rates_frd_rad_s == (0.0, 0.0, 0.0)
    roll, pitch, _ = euler_from_quat(state.attitude_q)
    assert roll == pytest.approx(0.0, abs=1e-12) and pitch == pytest.approx(0.0, abs=1e-12)  # the skids level it
    landed = state
    state = run(model, state, controls, 2.0)  # below hover thrust: no bounce, no sinking, no sliding
    assert state.position_ned_m == landed.position_ned_m and state.on_ground


def test_sanitize_controls() -> None:
    clean = RotorControls(0.1, -0.2, 0.3, -0.4)
    assert sanitize_controls(clean) == (clean, 0)
    fixed, n = sanitize_controls(RotorControls(math.nan, 2.0, -math.inf, math.nan))
    assert n == 4
    assert fixed == RotorControls(0.0, 1.0, -1.0, 0.0)


def test_nan_controls_never_reach_the_state(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]):
    _, state = trim
    bad = RotorControls(math.nan, math.inf, -math.inf, math.nan)
    for _ in range(250):
        state = model.step(state, bad, DT_S)
    values = [
        *state.position_ned_m, *state.velocity_ned_m_s, *state.attitude_q, *state.body_rates_frd_rad_s,
        *state.flapping_rad, state.inflow_m_s, state.tail_inflow_m_s,
    ]  # fmt: skip
    assert all(math.isfinite(v) for v in values)
    assert all(math.isfinite(v) for v in model.specific_force_frd_m_s2(state, bad))


def test_step_is_pure(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, state = trim
    controls = offset(controls, lateral_cyclic=0.05, collective=0.02)
    before = replace(state)
    a = model.step(state, controls, DT_S)
    b = model.step(state, controls, DT_S)
    assert a == b
    assert state == before
    assert a != state


def test_quaternion_stays_unit(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, state = trim
    state = run(model, state, offset(controls, lateral_cyclic=0.05, tail_pitch=0.1), 2.0)
    assert math.fsum(c * c for c in state.attitude_q) == pytest.approx(1.0, abs=1e-12)


def test_substeps_match_single_steps(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, state = trim
    controls = offset(controls, longitudinal_cyclic=0.05)
    coarse = model.step(state, controls, 0.02)  # 4 sub-steps of 5 ms
    fine = run(model, state, controls, 0.02)
    assert coarse.body_rates_frd_rad_s == pytest.approx(fine.body_rates_frd_rad_s, abs=1e-4)


def test_linearize_shapes_and_signs(model: SmallHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, state = trim
    a, b = linearize(model, state, controls)
    assert a.shape == (len(STATE_NAMES), len(STATE_NAMES)) and b.shape == (len(STATE_NAMES), len(INPUT_NAMES))
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    idx = STATE_NAMES.index
    assert b[idx("b1s_rad"), INPUT_NAMES.index("lateral_cyclic")] > 0
    assert b[idx("a1s_rad"), INPUT_NAMES.index("longitudinal_cyclic")] > 0
    assert b[idx("r_rad_s"), INPUT_NAMES.index("tail_pitch")] > 0
    assert b[idx("w_m_s"), INPUT_NAMES.index("collective")] < 0
    assert a[idx("p_rad_s"), idx("b1s_rad")] > 0 and a[idx("q_rad_s"), idx("a1s_rad")] > 0
    # rotor-body modes are fast but well inside RK4's stability region at 4 ms
    assert np.max(np.abs(np.linalg.eigvals(a))) * DT_S < 0.5
