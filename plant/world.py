"""The world around the vehicles: obstacles (static and moving), the range sensor, ADS-B traffic, clearances.

Conventions (docs/plant-world.md): horizontal positions are (north, east) metres from home; altitudes are metres
above home (up positive, = -z NED); bearings and yaw are radians clockwise from north. Obstacles are vertical
cylinders between `min_alt_m` and `max_alt_m` (the ground and no top by default); a vehicle is a vertical cylinder
of its main-rotor radius and `vehicle_height_m`, centred on its position. The sensors' queries (range scan, traffic)
work on all obstacles (and vehicles) at once with numpy; the clearance monitor, run every step, on plain floats
for a few vehicle-target pairs (a numpy call's overhead is then more than the loop: docs/scale.md), on arrays
beyond.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_bridge.contract import OBSTACLE_SECTORS, ObstacleScan, TrafficReport
from hil_bridge.geo import LocalFrame
from plant.scenario import MovingObstacle, Scenario, StaticObstacle

SECTOR_INCREMENT_DEG = 360.0 / OBSTACLE_SECTORS  # 5 deg
RANGE_MIN_M = 0.2  # the scan's declared min_distance (ObstacleScan's default)
ON_GROUND_Z_NED_M = -0.5  # a vehicle with z_ned above this (lower than 0.5 m above home) is on the ground
VEHICLE_ICAO_BASE = 0x100000  # ICAO address of a RUAV = base + sysid
OBSTACLE_ICAO_BASE = 0x200000  # of a transponder-equipped mover = base + its number in the [[obstacle]] list (from 1)
FLOAT_PAIRS_MAX = 40  # vehicle-target pairs up to which the clearance monitor loops on floats (docs/scale.md)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_SECTOR_OFFSETS_RAD = np.radians(np.arange(OBSTACLE_SECTORS) * SECTOR_INCREMENT_DEG)
_SECTOR_UNIT = np.column_stack((np.cos(_SECTOR_OFFSETS_RAD), np.sin(_SECTOR_OFFSETS_RAD)))  # at yaw 0, (72, 2)


def _frozen(a: ArrayLike, dtype: type = np.float64) -> NDArray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, slots=True, eq=False)
class ObstacleSet:
    """Every obstacle at one instant, in the scenario's [[obstacle]] order; arrays are read-only."""

    centers_ne_m: FloatArray  # (N, 2)
    radii_m: FloatArray  # (N,)
    velocities_ne_m_s: FloatArray  # (N, 2); zero for static ones
    known: BoolArray  # (N,) in the fence
    transponder: BoolArray  # (N,) reported as ADS-B traffic
    moving: BoolArray  # (N,)
    min_alt_m: FloatArray  # (N,) bottom of the cylinder above home
    max_alt_m: FloatArray  # (N,) top (inf: no top)
    alt_m: FloatArray  # (N,) the altitude a transponder reports (movers); NaN for static ones

    def __len__(self) -> int:
        return int(self.radii_m.shape[0])


class _Movers:
    """Precomputed polylines of all moving obstacles; positions in plain floats (called every step by the
    clearance monitor: a handful of movers costs less in a loop than in numpy's per-call overhead)."""

    def __init__(self, movers: list[MovingObstacle]) -> None:
        # (vertices, cumulative length at each vertex, unit direction of each segment) per mover
        self._paths: list[tuple[list[list[float]], list[float], list[list[float]]]] = []
        for o in movers:
            p = np.array(o.path_ne_m + ((o.path_ne_m[0],) if o.loop else ()), dtype=float)
            seg = np.diff(p, axis=0)
            seg_len = np.hypot(seg[:, 0], seg[:, 1])
            with np.errstate(invalid="ignore", divide="ignore"):
                dirs = np.where(seg_len[:, None] > 0.0, seg / seg_len[:, None], 0.0)
            cum = np.concatenate(([0.0], np.cumsum(seg_len)))
            self._paths.append((p.tolist(), cum.tolist(), dirs.tolist()))
        self._speed = [float(o.speed_m_s) for o in movers]
        self._loop = [bool(o.loop) for o in movers]

    def at(self, t_s: float) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
        """(positions, velocities) north/east of every mover at t_s: along its path and back (or round a loop)."""
        positions, velocities = [], []
        for (verts, cum, dirs), speed, loop in zip(self._paths, self._speed, self._loop, strict=True):
            length = cum[-1]
            u = (speed * t_s) % (length if loop else 2.0 * length)
            forward = loop or u <= length
            s = u if forward else 2.0 * length - u
            seg = min(sum(1 for c in cum[1:] if c <= s), len(dirs) - 1)  # the segment s lies on
            dn, de = dirs[seg]
            offset = s - cum[seg]
            positions.append((verts[seg][0] + offset * dn, verts[seg][1] + offset * de))
            v = (1.0 if forward else -1.0) * speed
            velocities.append((v * dn, v * de))
        return positions, velocities


class World:
    """Queries on the scenario's world at a time t_s (seconds of simulated time since the start).

    vehicle_height_m: the vertical extent of a vehicle, for "overlapping heights" (docs/paper.md, docs/plant-world.md).
    """

    def __init__(self, scenario: Scenario, *, vehicle_height_m: float = 1.0) -> None:
        if not vehicle_height_m > 0.0:
            raise ValueError(f"vehicle_height_m must be > 0, got {vehicle_height_m}")
        self.scenario = scenario
        self.vehicle_height_m = float(vehicle_height_m)
        self.range_max_m = scenario.world.range_sensor_max_m
        self.range_noise_m = scenario.world.range_sensor_noise_m
        self.adsb_range_m = scenario.world.adsb_range_m
        self.sysids = tuple(v.sysid for v in scenario.vehicles)
        obs = scenario.obstacles
        moving = [isinstance(o, MovingObstacle) for o in obs]
        self._moving_idx = np.flatnonzero(np.array(moving, dtype=bool))
        self._movers = _Movers([o for o in obs if isinstance(o, MovingObstacle)])
        centers = np.zeros((len(obs), 2))
        for i, o in enumerate(obs):
            if isinstance(o, StaticObstacle):
                centers[i] = o.center_ne_m
        self._static_centers = centers
        self._radii = _frozen([o.radius_m for o in obs])
        self._known = _frozen([isinstance(o, StaticObstacle) and o.known for o in obs], bool)
        self._transponder = _frozen([isinstance(o, MovingObstacle) and o.transponder for o in obs], bool)
        self._moving = _frozen(moving, bool)
        self._min_alt = _frozen([o.min_alt_m for o in obs])
        self._max_alt = _frozen([o.max_alt_m for o in obs])
        self._alt = _frozen([o.alt_m if isinstance(o, MovingObstacle) else math.nan for o in obs])
        self._static_zero_vel = _frozen(np.zeros((len(obs), 2)))
        self._static_set = self._make_set(_frozen(self._static_centers), self._static_zero_vel)
        self._cache: tuple[float, ObstacleSet] | None = None
        # (t_s, every centre at t_s) for obstacle_centers_at; NaN: no time yet (the movers' entries are filled per t_s)
        self._centers_cache: tuple[float, list[tuple[float, float]]] = (math.nan, [(n, e) for n, e in centers.tolist()])

    @property
    def n_obstacles(self) -> int:
        return len(self.scenario.obstacles)

    def _make_set(self, centers: FloatArray, velocities: FloatArray) -> ObstacleSet:
        return ObstacleSet(
            centers_ne_m=centers,
            radii_m=self._radii,
            velocities_ne_m_s=velocities,
            known=self._known,
            transponder=self._transponder,
            moving=self._moving,
            min_alt_m=self._min_alt,
            max_alt_m=self._max_alt,
            alt_m=self._alt,
        )

    def obstacles_at(self, t_s: float) -> ObstacleSet:
        """Every obstacle at t_s, the movers advanced along their paths (the last answer is cached by t_s)."""
        if not self._moving_idx.size:
            return self._static_set
        cached = self._cache
        if cached is not None and cached[0] == t_s:
            return cached[1]
        pos, vel = self._movers.at(t_s)
        centers = self._static_centers.copy()
        centers[self._moving_idx] = pos
        velocities = np.zeros_like(centers)
        velocities[self._moving_idx] = vel
        centers.setflags(write=False)
        velocities.setflags(write=False)
        out = self._make_set(centers, velocities)
        self._cache = (t_s, out)
        return out

    def obstacle_centers_at(self, t_s: float) -> list[tuple[float, float]]:
        """Every obstacle's centre (north, east) at t_s as plain floats (the clearance monitor's, every step);
        the same values as ``obstacles_at(t_s).centers_ne_m``."""
        cached_t, centers = self._centers_cache
        if cached_t == t_s or not self._moving_idx.size:
            return centers
        centers = list(centers)
        for k, pos in zip(self._moving_idx.tolist(), self._movers.at(t_s)[0], strict=True):
            centers[k] = pos
        self._centers_cache = (t_s, centers)
        return centers

    def height_overlap(self, altitudes_m: ArrayLike) -> BoolArray:
        """(V, N): does the height band of a vehicle at each altitude (above home) overlap each obstacle's?"""
        half = 0.5 * self.vehicle_height_m
        a = np.asarray(altitudes_m, dtype=float).reshape(-1)[:, None]
        return (a + half > self._min_alt[None, :]) & (a - half < self._max_alt[None, :])

    def range_scan(
        self,
        time_usec: int,
        t_s: float,
        own_index: int,
        positions_ne_m: ArrayLike,
        yaw_rad: float,
        vehicle_radius_m: float,
        *,
        altitudes_m: ArrayLike | None = None,
        rng: np.random.Generator | None = None,
    ) -> ObstacleScan:
        """The onboard 360 deg range sensor of vehicle `own_index`: 72 sectors of 5 deg in MAV_FRAME_BODY_FRD.

        Sector i's centre ray points at yaw + 5 i deg (0 = the nose, clockwise); its distance is from the vehicle's
        centre to the nearest obstacle surface or other vehicle (a circle of vehicle_radius_m) along that ray, inf
        beyond range_sensor_max_m, 0 when the centre is inside one. positions_ne_m is (V, 2) north/east, or (V, 3)
        NED, whose third column then gives the altitudes; with altitudes (or `altitudes_m`, above home) only what
        overlaps the vehicle's height is seen. With `rng` the scenario's range_sensor_noise_m is added.
        """
        pos = np.asarray(positions_ne_m, dtype=float)
        if pos.ndim != 2 or pos.shape[1] not in (2, 3):
            raise ValueError(f"positions_ne_m must be (V, 2) or (V, 3), got shape {pos.shape}")
        alt: FloatArray | None = None
        if altitudes_m is not None:
            alt = np.asarray(altitudes_m, dtype=float).reshape(-1)
        elif pos.shape[1] == 3:
            alt = -pos[:, 2]
        ne = pos[:, :2]
        obs = self.obstacles_at(t_s)
        n_obs = len(obs)
        # targets: the obstacles, then every vehicle (own one masked out) as a circle of vehicle_radius_m
        centers = np.concatenate((obs.centers_ne_m, ne))
        radii = np.concatenate((obs.radii_m, np.full(len(ne), float(vehicle_radius_m))))
        keep = np.ones(len(radii), dtype=bool)
        keep[n_obs + own_index] = False
        if alt is not None:
            a, half = alt[own_index], 0.5 * self.vehicle_height_m
            keep[:n_obs] &= (a + half > self._min_alt) & (a - half < self._max_alt)
            keep[n_obs:] &= np.abs(alt - a) < self.vehicle_height_m
        d = centers[keep] - ne[own_index]  # (C, 2)
        radii = radii[keep]

        dist = np.full(OBSTACLE_SECTORS, np.inf)
        if len(radii):
            cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
            rays = _SECTOR_UNIT @ np.array(((cy, sy), (-sy, cy)))  # (72, 2) north/east unit vectors
            tca = rays @ d.T  # distance along each ray to the point nearest each centre (72, C)
            dd = (d * d).sum(axis=1)
            r2 = radii * radii
            disc = (r2 - dd) + tca * tca  # r^2 - (distance of the centre from the ray)^2
            hit = (disc >= 0.0) & (tca > 0.0)
            t = np.where(hit, tca - np.sqrt(np.maximum(disc, 0.0)), np.inf)
            inside = dd <= r2
            if inside.any():
                t[:, inside] = 0.0  # inside one: in contact, every sector reads 0
            dist = t.min(axis=1)
        if rng is not None and self.range_noise_m > 0.0:
            finite = np.isfinite(dist)
            dist[finite] = np.maximum(dist[finite] + self.range_noise_m * rng.standard_normal(int(finite.sum())), 0.0)
        dist[dist > self.range_max_m] = np.inf
        return ObstacleScan(
            time_usec=time_usec,
            distances_m=tuple(dist.tolist()),
            min_distance_m=RANGE_MIN_M,
            max_distance_m=self.range_max_m,
            increment_deg=SECTOR_INCREMENT_DEG,
            angle_offset_deg=0.0,
        )

    def traffic_for(
        self,
        own_index: int,
        t_s: float,
        positions_ned_m: ArrayLike,
        velocities_ned_m_s: ArrayLike,
        frame: LocalFrame,
    ) -> list[TrafficReport]:
        """ADS-B traffic vehicle `own_index` receives: the other vehicles (ICAO 0x100000 + sysid, callsign
        RUAV<sysid>) and the transponder-equipped movers (ICAO 0x200000 + obstacle number, callsign OBST<number>)
        within adsb_range_m, vehicles first, each in scenario order.

        positions and velocities are (V, 3) NED; the range is then the slant range. (V, 2) north/east arrays are
        accepted too: the range is then horizontal, and the vehicles' reports carry no valid altitude (home
        altitude, with ``altitude_valid`` false) and no climb rate.
        """
        pos = np.asarray(positions_ned_m, dtype=float)
        vel = np.asarray(velocities_ned_m_s, dtype=float)
        v = len(self.sysids)
        if pos.ndim != 2 or pos.shape[0] != v or pos.shape[1] not in (2, 3) or vel.shape[0:1] != (v,):
            raise ValueError(f"positions and velocities must be ({v}, 3) NED or ({v}, 2), got {pos.shape}, {vel.shape}")
        has_alt = pos.shape[1] == 3
        if not has_alt:
            pos = np.column_stack((pos, np.zeros(v)))
        if vel.shape[1] == 2:
            vel = np.column_stack((vel, np.zeros(v)))
        own = pos[own_index]
        reports: list[TrafficReport] = []
        in_range = np.linalg.norm(pos - own, axis=1) <= self.adsb_range_m
        in_range[own_index] = False
        for j in np.flatnonzero(in_range).tolist():
            n, e, d = pos[j].tolist()
            vn, ve, vd = vel[j].tolist()
            geo = frame.to_geodetic(n, e, d)
            sysid = self.sysids[j]
            reports.append(
                TrafficReport(
                    icao_address=VEHICLE_ICAO_BASE + sysid,
                    lat_deg=geo.lat_deg,
                    lon_deg=geo.lon_deg,
                    altitude_msl_m=geo.alt_msl_m,
                    course_rad=math.atan2(ve, vn) % (2.0 * math.pi),
                    ground_speed_m_s=math.hypot(vn, ve),
                    climb_rate_m_s=-vd,
                    callsign=f"RUAV{sysid}",
                    altitude_valid=has_alt,
                )
            )
        if self._transponder.any():
            obs = self.obstacles_at(t_s)
            up = -obs.alt_m - own[2] if has_alt else np.zeros(len(obs))
            rel = np.column_stack((obs.centers_ne_m - own[:2], up))
            near = obs.transponder & (np.linalg.norm(rel, axis=1) <= self.adsb_range_m)
            for k in np.flatnonzero(near).tolist():
                n, e = obs.centers_ne_m[k].tolist()
                vn, ve = obs.velocities_ne_m_s[k].tolist()
                geo = frame.to_geodetic(n, e, -float(obs.alt_m[k]))
                reports.append(
                    TrafficReport(
                        icao_address=OBSTACLE_ICAO_BASE + k + 1,
                        lat_deg=geo.lat_deg,
                        lon_deg=geo.lon_deg,
                        altitude_msl_m=geo.alt_msl_m,
                        course_rad=math.atan2(ve, vn) % (2.0 * math.pi),
                        ground_speed_m_s=math.hypot(vn, ve),
                        climb_rate_m_s=0.0,
                        callsign=f"OBST{k + 1}",
                    )
                )
        return reports


@dataclass(frozen=True, slots=True)
class VehicleClearance:
    sysid: int
    collisions: int  # contact events with obstacles or other vehicles
    min_clearance_m: float  # to any obstacle surface or other vehicle, radii subtracted; inf if never airborne
    min_clearance_t_s: float  # when (NaN if never)


@dataclass(frozen=True, slots=True)
class ClearanceSummary:
    vehicles: tuple[VehicleClearance, ...]
    collisions: int  # events in the run: a vehicle-vehicle contact counts once, not once per vehicle
    min_separation_m: float  # horizontal distance between the centres of any two airborne vehicles at overlapping
    min_separation_t_s: float  # heights (inf / NaN if never)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready (inf and NaN become None), in the summary.json vocabulary of docs/cli.md."""

        def num(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {
            "vehicles": [
                {
                    "sysid": v.sysid,
                    "collisions": v.collisions,
                    "min_clearance_m": num(v.min_clearance_m),
                    "min_clearance_t_s": num(v.min_clearance_t_s),
                }
                for v in self.vehicles
            ],
            "collisions": self.collisions,
            "min_separation_m": num(self.min_separation_m),
            "min_separation_t_s": num(self.min_separation_t_s),
        }


class ClearanceMonitor:
    """Per-vehicle minimum clearance and collision events over a run (call `update` every step).

    Clearance to an obstacle = horizontal distance to its surface minus the vehicle radius; to another vehicle =
    horizontal distance between centres minus both radii; both only at overlapping heights and only for vehicles
    in the air (z_ned <= -0.5 m; the other vehicle too). A collision is a clearance below zero; an event is counted
    when a pair enters contact, not on every step it stays in contact.
    """

    def __init__(self, world: World, vehicle_radius_m: float) -> None:
        if not vehicle_radius_m > 0.0:
            raise ValueError(f"vehicle_radius_m must be > 0, got {vehicle_radius_m}")
        self.world = world
        self.vehicle_radius_m = r = float(vehicle_radius_m)
        v, n = len(world.sysids), world.n_obstacles
        self._n = n
        self._min = np.full(v, np.inf)
        self._min_t = np.full(v, np.nan)
        self._collisions = np.zeros(v, dtype=np.int64)
        self._run_collisions = 0
        self._contact = np.zeros((v, n + v), dtype=bool)  # the array path's pairs in contact at the last step
        self._contact_pairs: set[tuple[int, int]] = set()  # the float path's: (vehicle, target index)
        # A few pairs cost less in a Python loop than in the array path's ~25 numpy calls (about 100 us a step
        # whatever the size); many pairs, less in arrays (docs/scale.md). Both give the same clearances (the float
        # path's hypot may differ in the last bit) and the same events.
        self._floats = v * (n + v) <= FLOAT_PAIRS_MAX
        # targets = the obstacles, then the vehicles: what to subtract from the centre distance, and who is oneself
        self._radii_sum = np.concatenate((world.obstacles_at(0.0).radii_m + r, np.full(v, 2.0 * r)))
        self._not_self = ~np.eye(v, dtype=bool)
        obs = world.obstacles_at(0.0)
        self._lo, self._hi = obs.min_alt_m, obs.max_alt_m
        self._obstacle_sums = (obs.radii_m + r).tolist()  # the float path's: centre distance minus this
        self._bands = list(zip(obs.min_alt_m.tolist(), obs.max_alt_m.tolist(), strict=True))
        half = 0.5 * world.vehicle_height_m
        # is there a band an airborne vehicle (at 0.5 m or more) might not overlap?
        self._banded = bool(np.any(obs.min_alt_m >= -ON_GROUND_Z_NED_M + half) or np.any(np.isfinite(obs.max_alt_m)))
        self._min_sep = math.inf
        self._min_sep_t = math.nan

    def update(self, t_s: float, positions_ned_m: ArrayLike) -> None:
        """Take every vehicle's NED position at t_s ((V, 3), scenario order)."""
        v = len(self.world.sysids)
        if self._floats and not isinstance(positions_ned_m, np.ndarray):
            pos = positions_ned_m
            if len(pos) != v or any(len(p) != 3 for p in pos):  # type: ignore[arg-type]
                raise ValueError(f"positions_ned_m must be ({v}, 3), got {np.shape(positions_ned_m)}")
            self._update_floats(t_s, pos)  # type: ignore[arg-type]
            return
        pos_array = np.asarray(positions_ned_m, dtype=float)
        if pos_array.shape != (v, 3):
            raise ValueError(f"positions_ned_m must be ({v}, 3), got {pos_array.shape}")
        if self._floats:
            self._update_floats(t_s, pos_array.tolist())
        else:
            self._update_arrays(t_s, pos_array)

    def _update_floats(self, t_s: float, pos: Sequence[Sequence[float]]) -> None:
        v, n = len(pos), self._n
        alt = [-float(p[2]) for p in pos]
        airborne = [a >= -ON_GROUND_Z_NED_M for a in alt]
        if not any(airborne):
            self._contact_pairs.clear()
            return
        centers = self.world.obstacle_centers_at(t_s)
        h, two_r = self.world.vehicle_height_m, 2.0 * self.vehicle_radius_m
        half = 0.5 * h
        hypot = math.hypot
        contact: set[tuple[int, int]] = set()
        sep = math.inf
        for i in range(v):
            if not airborne[i]:
                continue
            pn, pe, a = float(pos[i][0]), float(pos[i][1]), alt[i]
            step_min = math.inf
            for k in range(n):
                if self._banded:
                    lo, hi = self._bands[k]
                    if not (a + half > lo and a - half < hi):
                        continue
                c = hypot(pn - centers[k][0], pe - centers[k][1]) - self._obstacle_sums[k]
                step_min = min(step_min, c)
                if c < 0.0:
                    contact.add((i, k))
            for j in range(v):
                if j == i or not airborne[j] or not abs(a - alt[j]) < h:
                    continue
                c = hypot(pn - float(pos[j][0]), pe - float(pos[j][1])) - two_r
                step_min = min(step_min, c)
                sep = min(sep, c)
                if c < 0.0:
                    contact.add((i, n + j))
            if step_min < self._min[i]:
                self._min[i] = step_min
                self._min_t[i] = t_s
        for i, target in contact - self._contact_pairs:  # contacts that began at this step
            self._collisions[i] += 1
            self._run_collisions += 1 if target < n or i < target - n else 0  # a pair of vehicles counts once
        self._contact_pairs = contact
        if sep + two_r < self._min_sep:
            self._min_sep = sep + two_r
            self._min_sep_t = t_s

    def _update_arrays(self, t_s: float, pos: FloatArray) -> None:
        v, n = len(pos), self._n
        alt = -pos[:, 2]
        airborne = alt >= -ON_GROUND_Z_NED_M
        if not airborne.any():
            self._contact[:] = False
            return
        # distances from every vehicle to every target (the obstacles, then the vehicles), as complex numbers
        targets = np.concatenate((self.world.obstacles_at(t_s).centers_ne_m, pos[:, :2])) if n else pos[:, :2].copy()
        z = targets.view(np.complex128)[:, 0]
        clear = np.abs(z[n:, None] - z) - self._radii_sum  # (V, N + V)
        # who counts: airborne vehicles at overlapping heights, not oneself
        h = self.world.vehicle_height_m
        valid = np.empty((v, n + v), dtype=bool)
        if n:
            if self._banded:
                a = alt[:, None]
                valid[:, :n] = (a + 0.5 * h > self._lo) & (a - 0.5 * h < self._hi)
            else:
                valid[:, :n] = True  # from the ground up, no top: every airborne vehicle overlaps
        valid[:, n:] = (np.abs(alt[:, None] - alt) < h) & self._not_self
        valid[:, n:] &= airborne
        valid &= airborne[:, None]
        clear[~valid] = np.inf

        step_min = clear.min(axis=1)
        better = step_min < self._min
        if better.any():
            self._min[better] = step_min[better]
            self._min_t[better] = t_s
        contact = clear < 0.0
        new = contact & ~self._contact
        if new.any():
            self._collisions += new.sum(axis=1)
            self._run_collisions += int(new[:, :n].sum()) + int(new[:, n:].sum()) // 2  # a pair appears twice
        self._contact = contact
        if v > 1:
            sep = float(clear[:, n:].min()) + 2.0 * self.vehicle_radius_m
            if sep < self._min_sep:
                self._min_sep = sep
                self._min_sep_t = t_s

    def summary(self) -> ClearanceSummary:
        return ClearanceSummary(
            vehicles=tuple(
                VehicleClearance(
                    sysid=s,
                    collisions=int(self._collisions[i]),
                    min_clearance_m=float(self._min[i]),
                    min_clearance_t_s=float(self._min_t[i]),
                )
                for i, s in enumerate(self.world.sysids)
            ),
            collisions=self._run_collisions,
            min_separation_m=self._min_sep,
            min_separation_t_s=self._min_sep_t,
        )


__all__ = [
    "OBSTACLE_ICAO_BASE",
    "ON_GROUND_Z_NED_M",
    "SECTOR_INCREMENT_DEG",
    "VEHICLE_ICAO_BASE",
    "ClearanceMonitor",
    "ClearanceSummary",
    "ObstacleSet",
    "VehicleClearance",
    "World",
]
