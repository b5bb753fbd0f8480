"""A scenario's plans as a ground station uploads them: each vehicle's mission and the known obstacles as fence.

The one plan builder: ``ruav-sim`` uploads these through the mission protocol, and the in-process lane
(``ruav_sim.inprocess``) and flight tests (tests/flight_harness.py) store the same items in their FCCs, as the upload
would (``as_stored``).
"""

from __future__ import annotations

from collections.abc import Iterable

from fcc.gcs_link.mission_protocol import item_from_int
from fcc.mission import MissionItem
from gcs import items as gi
from hil_bridge.geo import LocalFrame
from plant.scenario import Scenario, VehicleSpec


def mission_for(spec: VehicleSpec, frame: LocalFrame) -> list[gi.MissionItem]:
    """Take-off at the start, the speed, the scenario's waypoints, a landing at the last one."""
    start = frame.to_geodetic(spec.start_ne_m[0], spec.start_ne_m[1], 0.0)
    first_alt = spec.waypoints_ne_alt_m[0][2]
    items = [gi.takeoff(first_alt, start.lat_deg, start.lon_deg), gi.change_speed(spec.speed_m_s)]
    for n, e, alt in spec.waypoints_ne_alt_m:
        p = frame.to_geodetic(n, e, 0.0)
        items.append(gi.waypoint(p.lat_deg, p.lon_deg, alt))
    last = frame.to_geodetic(spec.waypoints_ne_alt_m[-1][0], spec.waypoints_ne_alt_m[-1][1], 0.0)
    items.append(gi.land(last.lat_deg, last.lon_deg))
    return items


def fence_for(scenario: Scenario, frame: LocalFrame) -> list[gi.MissionItem]:
    """The obstacles on the map: the static ones marked known (the others are for the sensors to find)."""
    out = []
    for obs in scenario.static_obstacles:
        if obs.known:
            p = frame.to_geodetic(obs.center_ne_m[0], obs.center_ne_m[1], 0.0)
            out.append(gi.fence_circle(p.lat_deg, p.lon_deg, obs.radius_m, inclusion=False))
    return out


def as_stored(items: Iterable[gi.MissionItem], mission_type: int) -> tuple[MissionItem, ...]:
    """The items as an FCC stores them once uploaded: each MISSION_ITEM_INT the upload would send (seq = position in
    the plan), decoded by the FCC's own mission protocol."""
    return tuple(item_from_int(it.to_message(seq, 1, 1, mission_type)) for seq, it in enumerate(items))
