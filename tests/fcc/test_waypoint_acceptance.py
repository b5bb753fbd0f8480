"""A waypoint flown through is passed at its acceptance radius or at its finish line (NAV_FINISH_RAD_M); one flown to
a stop only at its acceptance radius. The commander is fed estimates directly: the acceptance is its logic alone."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from fcc.commander import Commander, CommanderParams, CommandResult, FlightMode
from fcc.guidance import passed_finish_line
from fcc.mission import MissionItem
from fcc.nav_state import NavState
from hil_bridge.geo import GeoPoint, LocalFrame

FRAME = LocalFrame(GeoPoint(47.4, 8.5, 400.0))
REL_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def test_the_finish_line_is_the_perpendicular_through_the_waypoint_bounded() -> None:
    leg = ((0.0, 0.0), (20.0, 0.0))  # north along e = 0
    assert passed_finish_line(*leg, (20.0, 6.0), within_m=10.0)  # on the line, 6 m aside
    assert passed_finish_line(*leg, (23.0, -4.0), within_m=10.0)  # past it
    assert not passed_finish_line(*leg, (19.9, 0.5), within_m=10.0)  # short of it, however near
    assert not passed_finish_line(*leg, (21.0, 12.0), within_m=10.0)  # past it, too far aside
    assert not passed_finish_line(*leg, (21.0, 1.0), within_m=0.0)  # 0 turns it off
    assert not passed_finish_line((5.0, 5.0), (5.0, 5.0), (6.0, 5.0), within_m=10.0)  # no leg, no line
    # the line's orientation follows the leg: east-going here
    assert passed_finish_line((0.0, 0.0), (0.0, 20.0), (7.0, 20.5), within_m=10.0)
    assert not passed_finish_line((0.0, 0.0), (0.0, 20.0), (7.0, 19.5), within_m=10.0)


def _item(seq: int, north_m: float, east_m: float, hold_s: float = 0.0,
          command: int = mavlink.MAV_CMD_NAV_WAYPOINT) -> MissionItem:  # fmt: skip
    geo = FRAME.to_geodetic(north_m, east_m, 0.0)
    return MissionItem(seq, REL_INT, command, param1=hold_s, param4=math.nan,
                       x=round(geo.lat_deg * 1e7), y=round(geo.lon_deg * 1e7), z=10.0)  # fmt: skip


def _at(north_m: float, east_m: float, t_s: float) -> NavState:
    return NavState(int(t_s * 1e6), (north_m, east_m, -10.0), (4.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def _flying(params: CommanderParams, mission: tuple[MissionItem, ...]) -> Commander:
    c = Commander(params)
    c.frame, c.home_ned_m, c.armed, c.gps_ok = FRAME, (0.0, 0.0, 0.0), True, True
    c.set_mission(mission)
    c.update(_at(0.0, 0.0, 0.0), gps_ok=True, imu_failed=False)
    c.mode = FlightMode.HOLD  # airborne at 10 m
    assert c.start_mission() is CommandResult.ACCEPTED and c.mode == FlightMode.MISSION
    return c


def _fly(c: Commander, track: list[tuple[float, float]]) -> list[int]:
    for k, (n, e) in enumerate(track, start=1):
        c.update(_at(n, e, 0.1 * k), gps_ok=True, imu_failed=False)
    return list(c.reached)


# Past the first waypoint (20, 0) 6 m east of it, outside the 2 m acceptance radius, as a detour would pass it.
DETOUR = [(10.0, 3.0), (18.0, 6.0), (19.5, 6.0), (20.5, 6.0), (22.0, 6.0)]


@pytest.mark.parametrize("finish_radius_m, reached", [(10.0, [0]), (5.0, []), (0.0, [])])
def test_a_waypoint_flown_through_is_passed_at_its_finish_line_within_the_pass_radius(
    finish_radius_m: float, reached: list[int]
) -> None:
    c = _flying(CommanderParams(finish_radius_m=finish_radius_m), (_item(0, 20.0, 0.0), _item(1, 20.0, 30.0)))
    assert _fly(c, DETOUR[:3]) == [], "not before the line"
    assert _fly(c, DETOUR[3:]) == reached
    assert c.sequencer.current_seq == len(reached)


def test_a_waypoint_with_a_hold_or_the_last_is_not_passed_at_its_finish_line() -> None:
    hold = _flying(CommanderParams(), (_item(0, 20.0, 0.0, hold_s=2.0), _item(1, 20.0, 30.0)))
    assert _fly(hold, DETOUR) == []
    last = _flying(CommanderParams(), (_item(0, 20.0, 0.0),))
    assert _fly(last, DETOUR) == []
    assert _fly(last, [(20.5, 1.0)]) == [0], "the acceptance radius still holds"


def test_the_finish_line_is_the_planned_legs_when_the_avoidance_moved_the_legs_start() -> None:
    """NAV_OA_RESTART moves the leg's start to where the avoidance let go, past the waypoint here; the finish line
    stays the planned leg's, so the waypoint is still passed rather than flown back to."""
    c = _flying(CommanderParams(), (_item(0, 20.0, 0.0), _item(1, 20.0, 30.0)))
    _fly(c, DETOUR[:2])
    c._leg_start = (24.0, 6.0)  # as the avoider's let-go sets it
    assert _fly(c, [(24.0, 6.0)]) == [0]


def _speed_at(c: Commander, north_m: float) -> float:
    """The commanded horizontal speed with the vehicle on the line east = 0 at ``north_m``, flying north."""
    sp = c.update(_at(north_m, 0.0, 1.0), gps_ok=True, imu_failed=False)
    assert sp is not None and sp.velocity_ne_m_s is not None
    return math.hypot(*sp.velocity_ne_m_s)


@pytest.mark.parametrize("land_north_m, corner_m_s", [(20.0, 0.0), (28.0, 4.0), (60.0, 5.0)])
def test_a_waypoint_before_a_landing_is_flown_no_faster_than_the_landing_can_be_stopped_for(
    land_north_m: float, corner_m_s: float
) -> None:
    """A plain waypoint followed by a LAND straight on is flown through at no more than sqrt(2 a d), d the next
    leg (a = the guidance's 1 m/s^2 of braking; cruise 5 m/s; flying at 4 m/s). On the waypoint itself (every
    generated mission ends so) that is a stop: flown at cruise into the landing, the vehicle overshot it by 2.7 m
    and came back."""
    c = _flying(CommanderParams(), (_item(0, 20.0, 0.0), _item(1, land_north_m, 0.0,
                                                               command=mavlink.MAV_CMD_NAV_LAND)))  # fmt: skip
    c.speed_m_s = 5.0
    for north_m in (10.0, 16.0, 19.0):  # the braking toward the corner speed, sqrt(v_end^2 + 2 a (d - lag v))
        allowed = min(5.0, math.sqrt(corner_m_s**2 + 2.0 * max(20.0 - north_m - 0.7 * 4.0, 0.0)))
        assert _speed_at(c, north_m) == pytest.approx(allowed, abs=0.05)


@pytest.mark.parametrize("north_m, speed_m_s, lands", [(18.5, 2.0, False), (18.5, 0.3, True), (19.7, 2.0, True),
                                                        (17.0, 0.1, False)])  # fmt: skip
def test_a_landing_begins_once_the_vehicle_has_slowed_within_the_acceptance_radius(
    north_m: float, speed_m_s: float, lands: bool
) -> None:
    """Within the 2 m radius of the landing point, slowed to 0.5 m/s or on the point (0.5 m): the descent begins.
    Handed over at speed, the position hold's slow pull wound the speed loop's integrator up and the vehicle backed
    1.4 m off the point while descending."""
    c = _flying(CommanderParams(), (_item(0, 20.0, 0.0, command=mavlink.MAV_CMD_NAV_LAND),))
    nav = NavState(1_000_000, (north_m, 0.0, -10.0), (speed_m_s, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    c.update(nav, gps_ok=True, imu_failed=False)
    assert (c.mode == FlightMode.LAND) is lands
    assert list(c.reached) == ([0] if lands else [])
