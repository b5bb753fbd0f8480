"""One MAVLink policy for the FCC and the gcs library (hil_bridge.mavlink_policy): each fact is stated once and
both sides read it from there."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

import gcs
from fcc import commander
from fcc.control.loops import wrap_pi
from fcc.gcs_link import signing as fcc_signing
from fcc.guidance import point_nav
from fcc.mission.items import MissionItem, validate_item
from gcs import items as gcs_items
from gcs import signing as gcs_signing
from gcs import telemetry as gcs_telemetry
from hil_bridge import mavlink_policy as policy


def test_mavlink2_is_forced() -> None:
    assert os.environ.get("MAVLINK20") == "1"


def test_the_mode_table_is_one() -> None:
    assert commander.FlightMode is policy.FlightMode
    assert {int(m): m.name for m in commander.FlightMode} == gcs_telemetry.RUAV_MODES
    assert gcs_telemetry.RUAV_MODES[3] == "MISSION"


def test_signing_is_one_implementation(tmp_path: Path) -> None:
    assert fcc_signing.load_key is policy.load_key
    key = tmp_path / "key"
    key.write_text("correct horse battery staple\n")
    assert gcs_signing.load_key(key) == policy.load_key(key) == fcc_signing.load_key(key)
    with pytest.raises(gcs.SigningKeyError) as exc:
        gcs_signing.load_key(tmp_path / "missing")
    assert isinstance(exc.value, gcs.GcsError) and isinstance(exc.value, policy.SigningKeyError)
    assert "cannot read the signing key" in str(exc.value)


def test_the_mission_frames_are_one_table() -> None:
    assert gcs_items.GLOBAL_FRAMES is policy.GLOBAL_FRAMES and gcs_items.LOCAL_FRAMES is policy.LOCAL_FRAMES
    lat, lon = round(47.397742e7), round(8.545594e7)
    for frame in policy.GLOBAL_FRAMES:
        item = MissionItem(0, frame, mavlink.MAV_CMD_NAV_WAYPOINT, param4=math.nan, x=lat, y=lon, z=10.0)
        expected = mavlink.MAV_MISSION_UNSUPPORTED_FRAME if frame in policy.TERRAIN_FRAMES else \
            mavlink.MAV_MISSION_ACCEPTED  # fmt: skip
        assert validate_item(item, 1) == expected, frame  # no terrain model: terrain frames are refused by name
        assert gcs_items.waypoint(47.397742, 8.545594, 10.0, frame=frame).is_global


def test_wrap_pi_is_one_with_one_convention() -> None:
    assert point_nav.wrap_pi is wrap_pi
    assert wrap_pi(math.pi) == math.pi and wrap_pi(-math.pi) == -math.pi  # [-pi, pi]
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
