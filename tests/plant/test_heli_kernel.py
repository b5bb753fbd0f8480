"""The compiled model (plant/dynamics/heli_kernel.py) against the pure-Python reference, bit for bit.

Every float of every output is compared as its 8 bytes (so -0.0 differs from 0.0 and a NaN must be a NaN), over
random states from a seeded generator and over chained steps from a hover and a forward-flight trim.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator
from dataclasses import fields, replace

import numpy as np
import pytest
from scipy.optimize import least_squares

from plant.dynamics import HeliParams, RotorControls, RotorcraftState, SmallHelicopter
from plant.dynamics.heli_reference import ReferenceHelicopter
from plant.dynamics.trim import hover_trim, quat_from_euler

DT_S = 0.004
N_RANDOM = 3000


def bits(value: object, signed_zeros: bool = True) -> object:
    """A float as its IEEE bytes, recursively through tuples and dataclasses; bools as they are.

    signed_zeros=False counts 0.0 and -0.0 as one (adding 0.0 turns -0.0 into 0.0 and leaves the rest alone).
    """
    if isinstance(value, bool):
        return value
    if isinstance(value, (tuple, list)):
        return tuple(bits(v, signed_zeros) for v in value)
    if hasattr(value, "__dataclass_fields__"):
        return tuple(bits(getattr(value, f.name), signed_zeros) for f in fields(value))  # type: ignore[arg-type]
    return struct.pack("<d", value if signed_zeros else value + 0.0)  # type: ignore[arg-type, operator]


def assert_same(a: object, b: object, what: str, signed_zeros: bool = True) -> None:
    assert bits(a, signed_zeros) == bits(b, signed_zeros), f"{what}:\n compiled  {a}\n reference {b}"


def floats(rng: np.random.Generator, n: int, scale: float) -> tuple[float, ...]:
    return tuple(float(v) for v in rng.normal(0.0, scale, n))


def unit_quat(rng: np.random.Generator) -> tuple[float, float, float, float]:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def controls(rng: np.random.Generator, extreme: bool) -> RotorControls:
    """In range, or (extreme) beyond it, at +-inf or NaN on a channel or two."""
    values = [float(v) for v in rng.uniform(-1.0, 1.0, 4)]
    if extreme:
        for k in rng.choice(4, size=int(rng.integers(1, 3)), replace=False):
            values[k] = [math.nan, math.inf, -math.inf, 3.0, -1.5, 1.0 + 1e-12][int(rng.integers(6))]
    return RotorControls(*values)


def wind(rng: np.random.Generator) -> tuple[float, float, float]:
    return (0.0, 0.0, 0.0) if rng.random() < 0.3 else floats(rng, 3, 6.0)  # type: ignore[return-value]


def airborne(rng: np.random.Generator) -> RotorcraftState:
    return RotorcraftState(
        position_ned_m=(float(rng.normal(0, 50)), float(rng.normal(0, 50)), float(rng.uniform(-100.0, -2.0))),
        velocity_ned_m_s=floats(rng, 3, 8.0),  # type: ignore[arg-type]
        attitude_q=unit_quat(rng),
        body_rates_frd_rad_s=floats(rng, 3, 1.0),  # type: ignore[arg-type]
        flapping_rad=floats(rng, 2, 0.05),  # type: ignore[arg-type]
        inflow_m_s=float(rng.uniform(-2.0, 8.0)),
        on_ground=bool(rng.random() < 0.1),  # a stale flag high up
        tail_inflow_m_s=float(rng.uniform(-5.0, 12.0)),
    )


def near_ground(rng: np.random.Generator, ground_z: float) -> RotorcraftState:
    """Resting, about to touch down, or just lifted: within a few cm of the ground, slow, nearly level."""
    roll, pitch = (float(v) for v in rng.normal(0.0, 0.05, 2))
    return RotorcraftState(
        position_ned_m=(float(rng.normal(0, 5)), float(rng.normal(0, 5)), ground_z + float(rng.uniform(-0.05, 0.01))),
        velocity_ned_m_s=(float(rng.normal(0, 0.5)), float(rng.normal(0, 0.5)), float(rng.uniform(-1.0, 3.0))),
        attitude_q=quat_from_euler(roll, pitch, float(rng.uniform(-math.pi, math.pi))),
        body_rates_frd_rad_s=floats(rng, 3, 0.2),  # type: ignore[arg-type]
        flapping_rad=floats(rng, 2, 0.02),  # type: ignore[arg-type]
        inflow_m_s=float(rng.uniform(0.0, 6.0)),
        on_ground=bool(rng.random() < 0.5),
        tail_inflow_m_s=float(rng.uniform(0.0, 9.0)),
    )


def compare_all(
    jit: SmallHelicopter, ref: ReferenceHelicopter, state: RotorcraftState, u: RotorControls, w: tuple, dt_s: float,
    signed_zeros: bool = True,
) -> RotorcraftState:  # fmt: skip
    z = signed_zeros
    out = jit.step(state, u, dt_s, w)
    assert_same(out, ref.step(state, u, dt_s, w), f"step({state}, {u}, {dt_s}, {w})", z)
    assert_same(jit.specific_force_frd_m_s2(state, u, w), ref.specific_force_frd_m_s2(state, u, w), "sf", z)
    assert_same(jit.loads(state, u, w), ref.loads(state, u, w), "loads", z)
    assert_same(jit.airborne_derivative(state, u), ref.airborne_derivative(state, u), "airborne_derivative", z)
    return out


MODELS = {
    "default": {},
    "raised ground, 3 sub-steps": {"ground_z_ned_m": -12.5, "max_substep_s": 0.0015},
    "heavier, loose inflow": {"params": HeliParams(mass_kg=9.5, hub_stiffness_n_m_rad=40.0), "inflow_max_iter": 4},
}


@pytest.fixture(params=list(MODELS), scope="module")
def pair(request: pytest.FixtureRequest) -> tuple[SmallHelicopter, ReferenceHelicopter]:
    kwargs = MODELS[request.param]
    return SmallHelicopter(**kwargs), ReferenceHelicopter(**kwargs)


def test_random_airborne_states(pair: tuple[SmallHelicopter, ReferenceHelicopter]) -> None:
    jit, ref = pair
    rng = np.random.default_rng(20261220)
    for k in range(N_RANDOM):
        compare_all(jit, ref, airborne(rng), controls(rng, extreme=k % 4 == 0), wind(rng), DT_S)


def test_random_states_at_the_ground(pair: tuple[SmallHelicopter, ReferenceHelicopter]) -> None:
    jit, ref = pair
    rng = np.random.default_rng(11)
    outcomes = {"held": 0, "touchdown": 0, "airborne": 0}
    for k in range(N_RANDOM):
        state = near_ground(rng, jit.ground_z_ned_m)
        out = compare_all(jit, ref, state, controls(rng, extreme=k % 4 == 0), wind(rng), DT_S)
        outcomes["airborne" if not out.on_ground else "held" if jit._in_contact(state) else "touchdown"] += 1
    assert min(outcomes.values()) > 100, outcomes  # every branch of the ground logic was taken


def test_hover_trim_and_odd_steps(pair: tuple[SmallHelicopter, ReferenceHelicopter]) -> None:
    jit, ref = pair
    trim_u, trim_s = hover_trim(jit.params, altitude_m=10.0 - jit.ground_z_ned_m, yaw_rad=0.7)
    rng = np.random.default_rng(3)
    for dt_s in (DT_S, 0.001, 0.005, 0.0050000001, 0.02, 0.1, 1e-9):
        compare_all(jit, ref, trim_s, trim_u, (0.0, 0.0, 0.0), dt_s)
        compare_all(jit, ref, trim_s, trim_u, wind(rng), dt_s)
    for k in range(200):
        compare_all(jit, ref, trim_s, controls(rng, extreme=k % 2 == 0), wind(rng), DT_S)


def test_numbers_that_are_not_float_tuples() -> None:
    """Ints, numpy floats, lists and arrays in the state give what the reference makes of them.

    The same values, but for the sign of zeros: Python's int products have no -0 (-0 * 0 is 0, -0.0 * 0.0 is -0.0),
    the kernels convert ints to floats on the way in. (Not tested: numpy float32 inputs, on which the reference
    computed in float32, numpy 2 keeping the narrower type; the kernels compute in float64.)
    """
    jit, ref = SmallHelicopter(), ReferenceHelicopter()
    u_int = RotorControls(0, 0, 0, 1)
    states = [
        RotorcraftState(),  # on the ground at home
        RotorcraftState((0, 0, -10), (1, 0, 0), (1, 0, 0, 0), (0, 0, 0), (0, 0), 4, False, 7),
        RotorcraftState((0, 0, 0), attitude_q=(1, 0, 0, 0), on_ground=1),  # type: ignore[arg-type]
        RotorcraftState(
            (np.float64(1.0), 2.0, -5.0),
            (np.float64(0.5), 0.0, 0.0),
            on_ground=np.bool_(False),  # type: ignore[arg-type]
        ),
        RotorcraftState([0.0, 0.0, -10.0], [1.0, 0.0, 0.0], on_ground=False),  # type: ignore[arg-type]
        RotorcraftState(np.array([0.0, 0.0, -10.0]), np.array([1.0, 0.0, 0.5]), on_ground=False),  # type: ignore[arg-type]
    ]
    for state in states:
        for u in (u_int, RotorControls(np.float64(0.1), 0.2, -0.3, 0.9)):  # type: ignore[arg-type]
            compare_all(jit, ref, state, u, (0, 0, 0), DT_S, signed_zeros=False)  # type: ignore[arg-type]
            compare_all(jit, ref, state, u, [1.0, -2.0, 0.5], DT_S, signed_zeros=False)  # type: ignore[arg-type]


def test_dt_validation_is_unchanged() -> None:
    jit = SmallHelicopter()
    state = RotorcraftState()
    assert jit.step(state, RotorControls(), 0.0) is state
    for bad in (-0.004, math.nan, math.inf):
        with pytest.raises(ValueError, match="dt_s must be positive and finite"):
            jit.step(state, RotorControls(), bad)


def wiggle(trim: RotorControls, k: int) -> RotorControls:
    t = k * DT_S
    return RotorControls(
        trim.lateral_cyclic + 0.02 * math.sin(2.1 * t),
        trim.longitudinal_cyclic + 0.02 * math.sin(1.7 * t + 1.0),
        trim.tail_pitch + 0.03 * math.sin(2.9 * t + 2.0),
        trim.collective + 0.03 * math.sin(1.3 * t + 3.0),
    )


def forward_trim(speed_m_s: float) -> tuple[RotorControls, RotorcraftState]:
    """Level flight north at speed_m_s (the reference's derivative driven to zero, as hover_trim does)."""
    ref = ReferenceHelicopter(inflow_tol=1e-14, inflow_max_iter=200)

    def state_of(z: np.ndarray) -> RotorcraftState:
        return RotorcraftState(
            (0.0, 0.0, -30.0), (speed_m_s, 0.0, 0.0), quat_from_euler(float(z[4]), float(z[5]), 0.0), (0.0, 0.0, 0.0),
            (float(z[6]), float(z[7])), 4.0, False, 7.0,
        )  # fmt: skip

    def residual(z: np.ndarray) -> np.ndarray:
        d = ref.airborne_derivative(state_of(z), RotorControls(*map(float, z[:4])))
        return np.array([d[3], d[4], d[5], d[10], d[11], d[12], d[13], d[14]])

    sol = least_squares(residual, np.array([0.0, 0.0, 0.2, 0.1, 0.0, 0.0, 0.0, 0.0]), method="lm", xtol=1e-14)
    assert float(np.max(np.abs(residual(sol.x)))) < 1e-8
    u, s = RotorControls(*map(float, sol.x[:4])), state_of(sol.x)
    loads = ref.loads(s, u)
    return u, replace(s, inflow_m_s=loads.inflow_m_s, tail_inflow_m_s=loads.tail_inflow_m_s)


@pytest.mark.parametrize("case", ["hover", "hover in wind", "forward 12 m/s"])
def test_chained_steps_stay_identical(case: str) -> None:
    """Each step's output is the next step's input: 500 steps (2 s), never a differing bit."""
    jit, ref = SmallHelicopter(), ReferenceHelicopter()
    trim_u, state = forward_trim(12.0) if case.startswith("forward") else hover_trim()
    w = (2.0, -3.0, 0.2) if case.endswith("wind") else (0.0, 0.0, 0.0)
    a = b = state
    for k in range(500):
        u = wiggle(trim_u, k)
        a, b = jit.step(a, u, DT_S, w), ref.step(b, u, DT_S, w)
        assert_same(a, b, f"{case}, step {k}")
        assert_same(jit.specific_force_frd_m_s2(a, u, w), ref.specific_force_frd_m_s2(b, u, w), f"{case}, sf {k}")
    assert not a.on_ground
    moved = math.dist(a.position_ned_m, state.position_ned_m)
    assert moved > 20.0 if case.startswith("forward") else moved > 0.0


def test_landing_and_liftoff_chain() -> None:
    """Down onto the ground with low collective, held there, then up again on full collective."""
    jit, ref = SmallHelicopter(), ReferenceHelicopter()
    trim_u, trim_s = hover_trim(altitude_m=0.3)
    a = b = trim_s
    phases: Iterator[RotorControls] = iter(
        [replace(trim_u, collective=trim_u.collective - 0.3)] * 150 + [replace(trim_u, collective=1.0)] * 150
    )
    seen = []
    for k, u in enumerate(phases):
        a, b = jit.step(a, u, DT_S), ref.step(b, u, DT_S)
        assert_same(a, b, f"step {k}")
        seen.append(a.on_ground)
    assert seen[0] is False and True in seen[:150] and seen[-1] is False
