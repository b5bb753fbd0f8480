"""The JSBSim backend against the custom model (issue 7): trim, step responses, ground, errors, silence."""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import pytest

from plant.dynamics import Dynamics, RotorControls, RotorcraftState, SmallHelicopter, blade_pitch_rad, jsbsim_model
from plant.dynamics.jsbsim_model import JSBSimHelicopter, JSBSimModelError
from plant.dynamics.trim import euler_from_quat, hover_trim

pytestmark = pytest.mark.skipif(importlib.util.find_spec("jsbsim") is None, reason="jsbsim not installed")

DT_S = 0.004


@pytest.fixture(scope="module")
def jsb() -> JSBSimHelicopter:
    return JSBSimHelicopter()


@pytest.fixture(scope="module")
def trim() -> tuple[RotorControls, RotorcraftState]:
    return hover_trim()


def fly(model: Dynamics, start: RotorcraftState, controls: RotorControls, steps: int) -> list[RotorcraftState]:
    s = replace(start)  # a new object: the JSBSim model re-initializes from it
    out = []
    for _ in range(steps):
        s = model.step(s, controls, DT_S)
        out.append(s)
    return out


def climb_accel_m_s2(model: Dynamics, start: RotorcraftState, controls: RotorControls) -> float:
    """Mean upward acceleration over the first 0.2 s with these controls held."""
    tr = fly(model, start, controls, 50)
    return -(tr[-1].velocity_ned_m_s[2] - start.velocity_ned_m_s[2]) / (50 * DT_S)


def test_hover_collectives_agree(jsb: JSBSimHelicopter, trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, start = trim
    # The custom model's trim held on JSBSim: nearly no vertical acceleration.
    assert abs(climb_accel_m_s2(jsb, start, controls)) < 0.1
    # JSBSim's own hover collective by a secant on the vertical acceleration (it is nearly linear in collective).
    c0, c1 = controls.collective - 0.05, controls.collective + 0.05
    a0 = climb_accel_m_s2(jsb, start, replace(controls, collective=c0))
    a1 = climb_accel_m_s2(jsb, start, replace(controls, collective=c1))
    c_jsb = c0 - a0 * (c1 - c0) / (a1 - a0)
    p = jsb.params
    pitch_custom = blade_pitch_rad(p, controls)[0]
    pitch_jsb = blade_pitch_rad(p, replace(controls, collective=c_jsb))[0]
    assert abs(pitch_jsb - pitch_custom) < 0.10 * abs(pitch_custom)
    assert abs(c_jsb - controls.collective) < 0.10 * abs(controls.collective)


def _t63_s(signal: list[float], settle_from: int) -> float:
    """Time to first reach 63 % of the value averaged from `settle_from` to the end."""
    final = sum(signal[settle_from:]) / len(signal[settle_from:])
    for k, x in enumerate(signal):
        if x / final >= 0.632:
            return (k + 1) * DT_S
    return math.inf


@pytest.mark.parametrize(
    ("channel", "read", "settle_from", "steps"),
    [
        ("collective", lambda s: -s.velocity_ned_m_s[2], 499, 500),  # climb rate (slow heave: value at 2 s)
        ("lateral_cyclic", lambda s: s.body_rates_frd_rad_s[0], 250, 500),  # roll rate
        ("longitudinal_cyclic", lambda s: s.body_rates_frd_rad_s[1], 250, 500),  # pitch rate
    ],
)
def test_step_responses_agree(
    jsb: JSBSimHelicopter,
    trim: tuple[RotorControls, RotorcraftState],
    channel: str,
    read: Callable[[RotorcraftState], float],
    settle_from: int,
    steps: int,
) -> None:
    controls, start = trim
    stepped = replace(controls, **{channel: getattr(controls, channel) + (0.1 if channel == "collective" else 0.05)})
    custom = [read(s) for s in fly(SmallHelicopter(), start, stepped, steps)]
    other = [read(s) for s in fly(jsb, start, stepped, steps)]
    assert custom[settle_from] > 0.0 and other[settle_from] > 0.0  # same sign (+ input, + response)
    t_custom, t_jsb = _t63_s(custom, settle_from), _t63_s(other, settle_from)
    assert 0.5 < t_jsb / t_custom < 2.0, (t_custom, t_jsb)


def test_sits_still_on_the_ground_then_lifts_off(jsb: JSBSimHelicopter) -> None:
    start = RotorcraftState(position_ned_m=(5.0, -3.0, 0.0), on_ground=True)
    tr = fly(jsb, start, RotorControls(), 1250)  # 5 s disarmed
    for s in tr[25:]:
        assert s.on_ground
        assert abs(s.position_ned_m[0] - 5.0) < 0.005 and abs(s.position_ned_m[1] + 3.0) < 0.005  # no slide
        assert abs(s.position_ned_m[2]) < 0.005  # no sink, no bounce
        assert max(abs(v) for v in s.velocity_ned_m_s) < 0.01
        assert abs(euler_from_quat(s.attitude_q)[2]) < 0.005  # no spin from the rotor torque
    late = tr[-250:]
    assert max(abs(a.position_ned_m[2] - b.position_ned_m[2]) for a, b in zip(late, late[1:], strict=False)) < 1e-5
    # Collective well above hover: off the ground and climbing within 2 s.
    up = fly(jsb, tr[-1], RotorControls(0.0, 0.0, 0.2, 0.6), 500)
    assert not up[-1].on_ground
    assert up[-1].position_ned_m[2] < -0.5


def test_one_fdm_per_vehicle(trim: tuple[RotorControls, RotorcraftState]) -> None:
    """Two vehicles stepped in turn by one model keep their own JSBSim instances."""
    controls, start = trim
    model = JSBSimHelicopter()
    a = replace(start, position_ned_m=(0.0, 0.0, -10.0))
    b = RotorcraftState(position_ned_m=(50.0, 0.0, 0.0), on_ground=True)
    for _ in range(100):
        a = model.step(a, controls, DT_S)
        b = model.step(b, RotorControls(), DT_S)
    assert abs(a.position_ned_m[2] + 10.0) < 0.05 and not a.on_ground
    assert b.on_ground and abs(b.position_ned_m[0] - 50.0) < 0.01


def test_missing_aircraft_raises_typed_error(tmp_path: Path) -> None:
    with pytest.raises(JSBSimModelError, match="ruav_xcell60.xml") as info:
        JSBSimHelicopter(root_dir=tmp_path)
    assert info.value.path == tmp_path / "aircraft" / "ruav_xcell60" / "ruav_xcell60.xml"


def test_broken_aircraft_raises_typed_error(tmp_path: Path) -> None:
    path = tmp_path / "aircraft" / "ruav_xcell60" / "ruav_xcell60.xml"
    path.parent.mkdir(parents=True)
    path.write_text("<fdm_config name='ruav_xcell60'><mass_balance>")
    with pytest.raises(JSBSimModelError, match="ruav_xcell60.xml"):
        JSBSimHelicopter(root_dir=tmp_path)


def test_no_jsbsim_chatter(capfd: pytest.CaptureFixture[str], trim: tuple[RotorControls, RotorcraftState]) -> None:
    controls, start = trim
    model = JSBSimHelicopter()
    fly(model, start, controls, 10)
    model.specific_force_frd_m_s2(start, controls)
    out, err = capfd.readouterr()
    assert out == ""
    assert err == ""


def test_specific_force_at_rest_and_in_hover(
    jsb: JSBSimHelicopter, trim: tuple[RotorControls, RotorcraftState]
) -> None:
    g = jsb.params.gravity_m_s2
    s = fly(jsb, RotorcraftState(), RotorControls(), 100)[-1]
    fx, fy, fz = jsb.specific_force_frd_m_s2(s, RotorControls())
    assert abs(fz + g) < 0.05 and abs(fx) < 0.05 and abs(fy) < 0.05
    controls, start = trim
    s = fly(jsb, start, controls, 25)[-1]
    assert abs(math.dist(jsb.specific_force_frd_m_s2(s, controls), (0.0, 0.0, 0.0)) - g) < 0.1


def test_plant_reports_a_missing_aircraft_without_traceback(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from plant import node

    monkeypatch.setattr(jsbsim_model, "ROOT_DIR", tmp_path / "nowhere")
    assert node.main(["--pty-dir", str(tmp_path / "pty"), "--model", "jsbsim"]) == 2
    err = capsys.readouterr().err
    assert "ruav_xcell60.xml" in err and "Traceback" not in err


@pytest.mark.hil
@pytest.mark.slow  # a minute and more on two cores; the cross-checks above run by default
def test_paper_case2_on_the_jsbsim_plant(tmp_path: Path) -> None:
    """The paper's second case through ruav-sim with --model jsbsim (plant and FCC processes over ptys)."""
    import json
    import subprocess
    import sys

    scenario = Path(__file__).resolve().parents[2] / "scenarios" / "paper_case2.toml"
    out = subprocess.run([sys.executable, "-m", "ruav_sim", str(scenario), "--model", "jsbsim", "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=900)  # fmt: skip
    assert "Traceback" not in out.stderr, out.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["collisions"] == 0, out.stdout
    for v in summary["vehicles"]:
        assert v["mission_complete"], out.stdout[-2000:]
        assert v["collisions"] == 0
    assert out.returncode == 0, out.stderr
