"""Scenario files: TOML in the form of docs/plant-world.md, loaded into frozen values with one-line errors.

```toml
[home]                     # required
lat_deg = 47.397742
lon_deg = 8.545594
alt_m = 488.0

[world]                    # optional
seed = 1
range_sensor_max_m = 40.0
adsb_range_m = 500.0

[[vehicle]]                # one or more
sysid = 1
start_ne_m = [-30.0, -50.0]
speed_m_s = 5.0
waypoints_ne_alt_m = [[-30.0, 30.0, 10.0], [40.0, 30.0, 10.0]]

[[obstacle]]               # static: center_ne_m; moving: path_ne_m
center_ne_m = [35.0, 0.0]
radius_m = 2.5
known = true
```

docs/plant-world.md lists every key with its type and default. Every error is a `ScenarioError` whose message is
one line naming the file and the key, e.g. ``case.toml: vehicle[2].speed_m_s: expected a number, got a string``
(tables of an array are counted from 1).
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from hil_bridge.geo import GeoPoint
from plant.wind import TURBULENCE_LEVELS, Gust, WindConfig

NE = tuple[float, float]
NEAlt = tuple[float, float, float]


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message is one line naming the file and the key."""


@dataclass(frozen=True, slots=True)
class VehicleSpec:
    """One RUAV: where it starts (on the ground) and the mission it flies."""

    sysid: int
    start_ne_m: NE
    speed_m_s: float
    waypoints_ne_alt_m: tuple[NEAlt, ...]
    start_heading_deg: float = 0.0  # clockwise from north

    @property
    def planned_length_m(self) -> float:
        """Horizontal length of the polyline from the take-off point through the waypoints (docs/cli.md)."""
        length = 0.0
        n0, e0 = self.start_ne_m
        for n1, e1, _ in self.waypoints_ne_alt_m:
            length += math.hypot(n1 - n0, e1 - e0)
            n0, e0 = n1, e1
        return length


@dataclass(frozen=True, slots=True)
class StaticObstacle:
    """A vertical cylinder standing on the ground from `min_alt_m` up to `max_alt_m` (above home; inf = no top)."""

    center_ne_m: NE
    radius_m: float
    known: bool = True  # uploaded as a fence exclusion circle; False: the range sensor is the only way to learn it
    min_alt_m: float = 0.0
    max_alt_m: float = math.inf


@dataclass(frozen=True, slots=True)
class MovingObstacle:
    """A vertical cylinder moving along a polyline at a constant speed, starting at its first point at t = 0.

    By default the path is flown back and forth (ping-pong); with `loop` it is a closed loop (last point back to
    the first). `alt_m` is the altitude above home it reports over ADS-B when it has a transponder.
    """

    path_ne_m: tuple[NE, ...]
    speed_m_s: float
    radius_m: float
    transponder: bool = False  # reported as ADSB_VEHICLE; False: sensed only
    loop: bool = False
    min_alt_m: float = 0.0
    max_alt_m: float = math.inf
    alt_m: float = 10.0


Obstacle = StaticObstacle | MovingObstacle


@dataclass(frozen=True, slots=True)
class WorldSettings:
    """The optional [world] table."""

    seed: int = 0  # the run's seed unless the command line gives one
    range_sensor_max_m: float = 40.0
    range_sensor_noise_m: float = 0.0  # sigma of the range scan's noise, when the world is given a generator
    adsb_range_m: float = 500.0
    wind: WindConfig = field(default_factory=WindConfig)  # wind_speed_m_s, wind_from_deg, turbulence, gust


@dataclass(frozen=True, slots=True)
class Scenario:
    name: str  # the file's stem (or the name given to parse_scenario)
    home: GeoPoint
    vehicles: tuple[VehicleSpec, ...]
    obstacles: tuple[Obstacle, ...] = ()  # in file order
    world: WorldSettings = field(default_factory=WorldSettings)
    description: str = ""
    source: str = "<string>"  # the path it was loaded from

    @property
    def seed(self) -> int:
        """The [world] seed (0 when the file gives none)."""
        return self.world.seed

    @property
    def static_obstacles(self) -> tuple[StaticObstacle, ...]:
        return tuple(o for o in self.obstacles if isinstance(o, StaticObstacle))

    @property
    def moving_obstacles(self) -> tuple[MovingObstacle, ...]:
        return tuple(o for o in self.obstacles if isinstance(o, MovingObstacle))

    def vehicle_index(self, sysid: int) -> int:
        for i, v in enumerate(self.vehicles):
            if v.sysid == sysid:
                return i
        raise KeyError(f"no vehicle with sysid {sysid} in {self.source}")


DEFAULT_HOME = GeoPoint(47.397742, 8.545594, 488.0)  # the paper scenarios' home (Zurich, PX4 SITL's default)
DEFAULT_SPACING_M = 10.0
DEFAULT_HOVER_ALT_M = 10.0


def default_scenario(vehicles: int = 1) -> Scenario:
    """The world without a scenario file: `vehicles` RUAVs (sysid 1..N) on the ground 10 m apart along east from
    home, nose north, each with one waypoint 10 m above its start; no obstacles; seed 0."""
    if isinstance(vehicles, bool) or not isinstance(vehicles, int) or not 1 <= vehicles <= 255:
        raise ScenarioError(f"<default>: vehicles: must be an integer in [1, 255], got {vehicles!r}")
    specs = tuple(
        VehicleSpec(
            sysid=i + 1,
            start_ne_m=(0.0, DEFAULT_SPACING_M * i),
            speed_m_s=5.0,
            waypoints_ne_alt_m=((0.0, DEFAULT_SPACING_M * i, DEFAULT_HOVER_ALT_M),),
        )
        for i in range(vehicles)
    )
    return Scenario(name="default", home=DEFAULT_HOME, vehicles=specs, source="<default>")


# --- loading ---------------------------------------------------------------------------------------------------


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and check a scenario file. Raises ScenarioError (one line, naming the file and the key)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such scenario file") from None
    except IsADirectoryError:
        raise ScenarioError(f"{p}: is a directory, not a scenario file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read: {exc}") from None
    return parse_scenario(text, str(p))


def parse_scenario(text: str, name: str = "<string>") -> Scenario:
    """Parse scenario TOML; `name` stands for the file in error messages (its stem names the scenario)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{name}: TOML syntax error: {exc}") from None
    r = _Reader(name)
    r.keys(doc, "", _TOP_KEYS, required=("home", "vehicle"))

    home_t = r.table(doc, "", "home")
    r.keys(home_t, "home", _HOME_KEYS, required=_HOME_KEYS)
    home = GeoPoint(
        lat_deg=r.number(home_t, "home", "lat_deg", lo=-90.0, hi=90.0),
        lon_deg=r.number(home_t, "home", "lon_deg", lo=-180.0, hi=180.0),
        alt_msl_m=r.number(home_t, "home", "alt_m"),
    )

    world = WorldSettings()
    if "world" in doc:
        wt = r.table(doc, "", "world")
        r.keys(wt, "world", _WORLD_KEYS)
        world = WorldSettings(
            seed=r.integer(wt, "world", "seed", lo=0) if "seed" in wt else 0,
            range_sensor_max_m=r.number(wt, "world", "range_sensor_max_m", default=40.0, positive=True),
            range_sensor_noise_m=r.number(wt, "world", "range_sensor_noise_m", default=0.0, lo=0.0),
            adsb_range_m=r.number(wt, "world", "adsb_range_m", default=500.0, positive=True),
            wind=_wind(r, wt),
        )

    vehicles: list[VehicleSpec] = []
    seen_sysids: dict[int, str] = {}
    for where, vt in r.array_of_tables(doc, "vehicle", required=True):
        r.keys(vt, where, _VEHICLE_KEYS, required=("sysid", "start_ne_m", "speed_m_s", "waypoints_ne_alt_m"))
        sysid = r.integer(vt, where, "sysid", lo=1, hi=255)
        if sysid in seen_sysids:
            raise r.error(f"{where}.sysid", f"duplicate sysid {sysid} (also {seen_sysids[sysid]})")
        seen_sysids[sysid] = where
        vehicles.append(
            VehicleSpec(
                sysid=sysid,
                start_ne_m=r.vector(vt, where, "start_ne_m", 2),  # type: ignore[arg-type]
                speed_m_s=r.number(vt, where, "speed_m_s", positive=True),
                waypoints_ne_alt_m=r.vectors(vt, where, "waypoints_ne_alt_m", 3, min_count=1),  # type: ignore[arg-type]
                start_heading_deg=r.number(vt, where, "start_heading_deg", default=0.0),
            )
        )

    obstacles: list[Obstacle] = []
    for where, ot in r.array_of_tables(doc, "obstacle"):
        obstacles.append(_obstacle(r, ot, where))

    description = r.string(doc, "", "description", default="")
    return Scenario(
        name=Path(name).stem if name != "<string>" else name,
        home=home,
        vehicles=tuple(vehicles),
        obstacles=tuple(obstacles),
        world=world,
        description=description,
        source=name,
    )


_TOP_KEYS = ("home", "world", "vehicle", "obstacle", "description")
_HOME_KEYS = ("lat_deg", "lon_deg", "alt_m")
_WORLD_KEYS = ("seed", "range_sensor_max_m", "range_sensor_noise_m", "adsb_range_m", "wind_speed_m_s", "wind_from_deg",
               "turbulence", "gust")
_GUST_KEYS = ("start_s", "duration_s", "amplitude_m_s", "from_deg")


def _turbulence(r: _Reader, value: str, where: str) -> str:
    if value not in TURBULENCE_LEVELS:
        close = difflib.get_close_matches(value, TURBULENCE_LEVELS, n=1, cutoff=0.6)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise r.error(where, f"unknown intensity {value!r}{hint}; expected one of {', '.join(TURBULENCE_LEVELS)}")
    return value


def _wind(r: _Reader, wt: Mapping[str, Any]) -> WindConfig:
    gust = None
    if "gust" in wt:
        gt = r.table(wt, "world", "gust")
        r.keys(gt, "world.gust", _GUST_KEYS, required=_GUST_KEYS)
        gust = Gust(
            start_s=r.number(gt, "world.gust", "start_s", lo=0.0),
            duration_s=r.number(gt, "world.gust", "duration_s", positive=True),
            amplitude_m_s=r.number(gt, "world.gust", "amplitude_m_s", lo=0.0),
            from_deg=r.number(gt, "world.gust", "from_deg", lo=0.0, hi=360.0),
        )
    return WindConfig(
        speed_m_s=r.number(wt, "world", "wind_speed_m_s", default=0.0, lo=0.0),
        from_deg=r.number(wt, "world", "wind_from_deg", default=0.0, lo=0.0, hi=360.0),
        turbulence=_turbulence(r, r.string(wt, "world", "turbulence", "none"), "world.turbulence"),
        gust=gust,
    )


def with_wind_flags(scenario: Scenario, wind: str | None = None, turbulence: str | None = None) -> Scenario:
    """The scenario with the command line's `--wind SPEED@FROM_DEG` and `--turbulence LEVEL` over its [world]
    wind (None: keep the file's). Raises ScenarioError (one line, naming the flag)."""
    cfg = scenario.world.wind
    r = _Reader("command line")
    if wind is not None:
        speed_text, at, from_text = wind.partition("@")
        try:
            speed, from_deg = float(speed_text), float(from_text)
        except ValueError:
            raise r.error("--wind", f"expected SPEED@FROM_DEG (m/s, degrees), e.g. 5@270, got {wind!r}") from None
        if not at or not (math.isfinite(speed) and speed >= 0.0):
            raise r.error("--wind", f"speed must be a number >= 0 (m/s) before '@', got {wind!r}")
        if not 0.0 <= from_deg <= 360.0:
            raise r.error("--wind", f"direction must be in [0, 360] degrees (from, clockwise from north), got {wind!r}")
        cfg = replace(cfg, speed_m_s=speed, from_deg=from_deg)
    if turbulence is not None:
        cfg = replace(cfg, turbulence=_turbulence(r, turbulence, "--turbulence"))
    return replace(scenario, world=replace(scenario.world, wind=cfg))
_VEHICLE_KEYS = ("sysid", "start_ne_m", "speed_m_s", "waypoints_ne_alt_m", "start_heading_deg")
_STATIC_KEYS = ("center_ne_m", "radius_m", "known", "min_alt_m", "max_alt_m")
_MOVING_KEYS = ("path_ne_m", "speed_m_s", "radius_m", "transponder", "loop", "min_alt_m", "max_alt_m", "alt_m")


def _obstacle(r: _Reader, ot: Mapping[str, Any], where: str) -> Obstacle:
    static, moving = "center_ne_m" in ot, "path_ne_m" in ot
    if static and moving:
        raise r.error(where, "has both center_ne_m (static) and path_ne_m (moving); give one")
    if not static and not moving:
        r.keys(ot, where, _STATIC_KEYS + _MOVING_KEYS)  # a misspelt center/path key gets its suggestion first
        raise r.error(where, "needs center_ne_m (a static obstacle) or path_ne_m (a moving one)")
    own, other, kind = (_STATIC_KEYS, _MOVING_KEYS, "moving") if static else (_MOVING_KEYS, _STATIC_KEYS, "static")
    for key in ot:
        if key not in own and key in other:
            raise r.error(f"{where}.{key}", f"is a key of {kind} obstacles, not of this one")
    r.keys(ot, where, own, required=("center_ne_m", "radius_m") if static else ("path_ne_m", "speed_m_s", "radius_m"))
    radius = r.number(ot, where, "radius_m", positive=True)
    min_alt = r.number(ot, where, "min_alt_m", default=0.0)
    max_alt = r.number(ot, where, "max_alt_m", default=math.inf, allow_inf=True)
    if max_alt <= min_alt:
        raise r.error(f"{where}.max_alt_m", f"must be above min_alt_m ({max_alt} <= {min_alt})")
    if static:
        return StaticObstacle(
            center_ne_m=r.vector(ot, where, "center_ne_m", 2),  # type: ignore[arg-type]
            radius_m=radius,
            known=r.boolean(ot, where, "known", default=True),
            min_alt_m=min_alt,
            max_alt_m=max_alt,
        )
    path = r.vectors(ot, where, "path_ne_m", 2, min_count=2)
    if all(p == path[0] for p in path):
        raise r.error(f"{where}.path_ne_m", "all points are the same; a moving obstacle needs a path of some length")
    return MovingObstacle(
        path_ne_m=path,  # type: ignore[arg-type]
        speed_m_s=r.number(ot, where, "speed_m_s", positive=True),
        radius_m=radius,
        transponder=r.boolean(ot, where, "transponder", default=False),
        loop=r.boolean(ot, where, "loop", default=False),
        min_alt_m=min_alt,
        max_alt_m=max_alt,
        alt_m=r.number(ot, where, "alt_m", default=10.0),
    )


_MISSING = object()


def _type_name(value: object) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a float", str: "a string", list: "an array", dict: "a table"}
    for t, n in names.items():
        if type(value) is t:
            return n
    return type(value).__name__


class _Reader:
    """Typed access to the parsed TOML with errors that name the file and the key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, where: str, problem: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: {where}: {problem}" if where else f"{self.source}: {problem}")

    def keys(
        self, table: Mapping[str, Any], where: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()
    ) -> None:
        for key in table:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
                hint = f" (did you mean '{close[0]}'?)" if close else f" (known keys: {', '.join(allowed)})"
                raise self.error(_join(where, key), f"unknown key{hint}")
        for key in required:
            if key not in table:
                raise self.error(_join(where, key), "missing key")

    def _get(self, table: Mapping[str, Any], key: str, default: object) -> object:
        value = table.get(key, _MISSING)
        if value is _MISSING:
            if default is _MISSING:
                raise AssertionError(f"required key {key} not checked")  # keys() checks required ones first
            return default
        return value

    def table(self, doc: Mapping[str, Any], where: str, key: str) -> Mapping[str, Any]:
        value = doc[key]
        if not isinstance(value, dict):
            raise self.error(_join(where, key), f"expected a table ([{key}]), got {_type_name(value)}")
        return value

    def array_of_tables(
        self, doc: Mapping[str, Any], key: str, required: bool = False
    ) -> list[tuple[str, Mapping[str, Any]]]:
        value = doc.get(key, [])
        if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
            raise self.error(key, f"expected an array of tables ([[{key}]]), got {_type_name(value)}")
        if required and not value:
            raise self.error(key, f"at least one [[{key}]] is needed")
        return [(f"{key}[{i}]", t) for i, t in enumerate(value, start=1)]

    def number(
        self,
        table: Mapping[str, Any],
        where: str,
        key: str,
        default: object = _MISSING,
        *,
        positive: bool = False,
        lo: float | None = None,
        hi: float | None = None,
        allow_inf: bool = False,
    ) -> float:
        value = self._get(table, key, default)
        name = _join(where, key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(name, f"expected a number, got {_type_name(value)} ({value!r})")
        x = float(value)
        if math.isnan(x) or (math.isinf(x) and not allow_inf):
            raise self.error(name, f"expected a finite number, got {x}")
        if positive and x <= 0.0:
            raise self.error(name, f"must be > 0, got {x:g}")
        if lo is not None and x < lo:
            raise self.error(name, f"must be >= {lo:g}, got {x:g}")
        if hi is not None and x > hi:
            raise self.error(name, f"must be <= {hi:g}, got {x:g}")
        return x

    def integer(
        self, table: Mapping[str, Any], where: str, key: str, *, lo: int | None = None, hi: int | None = None
    ) -> int:
        value = self._get(table, key, _MISSING)
        name = _join(where, key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"expected an integer, got {_type_name(value)} ({value!r})")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise self.error(name, f"must be in [{lo}, {hi}], got {value}")
        return value

    def boolean(self, table: Mapping[str, Any], where: str, key: str, default: bool) -> bool:
        value = self._get(table, key, default)
        if not isinstance(value, bool):
            raise self.error(_join(where, key), f"expected true or false, got {_type_name(value)} ({value!r})")
        return value

    def string(self, table: Mapping[str, Any], where: str, key: str, default: str) -> str:
        value = self._get(table, key, default)
        if not isinstance(value, str):
            raise self.error(_join(where, key), f"expected a string, got {_type_name(value)}")
        return value

    def _vec(self, value: object, name: str, length: int) -> tuple[float, ...]:
        if not isinstance(value, list):
            raise self.error(name, f"expected an array of {length} numbers, got {_type_name(value)} ({value!r})")
        if len(value) != length:
            raise self.error(name, f"expected {length} numbers, got {len(value)}")
        out: list[float] = []
        for x in value:
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise self.error(name, f"expected finite numbers, got {_type_name(x)} ({x!r})")
            out.append(float(x))
        return tuple(out)

    def vector(self, table: Mapping[str, Any], where: str, key: str, length: int) -> tuple[float, ...]:
        return self._vec(self._get(table, key, _MISSING), _join(where, key), length)

    def vectors(
        self, table: Mapping[str, Any], where: str, key: str, length: int, min_count: int
    ) -> tuple[tuple[float, ...], ...]:
        value = self._get(table, key, _MISSING)
        name = _join(where, key)
        if not isinstance(value, list):
            raise self.error(name, f"expected an array of points ({length} numbers each), got {_type_name(value)}")
        if len(value) < min_count:
            what = "is empty" if not value else f"has {len(value)} point(s)"
            raise self.error(name, f"{what}; at least {min_count} needed")
        return tuple(self._vec(v, f"{name}[{i}]", length) for i, v in enumerate(value, start=1))


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


__all__ = [
    "MovingObstacle",
    "Obstacle",
    "Scenario",
    "ScenarioError",
    "StaticObstacle",
    "VehicleSpec",
    "WorldSettings",
    "default_scenario",
    "load_scenario",
    "parse_scenario",
    "with_wind_flags",
]
