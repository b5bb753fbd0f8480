"""Wind in the plant (issue 14): air-relative aerodynamics, both backends, sensors, scenario keys and flags."""

from __future__ import annotations

import importlib.util
from dataclasses import replace

import numpy as np
import pytest

from plant.dynamics import CALM, RotorcraftState, SmallHelicopter
from plant.dynamics.trim import euler_from_quat, hover_trim
from plant.node import main as plant_main
from plant.scenario import ScenarioError, default_scenario, parse_scenario, with_wind_flags
from plant.sensors import SensorParams, SensorSuite
from plant.simulation import Simulation
from plant.wind import Gust, WindConfig

HAS_JSBSIM = importlib.util.find_spec("jsbsim") is not None
DT_S = 0.004
EAST_5 = (0.0, 5.0, 0.0)  # 5 m/s from 270 deg


def windy(cfg: WindConfig, vehicles: int = 1):
    s = default_scenario(vehicles)
    return replace(s, world=replace(s.world, wind=cfg))


def test_moving_through_still_air_is_still_air_moving() -> None:
    # Galilean: the aerodynamics depend only on the velocity through the air
    model = SmallHelicopter()
    controls, hover = hover_trim()
    moving = replace(hover, velocity_ned_m_s=(3.0, -2.0, 0.5))
    still = replace(hover, velocity_ned_m_s=(0.0, 0.0, 0.0))
    a = model.specific_force_frd_m_s2(moving, controls)
    b = model.specific_force_frd_m_s2(still, controls, (-3.0, 2.0, -0.5))
    assert a == pytest.approx(b, abs=1e-9)
    la, lb = model.loads(moving, controls), model.loads(still, controls, (-3.0, 2.0, -0.5))
    assert la.moment_frd_n_m == pytest.approx(lb.moment_frd_n_m, abs=1e-9)
    assert la.tail_rotor_thrust_n == pytest.approx(lb.tail_rotor_thrust_n, abs=1e-9)
    assert la.flapping_rate_rad_s == pytest.approx(lb.flapping_rate_rad_s, abs=1e-9)


def test_steady_wind_pushes_a_trimmed_hover_downwind() -> None:
    model = SmallHelicopter()
    controls, s = hover_trim()
    calm = s
    for _ in range(125):  # 0.5 s
        s = model.step(s, controls, DT_S, EAST_5)
        calm = model.step(calm, controls, DT_S, CALM)
    assert s.velocity_ned_m_s[1] > 0.2, "drag and blow-back carry it east"
    assert abs(calm.velocity_ned_m_s[1]) < 1e-6
    assert model.step(s, controls, DT_S, EAST_5) == model.step(s, controls, DT_S, EAST_5), "still pure"


@pytest.mark.skipif(not HAS_JSBSIM, reason="jsbsim not installed")
def test_both_backends_respond_alike_to_a_steady_wind() -> None:
    """From the custom trim, 5 m/s from the west, open loop for 1 s: the wind's effect (windy run minus calm run,
    which cancels the backends' small trim difference) on position, velocity and attitude agrees within 2 % of
    its size plus 1 cm, 1 cm/s, 0.1 deg. (Measured: 0.1-0.5 %; it weathervanes 96 deg and sinks 0.7 m.)"""
    from plant.dynamics.jsbsim_model import JSBSimHelicopter

    controls, start = hover_trim()

    def effect(model) -> np.ndarray:
        ends = []
        for wind in (EAST_5, CALM):
            s = replace(start)
            for _ in range(250):
                s = model.step(s, controls, DT_S, wind)
            ends.append(np.array([*s.position_ned_m, *s.velocity_ned_m_s, *np.degrees(euler_from_quat(s.attitude_q))]))
        return ends[0] - ends[1]

    custom, jsb = effect(SmallHelicopter()), effect(JSBSimHelicopter())
    assert custom[1] > 0.3 and custom[8] < -45.0, "it is blown east and weathervanes into the wind"
    floor = np.array([0.01] * 3 + [0.01] * 3 + [0.1] * 3)
    assert np.all(np.abs(jsb - custom) <= 0.02 * np.abs(custom) + floor), np.round(np.stack([custom, jsb]), 4)


@pytest.mark.skipif(not HAS_JSBSIM, reason="jsbsim not installed")
def test_jsbsim_makes_its_own_seeded_turbulence() -> None:
    from plant.dynamics.jsbsim_model import JSBSimHelicopter

    controls, start = hover_trim()

    def winds(seed: int) -> np.ndarray:
        m = JSBSimHelicopter(turbulence="light", seed=seed)
        assert m.makes_turbulence
        s = replace(start)
        out = []
        for _ in range(500):
            s = m.step(s, controls, DT_S, EAST_5)
            out.append(m._pool[id(s)].wind_ned_m_s)
        return np.array(out)

    a, b, c = winds(1), winds(1), winds(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a[:, 2].std() > 0.05, "the air the rotor sees is turbulent"
    assert not JSBSimHelicopter().makes_turbulence
    with pytest.raises(ValueError, match="turbulence"):
        JSBSimHelicopter(turbulence="storm")


def test_simulation_blows_each_vehicle_with_its_own_turbulence() -> None:
    sim = Simulation(windy(WindConfig(5.0, 270.0, "light")), seed=4)
    calm = Simulation(default_scenario(2), seed=4)
    assert all(v.wind is None for v in calm.vehicles)
    sim2 = Simulation(windy(WindConfig(5.0, 270.0, "light"), vehicles=2), seed=4)
    for _ in range(50):
        sim2.advance()
    w1, w2 = (v.wind.wind_ned_m_s for v in sim2.vehicles)
    assert w1 != w2, "one turbulence stream per vehicle"
    assert 0.0 < w1[1] < 12.0 and 0.0 < w2[1] < 12.0
    assert sim.vehicles[0].wind is not None


def test_calm_scenarios_fly_exactly_as_before() -> None:
    # the wind streams are spawned after the sensors': a calm run's noise is unchanged by this issue
    a = Simulation(default_scenario(1), seed=9)
    b = Simulation(windy(WindConfig(0.0, 0.0, "none")), seed=9)
    assert a.outputs()[1] == b.outputs()[1]


def test_diff_pressure_follows_the_airspeed() -> None:
    suite = SensorSuite(SensorParams.noiseless(), Simulation(default_scenario(1)).frame, np.random.default_rng(0))
    controls, hover = hover_trim()
    s = replace(hover, attitude_q=(1.0, 0.0, 0.0, 0.0))  # nose north
    g = (0.0, 0.0, -9.8)
    assert suite.imu_sample(4000, s, g).diff_pressure_hpa == 0.0
    sample = suite.imu_sample(8000, s, g, (-10.0, 0.0, 0.0))  # 10 m/s headwind
    head = sample.diff_pressure_hpa
    rho = sample.abs_pressure_hpa * 100.0 / (287.053 * (sample.temperature_degc + 273.15))  # 1.17 at 498 m
    assert head == pytest.approx(0.5 * rho * 100.0 / 100.0, rel=1e-6)
    moving = replace(s, velocity_ned_m_s=(4.0, 0.0, 0.0))
    assert suite.imu_sample(12000, moving, g, (-6.0, 0.0, 0.0)).diff_pressure_hpa == pytest.approx(head, rel=1e-3)
    assert suite.imu_sample(16000, s, g, (10.0, 0.0, 0.0)).diff_pressure_hpa == 0.0, "tailwind: the pitot reads 0"


SCENARIO = """
[home]
lat_deg = 47.0
lon_deg = 8.0
alt_m = 400.0
[world]
{world}
[[vehicle]]
sysid = 1
start_ne_m = [0.0, 0.0]
speed_m_s = 3.0
waypoints_ne_alt_m = [[0.0, 0.0, 10.0]]
"""


def test_world_wind_keys() -> None:
    s = parse_scenario(SCENARIO.format(world='wind_speed_m_s = 6.5\nwind_from_deg = 90\nturbulence = "moderate"\n'
                                       "gust = { start_s = 20, duration_s = 3, amplitude_m_s = 4, from_deg = 45 }"))
    assert s.world.wind == WindConfig(6.5, 90.0, "moderate", Gust(20.0, 3.0, 4.0, 45.0))
    assert parse_scenario(SCENARIO.format(world="seed = 2")).world.wind == WindConfig()


@pytest.mark.parametrize(
    ("world", "message"),
    [
        ("wind_speed_m_s = -1", "x.toml: world.wind_speed_m_s: must be >= 0, got -1"),
        ("wind_from_deg = 361", "x.toml: world.wind_from_deg: must be <= 360, got 361"),
        ("wind_from_deg = -5", "x.toml: world.wind_from_deg: must be >= 0, got -5"),
        ('turbulence = "strong"', "x.toml: world.turbulence: unknown intensity 'strong'; expected one of none, light, "
         "moderate, severe"),
        ("gust = { start_s = 1, duration_s = 0, amplitude_m_s = 3, from_deg = 0 }",
         "x.toml: world.gust.duration_s: must be > 0, got 0"),
        ("gust = { start_s = 1, duration_s = 2, amplitude_m_s = 3 }", "x.toml: world.gust.from_deg: missing key"),
        ("wind_sped_m_s = 3", "x.toml: world.wind_sped_m_s: unknown key (did you mean 'wind_speed_m_s'?)"),
    ],
)  # fmt: skip
def test_bad_wind_keys_name_the_key(world: str, message: str) -> None:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(SCENARIO.format(world=world), "x.toml")
    assert str(err.value) == message


def test_flags_override_the_file() -> None:
    s = parse_scenario(SCENARIO.format(world='wind_speed_m_s = 2\nwind_from_deg = 10\nturbulence = "severe"'))
    w = with_wind_flags(s, "5@270", None).world.wind
    assert (w.speed_m_s, w.from_deg, w.turbulence) == (5.0, 270.0, "severe")
    assert with_wind_flags(s, None, "none").world.wind.turbulence == "none"
    assert with_wind_flags(s).world.wind == s.world.wind


@pytest.mark.parametrize(
    ("wind", "turbulence", "flag"),
    [("-3@90", None, "--wind"), ("3@370", None, "--wind"), ("3", None, "--wind"), ("fast@90", None, "--wind"),
     (None, "gale", "--turbulence")],
)  # fmt: skip
def test_bad_flags_are_one_line_errors(
    wind: str | None, turbulence: str | None, flag: str, tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["--pty-dir", str(tmp_path), "--duration-s", "0"]
    argv += [f"--wind={wind}"] if wind is not None else []  # '=': argparse would take "-3@90" for an option
    argv += ["--turbulence", turbulence] if turbulence is not None else []
    assert plant_main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"ruav-plant: command line: {flag}: "), err
    assert not (tmp_path / "veh1").exists(), "nothing started"


def test_ruav_sim_checks_the_flags_before_starting_anything(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    from ruav_sim.runner import main as sim_main

    out = tmp_path / "out"
    assert sim_main(["scenarios/paper_case1.toml", "--wind", "5@400", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ruav-sim: command line: --wind: direction must be in [0, 360]")
    assert not out.exists()


def test_state_unchanged_on_ground_in_wind() -> None:
    # the skids hold a disarmed vehicle in 10 m/s of wind
    sim = Simulation(windy(WindConfig(10.0, 0.0, "moderate")), seed=1)
    start = sim.vehicles[0].state
    for _ in range(250):
        sim.advance()
    end: RotorcraftState = sim.vehicles[0].state
    assert end.on_ground and end.position_ned_m == start.position_ned_m
