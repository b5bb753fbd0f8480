from __future__ import annotations

from pathlib import Path

import pytest

from fcc.params import ParamError, ParamRegistry, ParamSpec


def registry() -> ParamRegistry:
    return ParamRegistry([
        ParamSpec("NAV_ACC_RAD_M", 2.0, 0.1, 50.0, "m", "waypoint acceptance radius"),
        ParamSpec("OA_ENABLE", 1, 0, 1, "", "obstacle avoidance on", integer=True),
    ])


def test_names_must_fit_param_id() -> None:
    with pytest.raises(ValueError, match="16"):
        ParamSpec("A_NAME_THAT_IS_TOO_LONG", 0, 0, 1, "", "")
    with pytest.raises(ValueError, match="outside"):
        ParamSpec("X", 5, 0, 1, "", "")


def test_out_of_range_is_refused_and_old_value_kept() -> None:
    r = registry()
    assert r.set("NAV_ACC_RAD_M", 3.5) == 3.5
    for bad in (-1.0, 51.0, float("nan")):
        with pytest.raises(ParamError, match="NAV_ACC_RAD_M"):
            r.set("NAV_ACC_RAD_M", bad)
    assert r.get("NAV_ACC_RAD_M") == 3.5
    with pytest.raises(ParamError, match="whole"):
        r.set("OA_ENABLE", 0.5)
    with pytest.raises(ParamError, match="no such"):
        r.set("NOPE", 1)


def test_indices_follow_declaration_order() -> None:
    r = registry()
    assert r.name_at(1) == "OA_ENABLE" and r.index_of("NAV_ACC_RAD_M") == 0
    with pytest.raises(ParamError):
        r.name_at(2)


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    r = registry()
    r.set("NAV_ACC_RAD_M", 4.25)
    r.set("OA_ENABLE", 0)
    r.save(tmp_path / "p.parm")
    fresh = registry()
    assert fresh.load(tmp_path / "p.parm") == []
    assert fresh.values() == r.values()


def test_a_bad_file_changes_nothing(tmp_path: Path) -> None:
    f = tmp_path / "bad.parm"
    f.write_text("NAV_ACC_RAD_M 9\nOA_ENABLE 7\n")
    r = registry()
    with pytest.raises(ParamError, match=r"bad.parm:2: OA_ENABLE"):
        r.load(f)
    assert r.get("NAV_ACC_RAD_M") == 2.0, "all lines are checked before any is applied"
    f.write_text("OTHER_AUTOPILOT 1\nNAV_ACC_RAD_M,3\n")
    assert r.load(f) == [f"{f}:1: unknown parameter OTHER_AUTOPILOT ignored"] and r.get("NAV_ACC_RAD_M") == 3.0
    with pytest.raises(ParamError, match="missing.parm"):
        r.load(tmp_path / "missing.parm")
