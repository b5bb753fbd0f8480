"""fcc/control: loop signs, input guard, and the loops closed around the plant's model at 250 Hz.

The closed-loop tests feed the controller a NavState built from the plant's TRUE state (a stand-in for the
estimator) and step `SmallHelicopter` directly: in-process, no ptys. Each prints its figures; to see them:

    python -m pytest tests/fcc/test_control.py -q -s -k closed_loop
"""

from __future__ import annotations

import ast
import importlib.util
import math
import random
import statistics
import sys
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

from fcc.control import DEFAULT_GAINS, HOLD, Actuators, ControlSetpoint, HeliController
from fcc.control.loops import (
    altitude_rate,
    attitude_cyclic,
    climb_collective,
    heading_rate,
    heading_tail,
    position_velocity,
    speed_attitude,
    wrap_pi,
)
from fcc.nav_state import NavState
from plant.dynamics import RotorControls, RotorcraftState, SmallHelicopter
from plant.dynamics.trim import euler_from_quat, hover_trim, quat_from_euler

DT_S = 0.004
ROOT = Path(__file__).resolve().parents[2]
G = DEFAULT_GAINS
T = G.trim


@pytest.fixture(scope="module")
def model() -> SmallHelicopter:
    return SmallHelicopter()


@pytest.fixture(scope="module")
def hover() -> RotorcraftState:
    return hover_trim()[1]


def nav_of(state: RotorcraftState, k: int) -> NavState:
    """The test's estimator: the plant's truth."""
    return NavState(
        time_usec=k * 4000,
        position_ned_m=state.position_ned_m,
        velocity_ned_m_s=state.velocity_ned_m_s,
        attitude_q=state.attitude_q,
        body_rates_frd_rad_s=state.body_rates_frd_rad_s,
        on_ground=state.on_ground,
    )


def to_controls(a: Actuators) -> RotorControls:
    return RotorControls(a.lateral_cyclic, a.longitudinal_cyclic, a.tail_pitch, a.collective)


@dataclass
class Sample:
    t_s: float
    state: RotorcraftState
    out: Actuators

    @property
    def yaw_rad(self) -> float:
        return euler_from_quat(self.state.attitude_q)[2]

    @property
    def height_m(self) -> float:
        return -self.state.position_ned_m[2]


def fly(
    model: SmallHelicopter,
    state: RotorcraftState,
    ctl: HeliController,
    setpoint: Callable[[float, NavState], ControlSetpoint],
    duration_s: float,
    t0_s: float = 0.0,
) -> list[Sample]:
    """Close the loop for duration_s; one Sample per step (the state after the step)."""
    out: list[Sample] = []
    k0 = round(t0_s / DT_S)
    for k in range(k0, k0 + round(duration_s / DT_S)):
        nav = nav_of(state, k)
        act = ctl.update(nav, setpoint(k * DT_S, nav), DT_S)
        assert all(-1.0 <= v <= 1.0 for v in act.as_tuple())
        state = model.step(state, to_controls(act), DT_S)
        out.append(Sample((k + 1) * DT_S, state, act))
    return out


def heading_frame(state: RotorcraftState) -> tuple[float, float]:
    """(forward, side) ground speed in the heading frame."""
    yaw = euler_from_quat(state.attitude_q)[2]
    vn, ve, _ = state.velocity_ned_m_s
    return math.cos(yaw) * vn + math.sin(yaw) * ve, math.cos(yaw) * ve - math.sin(yaw) * vn


def deg(x: float) -> float:
    return math.degrees(x)


# ----------------------------------------------------------------------------------------------- loop signs
def test_roll_sign() -> None:
    lat_hi, _ = attitude_cyclic(G.attitude, T, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0)
    lat_lo, _ = attitude_cyclic(G.attitude, T, 0.0, 0.0, -0.1, 0.0, 0.0, 0.0)
    assert lat_hi < T.lateral_cyclic < lat_lo, "roll right of the command -> left cyclic"
    lat_rate, _ = attitude_cyclic(G.attitude, T, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0)
    assert lat_rate < T.lateral_cyclic, "rolling right -> left cyclic (rate damping)"


def test_pitch_sign() -> None:
    _, lon_up = attitude_cyclic(G.attitude, T, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0)
    assert lon_up < T.longitudinal_cyclic, "nose above the command -> forward (nose-down) cyclic"
    _, lon_rate = attitude_cyclic(G.attitude, T, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5)
    assert lon_rate < T.longitudinal_cyclic, "pitching up -> nose-down cyclic (rate damping)"


def test_heading_sign_and_wrap() -> None:
    assert heading_rate(G.heading, 0.0, 0.2, 0.0) < 0.0, "nose right of the command -> yaw left"
    # 179 deg commanded, at -179 deg: 2 deg to the left, not 358 to the right
    assert heading_rate(G.heading, math.radians(179), math.radians(-179), 0.0) == pytest.approx(
        G.heading.heading_p_per_s * math.radians(-2.0)
    )
    assert wrap_pi(3 * math.pi + 0.1) == pytest.approx(-math.pi + 0.1)
    assert abs(wrap_pi(1e9)) <= math.pi
    assert abs(heading_rate(G.heading, 0.0, 3.0, 0.0)) == pytest.approx(G.heading.max_yaw_rate_rad_s), "limited"
    tail, _ = heading_tail(G.heading, T, 0.0, 0.3, T.collective, 0.0, DT_S, False)
    assert tail < T.tail_pitch, "yawing right faster than commanded -> less tail pitch"
    tail_col, _ = heading_tail(G.heading, T, 0.0, 0.0, T.collective + 0.1, 0.0, DT_S, False)
    assert tail_col > T.tail_pitch, "more collective, more torque to the left: more tail pitch (feed-forward)"


def test_vertical_sign() -> None:
    assert altitude_rate(G.vertical, -10.0, -5.0, 0.0) < 0.0, "below the target -> climb (negative down rate)"
    assert altitude_rate(G.vertical, -100.0, 0.0, 0.0) == -G.vertical.max_climb_m_s, "limited"
    col, _ = climb_collective(G.vertical, T, 0.0, 0.5, 0.0, 0.0, DT_S, False)
    assert col > T.collective, "sinking -> more collective"
    col_tilt, _ = climb_collective(G.vertical, T, 0.0, 0.0, 0.1, 0.0, DT_S, False)
    assert col_tilt > T.collective, "tilted -> more collective (tilt compensation)"


def test_speed_and_position_signs() -> None:
    roll, pitch, _, _ = speed_attitude(G.speed, G.attitude.max_tilt_rad, T, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, DT_S, False)
    assert pitch < T.pitch_rad and roll == pytest.approx(T.roll_rad), "too slow forward -> nose down"
    roll, pitch, _, _ = speed_attitude(G.speed, G.attitude.max_tilt_rad, T, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, DT_S, False)
    assert roll > T.roll_rad and pitch == pytest.approx(T.pitch_rad), "too slow to the right -> roll right"
    roll, pitch, _, _ = speed_attitude(G.speed, G.attitude.max_tilt_rad, T, 50.0, 50.0, 0.0, 0.0, 0.0, 0.0, DT_S, False)
    assert math.hypot(roll, pitch) == pytest.approx(G.attitude.max_tilt_rad), "tilt limited as a vector"
    vn, ve = position_velocity(G.position, 0.0, 0.0, 3.0, -1.0)
    assert vn < 0.0 < ve, "north-west of the setpoint -> fly south-east"
    vn, ve = position_velocity(G.position, 0.0, 0.0, 1e9, 0.0)
    assert (vn, ve) == pytest.approx((-G.position.max_speed_m_s, 0.0)), "limited, straight at it"


def test_velocity_command_is_flown_in_the_heading_frame() -> None:
    # facing east: an east velocity command is forward (nose down), a north one is to the left (roll left)
    east = quat_from_euler(0.0, 0.0, math.pi / 2)
    nav = NavState(0, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0), east, (0.0, 0.0, 0.0))
    ctl = HeliController()
    ctl.update(nav, ControlSetpoint(velocity_ne_m_s=(0.0, 2.0), down_m=-10.0, yaw_rad=math.pi / 2), DT_S)
    assert ctl.state.pitch_cmd_rad < T.pitch_rad - 0.1 and ctl.state.roll_cmd_rad == pytest.approx(T.roll_rad)
    ctl.reset()
    ctl.update(nav, ControlSetpoint(velocity_ne_m_s=(2.0, 0.0), down_m=-10.0, yaw_rad=math.pi / 2), DT_S)
    assert ctl.state.roll_cmd_rad < T.roll_rad - 0.1 and ctl.state.pitch_cmd_rad == pytest.approx(T.pitch_rad)


def test_integrators_hold_on_the_ground_and_reset_clears() -> None:
    ctl = HeliController()
    ground = NavState(0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), on_ground=True)
    far = ControlSetpoint(velocity_ne_m_s=(0.5, 0.5), climb_rate_m_s=-1.0, yaw_rate_rad_s=0.5)
    for _ in range(1000):
        ctl.update(ground, far, DT_S)
    s = ctl.state
    assert (s.integ_forward_rad, s.integ_side_rad, s.integ_yaw, s.integ_collective) == (0.0, 0.0, 0.0, 0.0)
    flying = replace(ground, position_ned_m=(0.0, 0.0, -5.0), on_ground=False)
    for _ in range(100):
        ctl.update(flying, far, DT_S)
    assert ctl.state.integ_collective != 0.0 and ctl.state.integ_yaw != 0.0
    before = ctl.state
    for bad_dt in (math.nan, 0.0, -1.0):
        ctl.update(flying, far, bad_dt)
    assert ctl.state.integ_collective == before.integ_collective, "no integration without a valid dt"
    ctl.reset()
    s = ctl.state
    assert (s.integ_forward_rad, s.integ_side_rad, s.integ_yaw, s.integ_collective) == (0.0, 0.0, 0.0, 0.0)


# ----------------------------------------------------------------------------------------------- input guard
NASTY = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e12, -1e12, 1e6, 0.0, -0.0, 1.0, -3.0)


def test_nan_input_holds_the_last_good_output(hover: RotorcraftState) -> None:
    ctl = HeliController()
    sp = ControlSetpoint(position_ne_m=(0.0, 0.0), down_m=-10.0, yaw_rad=0.0)
    first_bad = nav_of(replace(hover, velocity_ned_m_s=(math.nan, 0.0, 0.0)), 0)
    out = ctl.update(first_bad, sp, DT_S)
    assert out.as_tuple() == pytest.approx((T.lateral_cyclic, T.longitudinal_cyclic, T.tail_pitch, T.collective))
    good = ctl.update(nav_of(hover, 1), sp, DT_S)
    before = ctl.state
    for field in ("position_ned_m", "velocity_ned_m_s", "body_rates_frd_rad_s"):
        for bad in (math.nan, math.inf, -math.inf):
            nav = replace(nav_of(hover, 2), **{field: (0.0, bad, 0.0)})
            assert ctl.update(nav, sp, DT_S) == good
    for q in ((math.nan, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (1e-3, 0.0, 0.0, 0.0), (math.inf, 0.0, 0.0, 0.0)):
        assert ctl.update(replace(nav_of(hover, 2), attitude_q=q), sp, DT_S) == good
    after = ctl.state
    assert after.invalid_inputs == before.invalid_inputs + 13
    assert replace(after, invalid_inputs=0) == replace(before, invalid_inputs=0), "bad input leaves the state alone"


def test_outputs_bounded_and_finite_for_absurd_inputs() -> None:
    rng = random.Random(20240611)

    def pick() -> float:
        return rng.choice(NASTY) if rng.random() < 0.6 else rng.uniform(-50.0, 50.0)

    def maybe(x: float) -> float | None:
        return None if rng.random() < 0.2 else x

    ctl = HeliController()
    for _ in range(4000):
        q = (
            (pick(), pick(), pick(), pick())
            if rng.random() < 0.5
            else quat_from_euler(*(rng.uniform(-4.0, 4.0) for _ in range(3)))
        )
        nav = NavState(0, (pick(), pick(), pick()), (pick(), pick(), pick()), q, (pick(), pick(), pick()),
                       on_ground=rng.random() < 0.2)  # fmt: skip
        sp = ControlSetpoint(
            position_ne_m=(pick(), pick()) if rng.random() < 0.5 else None,
            velocity_ne_m_s=(pick(), pick()) if rng.random() < 0.5 else None,
            down_m=maybe(pick()),
            climb_rate_m_s=maybe(pick()),
            yaw_rad=maybe(pick()),
            yaw_rate_rad_s=maybe(pick()),
        )
        out = ctl.update(nav, sp, rng.choice((DT_S, 0.0, -1.0, math.nan, math.inf, 1e9)))
        for v in out.as_tuple():
            assert math.isfinite(v) and -1.0 <= v <= 1.0, (nav, sp, out)
        s = ctl.state
        for v in (s.integ_forward_rad, s.integ_side_rad, s.integ_yaw, s.integ_collective):
            assert math.isfinite(v)


def test_huge_errors_saturate_without_nan(hover: RotorcraftState) -> None:
    ctl = HeliController()
    nav = nav_of(hover, 0)
    for sp in (
        ControlSetpoint(position_ne_m=(1e12, -1e12), down_m=-1e12, yaw_rad=1e12),
        ControlSetpoint(position_ne_m=(1e308, -1e308), down_m=1e308, yaw_rad=-1e308),
        ControlSetpoint(velocity_ne_m_s=(1e308, 1e308), climb_rate_m_s=-1e308, yaw_rate_rad_s=1e308),
    ):
        out = ctl.update(nav, sp, DT_S)
        assert all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in out.as_tuple())
        assert math.hypot(ctl.state.roll_cmd_rad, ctl.state.pitch_cmd_rad) <= G.attitude.max_tilt_rad + 1e-12
        assert abs(ctl.state.yaw_rate_cmd_rad_s) <= G.heading.max_yaw_rate_rad_s
    assert ctl.state.invalid_inputs == 0, "large but finite is flown (saturated), not refused"


def test_non_finite_setpoint_fields_hold(hover: RotorcraftState) -> None:
    ctl = HeliController()
    nav = nav_of(hover, 0)
    ctl.update(nav, ControlSetpoint(position_ne_m=(math.nan, 0.0), down_m=math.inf, yaw_rad=math.nan), DT_S)
    s = ctl.state
    assert s.velocity_cmd_ne_m_s == pytest.approx((0.0, 0.0), abs=1e-9) and s.down_rate_cmd_m_s == pytest.approx(0.0)
    assert s.yaw_rate_cmd_rad_s == pytest.approx(0.0) and s.invalid_inputs == 0


# ----------------------------------------------------------------------------------------------- closed loop
def test_closed_loop_climb_from_the_ground_and_hold(model: SmallHelicopter) -> None:
    ctl = HeliController()
    sp = ControlSetpoint(position_ne_m=(0.0, 0.0), down_m=-10.0, yaw_rad=0.0)
    run = fly(model, RotorcraftState(), ctl, lambda t, nav: sp, 45.0)
    settle_s = next(s.t_s for s in run if abs(s.height_m - 10.0) < 0.5)
    settled = [s for s in run if s.t_s > 15.0]  # 30 s of hold after settling
    hold_err = max(abs(s.height_m - 10.0) for s in settled)
    yaw_err = max(abs(deg(s.yaw_rad)) for s in run)
    drift = max(math.hypot(*s.state.position_ned_m[:2]) for s in run)
    print(f"\n  climb to 10 m: within 0.5 m at {settle_s:.1f} s; hold 15-45 s max error {hold_err:.4f} m; "
          f"heading error max {yaw_err:.2f} deg; horizontal drift max {drift:.3f} m")  # fmt: skip
    assert not run[-1].state.on_ground and settle_s < 12.0
    assert all(abs(s.height_m - 10.0) < 0.5 for s in run if s.t_s >= settle_s + 3.0)
    assert hold_err < 0.5
    assert yaw_err < 3.0
    assert drift < 1.0


def test_closed_loop_does_not_rely_on_exact_trims(model: SmallHelicopter) -> None:
    """Feed-forward trims zeroed or 15-30 % off: the integrators find the trim (the 4.6 deg roll included)."""
    off = replace(T, lateral_cyclic=0.0, longitudinal_cyclic=0.0, tail_pitch=0.15, collective=0.18, roll_rad=0.0,
                  pitch_rad=0.0)  # fmt: skip
    ctl = HeliController(replace(G, trim=off))
    sp = ControlSetpoint(position_ne_m=(0.0, 0.0), down_m=-10.0, yaw_rad=0.0)
    run = fly(model, RotorcraftState(), ctl, lambda t, nav: sp, 30.0)
    drift = max(math.hypot(*s.state.position_ned_m[:2]) for s in run)
    yaw_err = max(abs(deg(s.yaw_rad)) for s in run)
    late = [s for s in run if s.t_s > 15.0]
    late_pos = max(math.hypot(*s.state.position_ned_m[:2]) for s in late)
    late_height = max(abs(s.height_m - 10.0) for s in late)
    print(
        f"\n  trims off: drift max {drift:.2f} m, heading error max {yaw_err:.2f} deg; after 15 s: position error"
        f" {late_pos:.3f} m, height error {late_height:.4f} m; side integrator {deg(ctl.state.integ_side_rad):.2f} deg"
    )
    assert drift < 2.5 and yaw_err < 6.0
    assert late_pos < 0.5 and late_height < 0.1


def test_closed_loop_yaw_step_90_deg(model: SmallHelicopter, hover: RotorcraftState) -> None:
    ctl = HeliController()
    hold = ControlSetpoint(position_ne_m=(0.0, 0.0), down_m=-10.0, yaw_rad=0.0)
    state = fly(model, hover, ctl, lambda t, nav: hold, 1.0)[-1].state
    step = replace(hold, yaw_rad=math.pi / 2)
    run = fly(model, state, ctl, lambda t, nav: step, 10.0, 1.0)
    overshoot = max(deg(s.yaw_rad) for s in run) - 90.0
    within_2 = next(s.t_s for s in run if all(abs(deg(x.yaw_rad) - 90.0) < 2.0 for x in run if x.t_s >= s.t_s))
    drift = max(math.hypot(*s.state.position_ned_m[:2]) for s in run)
    height = max(abs(s.height_m - 10.0) for s in run)
    print(f"\n  yaw step 90 deg: overshoot {overshoot:.2f} deg; within 2 deg {within_2 - 1.0:.2f} s after the step; "
          f"drift {drift:.3f} m; height error {height:.3f} m")  # fmt: skip
    assert overshoot < 20.0
    assert within_2 - 1.0 < 5.0
    assert drift < 1.0 and height < 0.5


@pytest.mark.parametrize("heading_deg", [0.0, 135.0])
def test_closed_loop_forward_speed_5_m_s(model: SmallHelicopter, heading_deg: float) -> None:
    psi = math.radians(heading_deg)
    controls, state = hover_trim(yaw_rad=psi)
    ctl = HeliController()
    sp = ControlSetpoint(velocity_ne_m_s=(5.0 * math.cos(psi), 5.0 * math.sin(psi)), down_m=-10.0, yaw_rad=psi)
    run = fly(model, state, ctl, lambda t, nav: sp, 20.0)
    speeds = [heading_frame(s.state) for s in run]
    reach_s = next(s.t_s for s, (u, _) in zip(run, speeds, strict=True) if u > 4.5)
    held = [(u, v) for s, (u, v) in zip(run, speeds, strict=True) if s.t_s >= 5.0]
    fwd_err = max(abs(u - 5.0) for u, _ in held)
    side = max(abs(v) for _, v in held)
    overshoot = max(u for u, _ in speeds) - 5.0
    height = max(abs(s.height_m - 10.0) for s in run)
    yaw_err = max(abs(deg(wrap_pi(s.yaw_rad - psi))) for s in run)
    print(f"\n  forward 5 m/s, heading {heading_deg:g} deg: 4.5 m/s at {reach_s:.2f} s, overshoot {overshoot:.2f} m/s;"
          f" 5-20 s forward error max {fwd_err:.3f} m/s, side speed max {side:.3f} m/s;"
          f" height error {height:.3f} m, heading error {yaw_err:.2f} deg")  # fmt: skip
    assert reach_s < 4.0
    assert fwd_err < 0.5
    assert side < 0.2
    assert height < 0.5 and yaw_err < 3.0


def _segment_distance(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    t = max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)))
    return math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy)


def test_closed_loop_square_40_m_at_5_m_s(model: SmallHelicopter, hover: RotorcraftState) -> None:
    """A trivial waypoint follower: 5 m/s straight at the next corner, nose along the leg, next corner at 2 m.

    Like fcc/guidance's leg_guidance (stop_at_end) it slows for the corner to what 1 m/s^2 stops in the distance
    left, sqrt(2 a d): flown at a full 5 m/s into a 90 deg corner, no tilt-limited vehicle turns inside 1 m (the
    stop alone takes v^2 / 2 a = 2.7 m at 25 deg of tilt; docs/fcc-control.md).
    """
    corners = [(0.0, 0.0), (40.0, 0.0), (40.0, 40.0), (0.0, 40.0), (0.0, 0.0)]
    legs = list(zip(corners, corners[1:], strict=False))
    reached: list[float] = []
    target = [1]

    def follower(t_s: float, nav: NavState) -> ControlSetpoint:
        i = target[0]
        if i >= len(corners):
            return ControlSetpoint(position_ne_m=corners[-1], down_m=-10.0)
        n, e = nav.position_ned_m[0], nav.position_ned_m[1]
        cn, ce = corners[i]
        dist = math.hypot(cn - n, ce - e)
        if dist < 2.0:
            reached.append(t_s)
            target[0] += 1
            return follower(t_s, nav)
        speed = min(5.0, math.sqrt(2.0 * 1.0 * dist))
        pn, pe = corners[i - 1]
        yaw = math.atan2(ce - pe, cn - pn)
        return ControlSetpoint(velocity_ne_m_s=(speed * (cn - n) / dist, speed * (ce - e) / dist), down_m=-10.0,
                               yaw_rad=yaw)  # fmt: skip

    ctl = HeliController()
    run = fly(model, hover, ctl, follower, 60.0)
    assert len(reached) == 4, f"corners reached at {reached}"
    lap = [s for s in run if s.t_s <= reached[-1]]
    xt = [min(_segment_distance(s.state.position_ned_m[:2], a, b) for a, b in legs) for s in lap]
    rms = math.sqrt(statistics.fmean(x * x for x in xt))
    height = max(abs(s.height_m - 10.0) for s in lap)
    speed = max(math.hypot(*s.state.velocity_ned_m_s[:2]) for s in lap)
    print(f"\n  40 m square, 5 m/s: corners at {', '.join(f'{t:.1f}' for t in reached)} s; cross-track RMS {rms:.3f} m,"
          f" max {max(xt):.3f} m; height error max {height:.3f} m; top speed {speed:.2f} m/s")  # fmt: skip
    assert rms < 1.0
    assert max(xt) < 2.0 and height < 0.5 and speed > 4.8


def test_closed_loop_rate_modes_and_hold(model: SmallHelicopter, hover: RotorcraftState) -> None:
    ctl = HeliController()
    sp = ControlSetpoint(velocity_ne_m_s=(0.0, 0.0), climb_rate_m_s=1.0, yaw_rate_rad_s=0.5)
    run = fly(model, hover, ctl, lambda t, nav: sp, 6.0)
    late = [s for s in run if s.t_s > 3.0]
    climb = statistics.fmean(-s.state.velocity_ned_m_s[2] for s in late)
    yaw_rate = statistics.fmean(s.state.body_rates_frd_rad_s[2] for s in late)
    # then HOLD: stop where it is and keep height and heading
    stop = fly(model, run[-1].state, ctl, lambda t, nav: HOLD, 10.0, 6.0)
    end = stop[-1].state
    print(
        f"\n  rate modes: climb {climb:.3f} m/s (1.0), yaw rate {yaw_rate:.3f} rad/s (0.5); after HOLD: "
        f"vertical speed {end.velocity_ned_m_s[2]:.3f} m/s, yaw rate {end.body_rates_frd_rad_s[2]:.4f} rad/s"
    )
    assert climb == pytest.approx(1.0, abs=0.05) and yaw_rate == pytest.approx(0.5, abs=0.03)
    assert abs(end.velocity_ned_m_s[2]) < 0.05 and abs(end.body_rates_frd_rad_s[2]) < 0.01
    assert math.hypot(*end.velocity_ned_m_s[:2]) < 0.1


# ----------------------------------------------------------------------------------------------- design, cost, imports
def _design_tool():
    spec = importlib.util.spec_from_file_location("design_gains", ROOT / "tools" / "design_gains.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("design_gains", mod)  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def test_shipped_gains_are_the_designed_ones() -> None:
    tool = _design_tool()
    d = tool.design()
    assert tool.compare(d.gains(), tool.shipped()) == []
    figures = tool.check_coupled(d.model, d.gains())
    assert figures["velocity_min_damping"] > 0.1 and figures["position_min_damping"] > 0.1
    assert figures["position_max_abs_z"] < 1.0 and figures["velocity_max_abs_z"] < 1.0


def test_fcc_control_does_not_import_plant() -> None:
    for path in sorted((ROOT / "fcc" / "control").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            assert not any(n == "plant" or n.startswith("plant.") for n in names), f"{path.name} imports {names}"
