"""Plan files: QGC WPL 110 text (through pymavlink's ``mavwp``) and QGroundControl ``.plan`` JSON, read and written.

* **QGC WPL 110**: a mission only, one item per line (``seq current frame command p1 p2 p3 p4 x y z autocontinue``,
  tab-separated, after a ``QGC WPL 110`` line). Read with ``mavwp.MAVWPLoader``; written by a ``mavwp`` loader
  whose ``save`` keeps all the precision (7 decimals of latitude and longitude = the degE7 on the wire, 9
  significant digits of params = a float32), so a download written and uploaded again is the same plan.
  Item 0 is the first item as it is (no home item: the vehicle is generic).
* **QGroundControl .plan** (``fileType: Plan``, version 1): ``mission.items`` of type SimpleItem (params with
  ``null`` for NaN; DO_JUMP targets by ``doJumpId``), ``geoFence`` circles and polygons (inclusion or exclusion)
  and ``breachReturn``, ``rallyPoints.points`` and ``plannedHomePosition``. Complex items (surveys, landing
  patterns) are refused with a message: QGroundControl can convert them to simple items.

``read_plan_file`` picks the format from the content; ``write_plan_file`` from the name (``.plan``: JSON, anything
else: WPL, which holds a mission only). Errors are ``PlanFileError`` naming the file and the line or item.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pymavlink import mavwp  # the gcs package has set MAVLINK20 before this imports mavutil
from pymavlink.dialects.v20 import common as mavlink

from gcs.errors import PlanFileError
from gcs.items import (
    CIRCLE_COMMANDS,
    POLYGON_VERTEX_COMMANDS,
    MissionItem,
    fence_circle,
    fence_polygon,
    fence_return_point,
    position_scale,
    rally_point,
)
from hil_bridge.mavlink_policy import RELATIVE_ALT_FRAMES

M = mavlink
PLAN_GROUND_STATION = "ruav-gcs"


@dataclass(frozen=True, slots=True)
class PlannedHome:
    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclass(frozen=True, slots=True)
class Plan:
    """The three plans of a vehicle; ``fence``/``rally`` None: the file says nothing about them (left as they are)."""

    mission: tuple[MissionItem, ...] = ()
    fence: tuple[MissionItem, ...] | None = None
    rally: tuple[MissionItem, ...] | None = None
    home: PlannedHome | None = None


# --- QGC WPL 110 ---------------------------------------------------------------------------------------------------
def _fmt(v: float) -> str:
    if math.isnan(v):
        return "nan"
    return f"{v:.9g}"


def _fmt_position(v: float, scale: float) -> str:
    if scale == 1e7:
        return f"{v:.7f}"
    if scale == 1e4:
        return f"{v:.4f}"
    return _fmt(v)


class _PreciseLoader(mavwp.MAVWPLoader):
    def save(self, filename: str) -> None:  # mavwp's own writes "%f": six decimals, a decimetre
        with open(filename, "w") as f:
            f.write("QGC WPL 110\n")
            for w in self.wpoints:
                scale = position_scale(w.command, w.frame)
                f.write("\t".join([
                    str(w.seq), str(int(w.current)), str(w.frame), str(w.command), _fmt(w.param1), _fmt(w.param2),
                    _fmt(w.param3), _fmt(w.param4), _fmt_position(w.x, scale), _fmt_position(w.y, scale), _fmt(w.z),
                    str(int(w.autocontinue)),
                ]) + "\n")  # fmt: skip


def read_wpl(path: Path) -> tuple[MissionItem, ...]:
    loader = mavwp.MAVWPLoader()
    try:
        loader.load(str(path))
    except FileNotFoundError as exc:
        raise PlanFileError(f"{path}: no such file") from exc
    except OSError as exc:
        raise PlanFileError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    except mavwp.MAVWPError as exc:
        raise PlanFileError(f"{path}: {exc.message}") from exc
    except (ValueError, IndexError) as exc:
        raise PlanFileError(f"{path}: malformed waypoint line ({exc})") from exc
    items = []
    for i, w in enumerate(loader.wpoints):  # mavwp numbers the items in file order, as MAVProxy uploads them
        try:
            items.append(MissionItem.from_values(w.command, w.frame, (w.param1, w.param2, w.param3, w.param4), w.x,
                                                 w.y, w.z, bool(w.autocontinue), bool(w.current)))  # fmt: skip
        except ValueError as exc:
            raise PlanFileError(f"{path}: item {i}: {exc}") from exc
    return tuple(items)


def write_wpl(path: Path, items: Sequence[MissionItem]) -> None:
    loader = _PreciseLoader()
    for seq, it in enumerate(items):
        loader.add(it.to_float_message(seq, 0, 0, M.MAV_MISSION_TYPE_MISSION))
    try:
        loader.save(str(path))
    except OSError as exc:
        raise PlanFileError(f"{path}: cannot write ({exc.strerror or exc})") from exc


# --- QGroundControl .plan --------------------------------------------------------------------------------------------
def _num(v: Any, where: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"{where}: {v!r} is not a number")
    return float(v)


def _latlon(v: Any, where: str, n: int = 2) -> list[float]:
    if not isinstance(v, list) or len(v) < n:
        raise ValueError(f"{where}: expected [{', '.join(['lat', 'lon', 'alt'][:n])}]")
    out = [_num(x, where) for x in v[:n]]
    if not all(math.isfinite(x) for x in out[:2]):
        raise ValueError(f"{where}: latitude and longitude must be finite numbers")
    return out


def _mission_from_json(items_json: Any) -> tuple[MissionItem, ...]:
    if not isinstance(items_json, list):
        raise ValueError("mission.items: expected a list")
    raw: list[tuple[dict, list[float]]] = []
    jump_ids: dict[int, int] = {}
    for i, it in enumerate(items_json):
        where = f"mission item {i + 1}"
        if not isinstance(it, dict):
            raise ValueError(f"{where}: expected an object")
        kind = it.get("type")
        if kind == "ComplexItem":
            raise ValueError(f"{where}: complex item {it.get('complexItemType', '?')!r} is not supported "
                             "(QGroundControl can convert it to simple items)")  # fmt: skip
        if kind != "SimpleItem":
            raise ValueError(f"{where}: unknown item type {kind!r}")
        params = it.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise ValueError(f"{where}: 'params' must be a list of 7 numbers (null for NaN)")
        values = [_num(p, where) for p in params]
        for key in ("command", "frame"):
            if not isinstance(it.get(key), int) or isinstance(it.get(key), bool):
                raise ValueError(f"{where}: {key!r} must be an integer")
        jump_id = it.get("doJumpId")
        if isinstance(jump_id, int) and jump_id > 0:
            jump_ids[jump_id] = len(raw)
        raw.append((it, values))
    out = []
    for i, (it, v) in enumerate(raw):
        where = f"mission item {i + 1}"
        if it["command"] == M.MAV_CMD_DO_JUMP:  # param1 names the target by its doJumpId, not its seq
            target = int(v[0]) if math.isfinite(v[0]) else -1
            if target not in jump_ids:
                raise ValueError(f"{where}: DO_JUMP to doJumpId {v[0]:g}, which no item has")
            v = [float(jump_ids[target]), *v[1:]]
        out.append(MissionItem.from_values(it["command"], it["frame"], v[:4], v[4] if math.isfinite(v[4]) else 0.0,
                                           v[5] if math.isfinite(v[5]) else 0.0, v[6],
                                           bool(it.get("autoContinue", True))))  # fmt: skip
    return tuple(out)


def _fence_from_json(fence: Any) -> tuple[MissionItem, ...]:
    if not isinstance(fence, dict):
        raise ValueError("geoFence: expected an object")
    out: list[MissionItem] = []
    for i, poly in enumerate(fence.get("polygons", [])):
        where = f"geoFence polygon {i + 1}"
        if not isinstance(poly, dict) or not isinstance(poly.get("polygon"), list):
            raise ValueError(f"{where}: expected {{'polygon': [[lat, lon], ...], 'inclusion': true|false}}")
        pts = [tuple(_latlon(p, where)) for p in poly["polygon"]]
        out += fence_polygon(pts, inclusion=bool(poly.get("inclusion", True)))
    for i, circ in enumerate(fence.get("circles", [])):
        where = f"geoFence circle {i + 1}"
        c = circ.get("circle") if isinstance(circ, dict) else None
        if not isinstance(c, dict):
            raise ValueError(f"{where}: expected {{'circle': {{'center': [lat, lon], 'radius': r}}, ...}}")
        lat, lon = _latlon(c.get("center"), where)
        radius = _num(c.get("radius"), where)
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"{where}: the radius must be a positive number of metres")
        out.append(fence_circle(lat, lon, radius, inclusion=bool(circ.get("inclusion", True))))
    if fence.get("breachReturn") is not None:
        lat, lon, alt = _latlon(fence["breachReturn"], "geoFence breachReturn", 3)
        out.append(fence_return_point(lat, lon, alt if math.isfinite(alt) else 0.0))
    return tuple(out)


def _rally_from_json(rally: Any) -> tuple[MissionItem, ...]:
    if not isinstance(rally, dict) or not isinstance(rally.get("points", []), list):
        raise ValueError("rallyPoints: expected {'points': [[lat, lon, alt], ...]}")
    out = []
    for i, p in enumerate(rally.get("points", [])):
        lat, lon, alt = _latlon(p, f"rally point {i + 1}", 3)
        out.append(rally_point(lat, lon, alt if math.isfinite(alt) else 0.0))
    return tuple(out)


def read_qgc_plan(path: Path) -> Plan:
    try:
        text = path.read_text()
    except FileNotFoundError as exc:
        raise PlanFileError(f"{path}: no such file") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise PlanFileError(f"{path}: cannot read ({exc})") from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanFileError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from exc
    try:
        if not isinstance(data, dict) or data.get("fileType") != "Plan":
            raise ValueError("not a QGroundControl plan (fileType must be 'Plan')")
        mission = data.get("mission")
        if not isinstance(mission, dict):
            raise ValueError("no 'mission' object")
        items = _mission_from_json(mission.get("items", []))
        home = None
        if mission.get("plannedHomePosition") is not None:
            lat, lon, alt = _latlon(mission["plannedHomePosition"], "plannedHomePosition", 3)
            home = PlannedHome(lat, lon, alt if math.isfinite(alt) else 0.0)
        fence = _fence_from_json(data["geoFence"]) if data.get("geoFence") is not None else None
        rally = _rally_from_json(data["rallyPoints"]) if data.get("rallyPoints") is not None else None
    except ValueError as exc:
        raise PlanFileError(f"{path}: {exc}") from exc
    return Plan(items, fence, rally, home)


def _null(v: float) -> float | None:
    return None if math.isnan(v) else v


def _mission_to_json(items: Sequence[MissionItem]) -> list[dict]:
    out = []
    for seq, it in enumerate(items):
        x, y = it.position_values()
        p1 = float(int(it.param1) + 1) if it.command == M.MAV_CMD_DO_JUMP and math.isfinite(it.param1) else it.param1
        d: dict[str, Any] = {
            "autoContinue": it.autocontinue,
            "command": it.command,
            "doJumpId": seq + 1,
            "frame": it.frame,
            "params": [_null(p1), _null(it.param2), _null(it.param3), _null(it.param4), x, y, _null(it.z)],
            "type": "SimpleItem",
        }
        if it.is_global:
            rel = it.frame in RELATIVE_ALT_FRAMES
            d.update({"AMSLAltAboveTerrain": None, "Altitude": _null(it.z), "AltitudeMode": 1 if rel else 2})
        out.append(d)
    return out


def _fence_to_json(items: Sequence[MissionItem]) -> dict:
    polygons, circles, breach = [], [], None
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in POLYGON_VERTEX_COMMANDS:
            n = int(it.param1) if math.isfinite(it.param1) else 0
            run = items[i : i + n]
            if n < 3 or len(run) < n or any(v.command != it.command for v in run):
                raise ValueError(f"fence item {i}: a polygon of {n} vertices is not complete")
            polygons.append({"inclusion": it.command == M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                             "polygon": [[v.lat_deg, v.lon_deg] for v in run], "version": 1})  # fmt: skip
            i += n
            continue
        if it.command in CIRCLE_COMMANDS:
            circles.append({"circle": {"center": [it.lat_deg, it.lon_deg], "radius": it.param1},
                            "inclusion": it.command == M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, "version": 1})  # fmt: skip
        elif it.command == M.MAV_CMD_NAV_FENCE_RETURN_POINT:
            breach = [it.lat_deg, it.lon_deg, it.z]
        else:
            raise ValueError(f"fence item {i}: {it.command_name} has no place in a .plan geofence")
        i += 1
    out: dict[str, Any] = {"circles": circles, "polygons": polygons, "version": 2}
    if breach is not None:
        out["breachReturn"] = breach
    return out


def write_qgc_plan(path: Path, plan: Plan) -> None:
    home = plan.home
    if home is None:
        first = next((it for it in plan.mission if it.is_global and (it.x or it.y)), None)
        home = PlannedHome(first.lat_deg, first.lon_deg, 0.0) if first is not None else PlannedHome(0.0, 0.0, 0.0)
    try:
        fence = _fence_to_json(plan.fence or ())
        for it in plan.rally or ():
            if it.command != M.MAV_CMD_NAV_RALLY_POINT:
                raise ValueError(f"rally item {it.command_name} has no place in a .plan")
    except ValueError as exc:
        raise PlanFileError(f"{path}: {exc}") from exc
    data = {
        "fileType": "Plan",
        "geoFence": fence,
        "groundStation": PLAN_GROUND_STATION,
        "mission": {
            "cruiseSpeed": 5.0,
            "firmwareType": M.MAV_AUTOPILOT_GENERIC,
            "hoverSpeed": 5.0,
            "items": _mission_to_json(plan.mission),
            "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m],
            "vehicleType": M.MAV_TYPE_HELICOPTER,
            "version": 2,
        },
        "rallyPoints": {"points": [[it.lat_deg, it.lon_deg, it.z] for it in plan.rally or ()], "version": 2},
        "version": 1,
    }
    try:
        path.write_text(json.dumps(data, indent=4, allow_nan=False) + "\n")
    except (OSError, ValueError) as exc:
        raise PlanFileError(f"{path}: cannot write ({exc})") from exc


# --- either --------------------------------------------------------------------------------------------------------
def read_plan_file(path: Path) -> Plan:
    """A .plan (JSON) or a QGC WPL file (mission only), told apart by the content."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            head = f.read(64).lstrip()
    except FileNotFoundError as exc:
        raise PlanFileError(f"{path}: no such file") from exc
    except OSError as exc:
        raise PlanFileError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    if head.startswith(b"{"):
        return read_qgc_plan(path)
    if head.startswith(b"QGC WPL"):
        return Plan(read_wpl(path))
    raise PlanFileError(f"{path}: neither a QGroundControl .plan (JSON) nor a QGC WPL 110 file")


def write_plan_file(path: Path, plan: Plan) -> None:
    path = Path(path)
    if path.suffix.lower() == ".plan":
        write_qgc_plan(path, plan)
    else:
        write_wpl(path, plan.mission)
