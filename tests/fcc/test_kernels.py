"""The compiled kernels (fcc/estimation/kernels.py, fcc/control/kernels.py) against their Python selves, bit for bit.

Each kernel is called compiled and as its ``py_func`` on the same inputs (random, extreme, NaN, infinite, zero); the
results must be the same floats, compared as their bit patterns (so -0.0 is not 0.0; a NaN is any NaN). Then the
estimator and the controller run a few hundred chained samples twice, once with every kernel as plain Python.
"""

from __future__ import annotations

import dataclasses
import math
import random
import struct
from collections.abc import Callable, Iterator

import pytest
from numba.core.registry import CPUDispatcher

import fcc.control.controller as controller_mod
import fcc.control.kernels as ck
import fcc.estimation.attitude as attitude_mod
import fcc.estimation.estimator as estimator_mod
import fcc.estimation.kernels as ek
from fcc.control.controller import HeliController
from fcc.control.setpoint import ControlSetpoint
from fcc.estimation import Estimator
from fcc.nav_state import NavState
from hil_bridge.contract import FIELDS_ALL, GpsFix, SensorSample
from hil_bridge.geo import GeoPoint, LocalFrame

G = 9.80665
SPECIALS = (0.0, -0.0, 1e-300, -1e-300, 1e-3, 1e300, -1e300, math.inf, -math.inf, math.nan)


def bits(x: object) -> object:
    """Floats as their IEEE bit patterns (every NaN as one: its sign and payload are not part of IEEE arithmetic's
    result), recursively through tuples and lists; other values as they are."""
    if isinstance(x, float):
        return "nan" if math.isnan(x) else struct.pack("<d", x)
    if isinstance(x, tuple | list):
        return tuple(bits(v) for v in x)
    if dataclasses.is_dataclass(x):
        return (type(x).__name__, *(bits(getattr(x, f.name)) for f in dataclasses.fields(x)))
    return x


def same(a: object, b: object) -> bool:
    return bits(a) == bits(b)


def rand_float(rng: random.Random, scale: float) -> float:
    r = rng.random()
    if r < 0.05:
        return rng.choice(SPECIALS)
    return rng.uniform(-scale, scale)


def vec(rng: random.Random, scale: float, n: int = 3) -> tuple[float, ...]:
    return tuple(rand_float(rng, scale) for _ in range(n))


def unit_quat(rng: random.Random) -> tuple[float, float, float, float]:
    q = [rng.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)  # type: ignore[return-value]


ATT_GAINS = (1.0, 0.8, 0.1, 0.1, 3.0, 3.0)


def attitude_args(rng: random.Random) -> tuple:
    q = unit_quat(rng) if rng.random() < 0.9 else vec(rng, 2.0, 4)
    return (
        q, vec(rng, 0.1), vec(rng, 5.0), vec(rng, 20.0), vec(rng, 1.0), rng.random() < 0.7,
        rng.choice((0.004, 0.0, 0.1, rng.uniform(0.0, 1.0))), vec(rng, 5.0), abs(rand_float(rng, 5.0)),
        rng.choice((1.0, 0.1)), rng.choice((1.0, 5.0)), ATT_GAINS, rng.uniform(-0.2, 0.2), vec(rng, 3.0),
        rng.random() < 0.5,
    )  # fmt: skip


@pytest.mark.parametrize("seed", range(4))
def test_estimator_kernels_equal_their_python(seed: int) -> None:
    rng = random.Random(seed)
    for _ in range(500):
        q = unit_quat(rng) if rng.random() < 0.9 else vec(rng, 3.0, 4)
        v = vec(rng, 50.0)
        assert same(ek.rotate(q, *v), ek.rotate.py_func(q, *v))
        assert same(ek.rotate_inverse(q, *v), ek.rotate_inverse.py_func(q, *v))
        a, b = vec(rng, 20.0), vec(rng, 20.0)
        assert same(ek.angle_between(a, b), ek.angle_between.py_func(a, b))
        args = attitude_args(rng)
        assert same(ek.attitude_step(*args), ek.attitude_step.py_func(*args)), args
        nav = (vec(rng, 30.0), vec(rng, 100.0), vec(rng, 10.0), vec(rng, 1.0), rng.choice((0.004, 0.0, 0.1)))
        assert same(ek.nav_predict(*nav), ek.nav_predict.py_func(*nav)), nav
        q, bias, gyro, accel, mag, has_mag, dt, acc_ned, manoeuvre, weight, boost, gains, decl, lag, matched = args
        imu = (q, bias, gyro, accel, mag, has_mag, dt, acc_ned, rng.random() < 0.5, manoeuvre, weight, boost,
               gains, decl, vec(rng, 100.0), vec(rng, 10.0), vec(rng, 1.0), lag, matched)  # fmt: skip
        assert same(ek.imu_step(*imu), ek.imu_step.py_func(*imu)), imu


def test_the_kernels_clamp_as_the_builtins_do() -> None:
    """``_hi``/``_lo`` are ``max``/``min`` of two, NaN and signed zeros included (the Python code they replace)."""
    for a in SPECIALS + (1.0, -1.0):
        for b in SPECIALS + (1.0, -1.0):
            assert same(ek._hi(a, b), max(a, b)) and same(ek._hi.py_func(a, b), max(a, b))
            assert same(ek._lo(a, b), min(a, b)) and same(ek._lo.py_func(a, b), min(a, b))


@pytest.fixture
def python_kernels(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Every kernel replaced by its Python function, where it is defined and where it was imported."""
    for module in (ek, ck):
        for name, obj in list(vars(module).items()):
            if isinstance(obj, CPUDispatcher):
                monkeypatch.setattr(module, name, obj.py_func)
                for user in (attitude_mod, estimator_mod, controller_mod):
                    if getattr(user, name, None) is obj:
                        monkeypatch.setattr(user, name, obj.py_func)
    yield


def quat_of(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)  # fmt: skip


def flight_inputs(seed: int, n: int = 600) -> list[SensorSample | GpsFix]:
    """A manoeuvring vehicle's noisy samples (250 Hz) and fixes (10 Hz, late and noisy), with a GPS outage, a
    sample without magnetometer, a late sample and a long gap: every branch of the estimator's step."""
    rng = random.Random(seed)
    frame = LocalFrame(GeoPoint(47.4, 8.5, 500.0))
    out: list[SensorSample | GpsFix] = []
    t = 0
    for k in range(n):
        t += 4000 if k != 400 else 1_500_000  # one gap longer than MAX_GAP_S: the attitude starts again
        s = k * 0.004
        roll, pitch, yaw = 0.2 * math.sin(s), 0.15 * math.cos(0.7 * s), 0.5 * s
        q = quat_of(roll, pitch, yaw)
        acc = (0.5 * math.cos(s), 0.3 * math.sin(s), 0.2 * math.sin(2 * s))
        f = ek.rotate_inverse.py_func(q, acc[0], acc[1], acc[2] - G)
        m = ek.rotate_inverse.py_func(q, 0.216, 0.017, 0.424)
        noisy = tuple(x + rng.gauss(0.0, 0.05) for x in f)
        gyro = tuple(rng.gauss(0.01, 0.02) for _ in range(3))
        fields = FIELDS_ALL if k % 97 else FIELDS_ALL & ~0x1C0  # now and then no magnetometer
        out.append(SensorSample(t, noisy, gyro, m, 1013.25, 12.0 + rng.gauss(0.0, 0.1) - 0.05 * k / 250, 15.0,
                                fields_updated=fields))  # fmt: skip
        if k % 25 == 0 and not 200 <= k < 500:  # 10 Hz, with an outage
            here = frame.to_geodetic(rng.gauss(0.0, 0.5) + 0.1 * k, rng.gauss(0.0, 0.5), 0.0)
            vel = (0.5 * rng.gauss(1.0, 0.3), rng.gauss(0.0, 0.3), rng.gauss(0.0, 0.1))
            out.append(GpsFix(t - 100_000 if k else t, here.lat_deg, here.lon_deg, here.alt_msl_m, vel, eph_m=0.8))
    return out


def run_estimator(inputs: list[SensorSample | GpsFix]) -> list[object]:
    est = Estimator()
    trace: list[object] = []
    for value in inputs:
        if isinstance(value, SensorSample):
            nav = est.on_sensor(value)
            trace.append(None if nav is None else (nav.time_usec, nav.position_ned_m, nav.velocity_ned_m_s,
                                                   nav.attitude_q, nav.body_rates_frd_rad_s, nav.on_ground,
                                                   nav.position_valid))  # fmt: skip
        else:
            trace.append(est.on_gps(value))
    trace.append((est.attitude.gyro_bias_rad_s, est.nav.accel_ned_m_s2, tuple(est.nav.accel_bias_ned_m_s2),
                  est.divergence.counters, est.counters))  # fmt: skip
    return trace


@pytest.mark.parametrize("seed", range(3))
def test_chained_estimator_samples_equal_the_python_kernels(seed: int, request: pytest.FixtureRequest) -> None:
    inputs = flight_inputs(seed)
    compiled = run_estimator(inputs)
    assert sum(t is not None for t in compiled) > 500
    request.getfixturevalue("python_kernels")
    assert estimator_mod.imu_step is ek.imu_step and not isinstance(ek.imu_step, CPUDispatcher)
    assert same(run_estimator(inputs), compiled)


def test_remainder_is_cpythons() -> None:
    rng = random.Random(7)
    values = [*SPECIALS, math.pi, -math.pi, 3 * math.pi, -5 * math.pi, 2 * math.pi, 1.0, -1.0]
    values += [rng.uniform(-100.0, 100.0) for _ in range(300)] + [rng.uniform(-1e18, 1e18) for _ in range(50)]
    for x in values:
        for y in (math.tau, 2.0, -3.0, 0.5, math.inf, math.nan, 0.0, *values[:12]):
            try:
                want = math.remainder(x, y)
            except ValueError:  # CPython raises where the C code it wraps answers NaN (x infinite, or y zero)
                want = math.nan
            assert same(ck.remainder(x, y), want), (x, y)
            assert same(ck.remainder.py_func(x, y), want), (x, y)


def random_setpoint(rng: random.Random) -> ControlSetpoint:
    def maybe(scale: float) -> float | None:
        r = rng.random()
        return None if r < 0.3 else rand_float(rng, scale)

    def pair(scale: float) -> tuple[float, float] | None:
        return None if rng.random() < 0.3 else (rand_float(rng, scale), rand_float(rng, scale))

    return ControlSetpoint(pair(50.0), pair(8.0), maybe(20.0), maybe(3.0), maybe(4.0), maybe(1.5))


def random_nav(rng: random.Random, t: int) -> NavState:
    q = unit_quat(rng) if rng.random() < 0.9 else vec(rng, 2.0, 4)
    return NavState(t, vec(rng, 50.0), vec(rng, 8.0), q, vec(rng, 2.0), rng.random() < 0.2)  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", range(4))
def test_control_step_equals_its_python(seed: int) -> None:
    rng = random.Random(seed)
    gains = ck.flat_gains(HeliController().gains)
    for k in range(400):
        nav = random_nav(rng, k)
        args = (gains, nav.attitude_q, nav.position_ned_m, nav.velocity_ned_m_s, nav.body_rates_frd_rad_s,
                rng.choice((0.004, 0.0, -0.004, 0.5, math.nan)), nav.on_ground,
                *vec(rng, 50.0, 2), *vec(rng, 8.0, 2), *vec(rng, 20.0, 4), *vec(rng, 0.3, 4),
                rng.random() < 0.5, *vec(rng, 50.0, 2), rng.random() < 0.5, rand_float(rng, 20.0),
                rng.random() < 0.5, rand_float(rng, 4.0))  # fmt: skip
        assert same(ck.control_step(*args), ck.control_step.py_func(*args)), args


def controller_trace(ctl: HeliController, update: Callable[..., object], steps: list[tuple]) -> list[object]:
    trace: list[object] = []
    for nav, sp, dt in steps:
        out = update(ctl, nav, sp, dt)
        trace.append((out, ctl._cmds, ctl._integ_n, ctl._integ_e, ctl._integ_col, ctl._integ_yaw, ctl._hold_ne,
                      ctl._hold_down, ctl._hold_yaw, ctl.invalid_inputs))  # fmt: skip
    return trace


def chained_control_inputs(seed: int, n: int = 600) -> list[tuple]:
    """A vehicle flying about (a slow random walk of its state) under setpoints that change kind now and then,
    with the odd garbage input: integrators, held targets and saturations carried from cycle to cycle."""
    rng = random.Random(seed)
    roll = pitch = yaw = 0.0
    p, v = [0.0, 0.0, -5.0], [0.0, 0.0, 0.0]
    sp = random_setpoint(rng)
    steps = []
    for k in range(n):
        roll += rng.gauss(0.0, 0.01)
        pitch += rng.gauss(0.0, 0.01)
        yaw += rng.gauss(0.0, 0.02)
        for i in range(3):
            v[i] += rng.gauss(0.0, 0.05)
            p[i] += v[i] * 0.004
        nav = NavState(k * 4000, tuple(p), tuple(v), quat_of(roll, pitch, yaw), vec(rng, 0.3), k < 50)  # type: ignore[arg-type]
        if rng.random() < 0.02:
            nav = random_nav(rng, k * 4000)  # garbage now and then
        if rng.random() < 0.03:
            sp = random_setpoint(rng)
        steps.append((nav, sp, rng.choice((0.004, 0.004, 0.004, 0.0, 0.2))))
    return steps


@pytest.mark.parametrize("seed", range(3))
def test_chained_controller_equals_the_reference(seed: int, request: pytest.FixtureRequest) -> None:
    steps = chained_control_inputs(seed)
    compiled = controller_trace(HeliController(), HeliController.update, steps)
    assert same(compiled, controller_trace(HeliController(), HeliController.update_reference, steps))
    request.getfixturevalue("python_kernels")
    assert not isinstance(controller_mod.control_step, CPUDispatcher)
    assert same(controller_trace(HeliController(), HeliController.update, steps), compiled)
