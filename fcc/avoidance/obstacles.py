"""The obstacle picture of the FCC: every obstacle it knows of as a circle in the horizontal plane (docs/avoidance.md).

Three sources feed it (docs/paper.md, ODA step 2):

* KNOWN: the fence's circle exclusions (and polygon exclusions, as their circumscribed circle), from the GCS;
* SENSED: the onboard range scan (OBSTACLE_DISTANCE), its hits clustered into circles and tracked scan to scan
  for a velocity (``ScanTracker``);
* TRAFFIC: ADS-B reports of the other RUAVs and of transponder-equipped movers, with their velocity
  (``TrafficTable``).

``fuse`` merges them, dropping a scan cluster that coincides with a fence circle or a traffic target (the fence is
the better source for position and size, ADS-B for velocity). An ``ObstacleSet`` is a frozen set of numpy arrays,
all obstacles at once; its centers hold at ``time_usec`` and movers are extrapolated from there by their velocity
(``ObstacleSet.at``, or the ``at_usec`` argument of ``fcc.avoidance.steering.detect``), so the picture need only be
rebuilt when a scan, a report or a fence arrives, not every control cycle.

Units: metres, m/s, radians (clockwise from north), NED horizontal (north, east), microseconds of simulated time.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fcc.mission.items import FenceCircle, MissionItem, fence_exclusions
from hil_bridge.contract import ObstacleScan, ScanFrame, TrafficReport
from hil_bridge.geo import GeoPoint, LocalFrame

NE = tuple[float, float]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

KNOWN = 1  # from the fence
SENSED = 2  # from the range scan
TRAFFIC = 4  # from ADS-B
ALL_SOURCES = KNOWN | SENSED | TRAFFIC

RUAV_RADIUS_M = 0.775  # X-Cell 60 main-rotor radius (docs/paper.md)


def _ro(a: ArrayLike, dtype: type, shape_tail: tuple[int, ...] = ()) -> NDArray:
    out = np.array(a, dtype=dtype)
    if out.size == 0:
        out = out.reshape((0, *shape_tail))
    out.setflags(write=False)
    return out


def _int_column(a: int | ArrayLike, n: int) -> IntArray:
    """``a`` as N int64s, broadcast only when it must be (the same values: ``np.broadcast_to`` cost more than the
    rest of building one of the picture's sets, which the FCC does some 25 times a second)."""
    if isinstance(a, int):
        return np.full(n, a, dtype=np.int64)
    col = np.asarray(a, dtype=np.int64)
    return col if col.shape == (n,) else np.broadcast_to(col, (n,))


@dataclass(frozen=True, slots=True)
class Obstacle:
    """One obstacle, as ``ObstacleSet.get`` returns it (and as ``steering.passed`` accepts it)."""

    center_ne_m: NE
    radius_m: float
    velocity_ne_m_s: NE = (0.0, 0.0)
    source: int = KNOWN
    id: int = 0


@dataclass(frozen=True, slots=True, eq=False)
class ObstacleSet:
    """N obstacles as circles: read-only arrays, centers at ``time_usec``. An empty set is valid.

    ``ids`` identify an obstacle within its source across rebuilds of the picture (fence item seq, scan track id,
    ICAO address), so the avoider can hold on to the one it is avoiding while indices change.
    """

    centers_ne_m: FloatArray  # (N, 2)
    radii_m: FloatArray  # (N,)
    velocities_ne_m_s: FloatArray  # (N, 2); zero for static ones
    source: IntArray  # (N,) KNOWN | SENSED | TRAFFIC codes
    last_seen_usec: IntArray  # (N,)
    ids: IntArray  # (N,)
    time_usec: int = 0  # the instant the centers refer to
    # derived once at construction, for the per-cycle path: complex centers n + i e, velocities and conjugates
    z: NDArray[np.complex128] = field(init=False, repr=False)
    vz: NDArray[np.complex128] = field(init=False, repr=False)
    vconj: NDArray[np.complex128] = field(init=False, repr=False)
    moving: bool = field(init=False)  # any obstacle with a velocity

    def __post_init__(self) -> None:
        c, v = self.centers_ne_m, self.velocities_ne_m_s
        n = int(self.radii_m.shape[0])
        if c.shape != (n, 2) or v.shape != (n, 2) or self.source.shape != (n,) or self.ids.shape != (n,) or \
                self.last_seen_usec.shape != (n,):  # fmt: skip
            raise ValueError(f"inconsistent obstacle arrays for N={n}: centers {c.shape}, velocities {v.shape}")
        z = c[:, 0] + 1j * c[:, 1]
        vz = v[:, 0] + 1j * v[:, 1]
        vc = vz.conj()
        for a in (z, vz, vc):
            a.setflags(write=False)
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "vz", vz)
        object.__setattr__(self, "vconj", vc)
        object.__setattr__(self, "moving", bool(n and np.any(v != 0.0)))

    @classmethod
    def build(
        cls,
        centers_ne_m: ArrayLike,
        radii_m: ArrayLike,
        velocities_ne_m_s: ArrayLike | None = None,
        source: int | ArrayLike = KNOWN,
        last_seen_usec: int | ArrayLike = 0,
        ids: ArrayLike | None = None,
        time_usec: int = 0,
    ) -> ObstacleSet:
        """From anything array-like; scalars broadcast, velocities default to zero and ids to 0..N-1."""
        r = _ro(radii_m, np.float64).reshape(-1)
        n = r.shape[0]
        c = _ro(centers_ne_m, np.float64, (2,)).reshape(n, 2)
        v = np.zeros((n, 2)) if velocities_ne_m_s is None else np.array(velocities_ne_m_s, dtype=float).reshape(n, 2)
        src = _int_column(source, n)
        seen = _int_column(last_seen_usec, n)
        i = np.arange(n, dtype=np.int64) if ids is None else np.asarray(ids, dtype=np.int64).reshape(n)
        return cls(c, r, _ro(v, np.float64, (2,)), _ro(src, np.int64), _ro(seen, np.int64), _ro(i, np.int64),
                   int(time_usec))  # fmt: skip

    @classmethod
    def empty(cls, time_usec: int = 0) -> ObstacleSet:
        return cls.build(np.zeros((0, 2)), np.zeros(0), time_usec=time_usec)

    def __len__(self) -> int:
        return int(self.radii_m.shape[0])

    def get(self, index: int) -> Obstacle:
        n, e = self.centers_ne_m[index].tolist()
        vn, ve = self.velocities_ne_m_s[index].tolist()
        return Obstacle((n, e), float(self.radii_m[index]), (vn, ve), int(self.source[index]), int(self.ids[index]))

    def index_of(self, source: int, ident: int, hint: int = -1) -> int:
        """The index of the obstacle (source, id), or -1; ``hint``, where it was last, is checked first."""
        if 0 <= hint < len(self) and self.ids.item(hint) == ident and self.source.item(hint) == source:
            return hint
        hit = ((self.ids == ident) & (self.source == source)).nonzero()[0]
        return int(hit[0]) if hit.size else -1

    def at(self, time_usec: int) -> ObstacleSet:
        """The same obstacles with the movers extrapolated to ``time_usec`` (self when nothing moves)."""
        if not self.moving or time_usec == self.time_usec:
            return self
        dt = (time_usec - self.time_usec) * 1e-6
        c = self.centers_ne_m + self.velocities_ne_m_s * dt
        return ObstacleSet(_ro(c, np.float64, (2,)), self.radii_m, self.velocities_ne_m_s, self.source,
                           self.last_seen_usec, self.ids, int(time_usec))  # fmt: skip

    def grown(self, margin_m: float) -> ObstacleSet:
        """The same obstacles with every radius grown by ``margin_m`` (self when it is 0)."""
        if margin_m == 0.0 or not len(self):
            return self
        return ObstacleSet(self.centers_ne_m, _ro(self.radii_m + margin_m, np.float64), self.velocities_ne_m_s,
                           self.source, self.last_seen_usec, self.ids, self.time_usec)  # fmt: skip

    def select(self, mask: ArrayLike) -> ObstacleSet:
        m = np.asarray(mask, dtype=bool)
        return ObstacleSet(_ro(self.centers_ne_m[m], np.float64, (2,)), _ro(self.radii_m[m], np.float64),
                           _ro(self.velocities_ne_m_s[m], np.float64, (2,)), _ro(self.source[m], np.int64),
                           _ro(self.last_seen_usec[m], np.int64), _ro(self.ids[m], np.int64),
                           self.time_usec)  # fmt: skip


def merge(*sets: ObstacleSet) -> ObstacleSet:
    """All obstacles of ``sets`` in one set, at the latest of their times (movers extrapolated to it)."""
    sets = tuple(s for s in sets if s is not None)
    if not sets:
        return ObstacleSet.empty()
    t = max(s.time_usec for s in sets)
    live = [s.at(t) for s in sets if len(s)]
    if not live:
        return ObstacleSet.empty(t)
    if len(live) == 1:
        return live[0]
    return ObstacleSet(
        _ro(np.concatenate([s.centers_ne_m for s in live]), np.float64, (2,)),
        _ro(np.concatenate([s.radii_m for s in live]), np.float64),
        _ro(np.concatenate([s.velocities_ne_m_s for s in live]), np.float64, (2,)),
        _ro(np.concatenate([s.source for s in live]), np.int64),
        _ro(np.concatenate([s.last_seen_usec for s in live]), np.int64),
        _ro(np.concatenate([s.ids for s in live]), np.int64),
        t,
    )


STATIC_SPEED_M_S = 0.4  # slower is standing still: a scan track reported static, a target that may be one
_EMPTY = ObstacleSet.empty()  # fuse's stand-in for a source left out (read-only, and never what fuse returns)


def fuse(
    known: ObstacleSet | None,
    sensed: ObstacleSet | None,
    traffic: ObstacleSet | None,
    margin_m: float = 1.0,
    anchored_ids: ArrayLike = (),
) -> ObstacleSet:
    """The merged picture without duplicates.

    A scan cluster whose center lies within a fence circle's radius + ``margin_m`` of its center is the fence
    obstacle seen by the sensor: dropped (the fence gives position and size exactly). One that overlaps a traffic
    target (centers closer than the two radii + ``margin_m``: two solid bodies cannot) is that target: dropped
    (ADS-B gives the velocity). The cluster's radius counts because its center is fitted to the side the sensor
    sees, and ADS-B's position is a 2 Hz report extrapolated: the two centers of one mover part by more than
    ADS-B's radius. A cluster centered on the target (within its radius + ``margin_m``) also gives the target its
    size, the larger of the two radii (ADS-B carries no size); one only overlapping it does not, because a scan
    cluster that runs the target together with what lies behind it is much larger than the target. (ADS-B's
    radius is a RUAV's: beside a larger transponder-carrying body a pole can overlap it too.) So a scan track in
    ``anchored_ids`` (``ScanTracker.anchored_ids``: seen still for a second) is never taken for a moving target: a
    fixed body is not the mover passing it.
    """
    known, sensed, traffic = known or _EMPTY, sensed or _EMPTY, traffic or _EMPTY
    t = max(known.time_usec, sensed.time_usec, traffic.time_usec)
    sensed, traffic = sensed.at(t), traffic.at(t)
    if len(sensed):
        keep = np.ones(len(sensed), dtype=bool)
        if len(known):
            d = np.abs(sensed.z[:, None] - known.z[None, :])  # (S, K)
            keep &= ~np.any(d < known.radii_m[None, :] + margin_m, axis=1)
        if len(traffic):
            d = np.abs(sensed.z[:, None] - traffic.z[None, :])  # (S, T)
            same = d < traffic.radii_m[None, :] + sensed.radii_m[:, None] + margin_m
            if same.any() and len(anchored_ids):
                fixed = np.isin(sensed.ids, anchored_ids)
                same &= ~(fixed[:, None] & (np.abs(traffic.vz) >= STATIC_SPEED_M_S)[None, :])
            if same.any():
                keep &= ~np.any(same, axis=1)
                centered = d < traffic.radii_m[None, :] + margin_m  # only a cluster on it tells its size
                r = np.where(same & centered, sensed.radii_m[:, None], 0.0).max(axis=0)
                if np.any(r > traffic.radii_m):
                    traffic = ObstacleSet(traffic.centers_ne_m, _ro(np.maximum(traffic.radii_m, r), np.float64),
                                          traffic.velocities_ne_m_s, traffic.source, traffic.last_seen_usec,
                                          traffic.ids, traffic.time_usec)  # fmt: skip
        if not keep.all():
            sensed = sensed.select(keep)
    return merge(known, sensed, traffic)


# --- KNOWN: the fence -----------------------------------------------------------------------------------------

def obstacles_from_fence(items: Iterable[MissionItem], frame: LocalFrame, polygons: bool = True) -> ObstacleSet:
    """The fence's exclusion zones as KNOWN obstacles (ids = the item's seq, of the first vertex for a polygon).

    Circle exclusions as they are (decoded by ``fence_exclusions``, which knows the MAV_CMDs). Polygon exclusions
    are approximated by the circle around their vertices' centroid through the farthest vertex (conservative: it
    covers the polygon, and more for a long thin one); ``polygons=False`` ignores them. Inclusion zones bound the
    flight area, they are not obstacles: not here.
    """
    alt = frame.home.alt_msl_m
    centers: list[NE] = []
    radii: list[float] = []
    ids: list[int] = []
    for zone in fence_exclusions(items):
        if isinstance(zone, FenceCircle):
            n, e, _ = frame.to_ned(GeoPoint(zone.lat_deg, zone.lon_deg, alt))
            centers.append((n, e))
            radii.append(zone.radius_m)
            ids.append(zone.seq)
        elif polygons:
            pts = np.array([frame.to_ned(GeoPoint(lat, lon, alt))[:2] for lat, lon in zone.vertices_lat_lon_deg])
            c = pts.mean(axis=0)
            centers.append((float(c[0]), float(c[1])))
            radii.append(float(np.max(np.hypot(*(pts - c).T))))
            ids.append(zone.seq)
    return ObstacleSet.build(np.array(centers, dtype=float).reshape(-1, 2), radii, source=KNOWN, ids=ids)


# --- SENSED: the range scan -----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ScanParams:
    """Clustering and tracking of OBSTACLE_DISTANCE hits (defaults for 72 sectors of 5 deg, 10 Hz)."""

    break_angle_deg: float = 15.0  # adaptive breakpoint: a gap seen this close to along the ray is a range jump
    break_noise_m: float = 0.3  # added to the breakpoint distance (range noise)
    min_radius_m: float = 0.3
    max_radius_m: float = 20.0
    gate_m: float = 2.0  # association gate around a track's predicted center (+ half its radius)
    alpha: float = 0.5  # alpha-beta filter on a track's center: position gain
    beta: float = 0.08  # velocity gain
    radius_gain: float = 0.3  # low-pass of the radius
    drop_after_s: float = 1.0  # a track not seen for this long is dropped
    static_speed_m_s: float = STATIC_SPEED_M_S  # a track slower than this is reported static (velocity 0)
    # ... plus this per metre of range: a far cluster of one or two 5 deg sectors (2.6 m wide at 30 m) and the
    # estimate's heading error in turns move a pole's center by metres ("Far tracks" in docs/avoidance.md)
    static_speed_per_m: float = 0.05
    confirm_hits: int = 3  # scans before a track's velocity is trusted
    # A center this far off the prediction is a jump, not motion (a mover's 3 m/s is 0.3 m a scan): two bodies run
    # together in the scan or parted again; the center is taken, the velocity left as it was.
    jump_m: float = 1.5
    # A track seen clear and static this many scans in a row is anchored: a fixed body. Its velocity stays zero, it
    # takes only measurements close to it (anchor_gate_m + a quarter of its radius) with a smaller gain, and it
    # outlives anchor_drop_after_s unseen (hidden behind a mover, or run together with one in the scan).
    anchor_hits: int = 10
    anchor_gate_m: float = 1.0
    anchor_alpha: float = 0.2
    anchor_drop_after_s: float = 3.0
    # ... but a fixed body does not walk away: an anchored track whose center has moved beyond its gate from where
    # it was anchored, at this mean speed or more, was a slow mover anchored while its velocity was still
    # settling; it is released with that velocity.
    anchor_release_speed_m_s: float = STATIC_SPEED_M_S
    # A hit this close to a known obstacle's surface is that obstacle: the fence is placed by the GPS position,
    # whose error is 0.4 m per axis (1.2 m holds 99 % of it radially), and per metre of range the estimate's
    # heading error (within 1 deg in turns since the matched accelerometer comparison; docs/avoidance.md).
    known_margin_m: float = 1.2
    known_margin_per_m: float = 0.03


@dataclass(frozen=True, slots=True)
class Cluster:
    """One obstacle fitted from a scan: circle center and radius, and the sectors it came from."""

    center_ne_m: NE
    radius_m: float
    first_sector: int
    sectors: int
    range_m: float  # nearest range
    # An end of the cluster borders a nearer hit (something in front hides part of it) or the scan's edge: its
    # extent, so its fitted center and radius, are not the whole body's.
    occluded: bool = False


_sector_cache: dict[tuple[int, float, float], FloatArray] = {}


def _sector_angles(n: int, offset_deg: float, increment_deg: float) -> FloatArray:
    key = (n, offset_deg, increment_deg)
    a = _sector_cache.get(key)
    if a is None:
        a = np.radians(offset_deg + increment_deg * np.arange(n))
        a.setflags(write=False)
        _sector_cache[key] = a
    return a


def cluster_scan(
    scan: ObstacleScan, position_ne_m: NE, yaw_rad: float, params: ScanParams = ScanParams(),
    known: ObstacleSet | None = None,
) -> list[Cluster]:
    """The scan's hits as circles in NE, vectorized over the sectors (and over the clusters).

    Hits within ``params.known_margin_m`` (+ ``known_margin_per_m`` x range) of a ``known`` obstacle's surface are
    that obstacle seen (the fence gives it exactly): they form no cluster, though a cluster beside one of them
    still counts as hidden by it. Clustered
    with the rest, two known poles seen nearly in line ran together into one large cluster whose center moved
    with the view: a mover between them that was not there (docs/avoidance.md, "Known obstacles in the scan").

    Adjacent sectors with hits form one cluster (wrapping around when the scan covers 360 deg) unless the gap
    between their points is a range jump: longer than the adaptive breakpoint distance of Borges and Aldon,
    min(d_i, d_i+1) sin(dtheta) / sin(lambda - dtheta) + noise, i.e. a gap seen within lambda of along the ray.

    A cluster of three sectors or more is fitted with the algebraic (Kasa) least-squares circle through its hits,
    kept when the angular extent confirms it: a circle at range D of radius r subtends a half angle alpha with
    sin(alpha) = r / D, and its tangent rays lie between the cluster's end rays and the next ones, which miss.
    Otherwise (one or two sectors, or a refuted fit) the sensor's view decides: the hits are the near surface, so
    the center lies behind the nearest point (range d0) by the radius, on the arc's middle bearing, with
    r = d0 sin(alpha) / (1 - sin(alpha)) and alpha half a sector beyond the end rays. The radius is never less than
    half the chord between the arc's end points (the center then moves back, keeping the near surface where it was
    seen), and within [min_radius_m, max_radius_m].
    """
    d = np.array(scan.distances_m, dtype=float)
    n = d.shape[0]
    hit = d <= scan.max_distance_m  # inf (nothing) and NaN (unknown) are not hits
    if n == 0 or not np.count_nonzero(hit):
        return []
    inc = math.radians(scan.increment_deg)
    body = scan.frame is ScanFrame.BODY
    angles = _sector_angles(n, scan.angle_offset_deg, scan.increment_deg) + (yaw_rad if body else 0.0)
    seen_known = np.zeros(n, dtype=bool)
    if known is not None and len(known):
        seen_known = hit & _on_known(d, angles, position_ne_m, known, params.known_margin_m, params.known_margin_per_m)
        hit = hit & ~seen_known
        if not np.count_nonzero(hit):
            return []
    nxt_i = _next_index(n)
    far = np.where(hit, d, 1e6)  # finite stand-ins, so no inf - inf below
    nxt = far[nxt_i]
    gap2 = (far - nxt) ** 2 + (2.0 - 2.0 * math.cos(inc)) * far * nxt  # squared distance between the two points
    lam = math.radians(params.break_angle_deg)
    limit = np.minimum(far, nxt) * (math.sin(inc) / math.sin(max(lam - inc, 1e-3))) + params.break_noise_m
    link = hit & hit[nxt_i] & (gap2 <= limit * limit)  # sector i continues into i + 1
    full_circle = abs(n * scan.increment_deg - 360.0) <= 1e-6
    if not full_circle:
        link[-1] = False  # not a full circle: the last sector does not wrap onto the first
    starts = hit.copy()
    starts[nxt_i] &= ~link
    if not np.count_nonzero(starts):  # one cluster all around (inside a ring of returns)
        starts[int(np.argmin(far))] = True
    s0 = int(starts.argmax())
    order = np.roll(np.arange(n), -s0)
    members = order[hit[order]]  # the hit sectors, each cluster contiguous
    new_cluster = starts[members]
    first = new_cluster.nonzero()[0]
    cnt = np.diff(np.append(first, members.shape[0]))
    last = first + cnt - 1
    dm = d[members]
    count = cnt.astype(float)
    d0 = np.minimum.reduceat(dm, first)
    half = 0.5 * (count - 1.0) * inc  # angle from the middle bearing to an end sector
    a_m = angles[members]
    xy = dm * np.vstack((np.cos(a_m), np.sin(a_m)))  # (2, M) the hits, NE, relative to the vehicle
    end_gap = xy[:, last] - xy[:, first]
    chord = np.hypot(end_gap[0], end_gap[1])
    mid = a_m[first] + half
    # Without a fit (fewer than three sectors, or a fit the extent refutes): the near point at d0 and alpha half a
    # sector beyond the end rays, the center behind the near point by r.
    top = 0.5 * math.pi - 1e-3
    s_lo = np.sin(np.minimum(half, top))
    s_mid = np.sin(np.minimum(half + 0.5 * inc, top))
    s_hi = np.sin(np.minimum(half + inc, top))
    r_est = d0 * s_mid / (1.0 - s_mid)
    c_est = (d0 + r_est) * np.vstack((np.cos(mid), np.sin(mid)))
    fit = count >= 3
    if np.count_nonzero(fit):
        # Algebraic (Kasa) least squares about each cluster's mean point: with centered coordinates the normal
        # equations of u^2 + v^2 + a u + b v + c = 0 split into a 2 x 2 system for (a, b), solved in closed form.
        mean = np.add.reduceat(xy, first, axis=1) / count
        uv = xy - np.repeat(mean, cnt, axis=1)
        zz = uv[0] * uv[0] + uv[1] * uv[1]
        sums = np.add.reduceat(np.vstack((uv * uv[0], uv[1] * uv[1], uv * zz, zz)), first, axis=1)
        suu, suv, svv, suz, svz, sz = sums
        det = suu * svv - suv * suv
        ok = fit & (np.abs(det) > 1e-12 * np.maximum(suu * svv, 1e-300))
        det = np.where(ok, det, 1.0)
        a = (suv * svz - svv * suz) / det
        b = (suv * suz - suu * svz) / det
        c_fit = mean - 0.5 * np.vstack((a, b))
        r_fit = np.sqrt(np.maximum(0.25 * (a * a + b * b) + sz / count, 0.0))
        dist = np.hypot(c_fit[0], c_fit[1])
        # the extent: a circle at range D of radius r subtends a half angle alpha with sin(alpha) = r / D, alpha
        # between the end rays (half) and the next ones, which miss (half + a sector); a little slack for noise
        ratio = r_fit / np.maximum(dist, 1e-9)
        ok &= (dist > d0) & (ratio >= 0.9 * s_lo) & (ratio <= 1.1 * s_hi + 0.02) & (r_fit > 0.0)
        r_est = np.where(ok, r_fit, r_est)
        c_est = np.where(ok, c_fit, c_est)
    radius = np.clip(np.maximum(r_est, 0.5 * chord), params.min_radius_m, params.max_radius_m)
    grow = radius - r_est  # pushed out to half the chord or the minimum: keep the near surface where it was seen
    cn = position_ne_m[0] + c_est[0] + grow * np.cos(mid)
    ce = position_ne_m[1] + c_est[1] + grow * np.sin(mid)
    # Occluded: a sector just outside an end holds a nearer hit (of another cluster: the two are not linked), or
    # the scan ends there (not a full circle).
    fs, ls = members[first], members[last]
    before, after = (fs - 1) % n, nxt_i[ls]
    solid = hit | seen_known
    occluded = (solid[before] & (d[before] < d[fs])) | (solid[after] & (d[after] < d[ls]))
    if not full_circle:
        occluded |= (fs == 0) | (ls == n - 1)
    if first.shape[0] == 1 and cnt[0] == n:
        occluded[:] = False  # one cluster all around: no ends
    return [
        Cluster((a_, b_), r_, f_, c_, m_, o_)
        for a_, b_, r_, f_, c_, m_, o_ in zip(cn.tolist(), ce.tolist(), radius.tolist(), fs.tolist(), cnt.tolist(),
                                              d0.tolist(), occluded.tolist(), strict=True)  # fmt: skip
    ]


def _on_known(
    d: FloatArray, angles: FloatArray, position_ne_m: NE, known: ObstacleSet, margin_m: float, per_m: float
) -> NDArray[np.bool_]:
    """Which rays' points lie within ``margin_m`` + ``per_m`` x range of a known obstacle's surface (NaN and inf
    ranges: none)."""
    finite = np.where(np.isfinite(d), d, 0.0)
    pts = complex(position_ne_m[0], position_ne_m[1]) + finite * np.exp(1j * angles)
    gap = np.abs(pts[:, None] - known.z[None, :]) - known.radii_m[None, :]  # (n, K)
    return np.isfinite(d) & np.any(gap <= (margin_m + per_m * finite)[:, None], axis=1)


_next_cache: dict[int, IntArray] = {}


def _next_index(n: int) -> IntArray:
    a = _next_cache.get(n)
    if a is None:
        a = np.roll(np.arange(n), -1)
        _next_cache[n] = a
    return a


class ScanTracker:
    """SENSED obstacles: clusters of the range scans, associated scan to scan, with an alpha-beta velocity.

    A cluster that is partly hidden (``Cluster.occluded``: a nearer hit beside it, or the scan's edge) shows only
    part of its body, and its fitted center moves as more or less of it shows. Taken as measurements, such centers
    gave a pole a velocity of 2-3 m/s while a RUAV flew in front of it (docs/avoidance.md, "Hidden clusters"). So
    a hidden cluster only keeps its track alive: the track coasts on its prediction and can grow, not shrink; the
    first clear view after it resets the center without a velocity step, and only clear views in a row update the
    velocity and count toward ``confirm_hits``. A track seen clear and still ``anchor_hits`` times in a row is
    anchored, a fixed body (``ScanParams``; "Anchored tracks").
    """

    def __init__(self, params: ScanParams = ScanParams()) -> None:
        self.params = params
        self._ids = np.zeros(0, dtype=np.int64)
        self._c = np.zeros((0, 2))
        self._v = np.zeros((0, 2))
        self._r = np.zeros(0)
        self._seen = np.zeros(0, dtype=np.int64)
        self._hits = np.zeros(0, dtype=np.int64)  # clear views
        self._clear = np.zeros(0, dtype=bool)  # the last view was clear: the next clear one may update the velocity
        self._still = np.zeros(0, dtype=np.int64)  # clear static views in a row (anchor_hits: anchored)
        self._anchor_c = np.zeros((0, 2))  # where, and when, each track was anchored
        self._anchor_t = np.zeros(0, dtype=np.int64)
        self._next_id = 1
        self._time_usec = 0
        self._own = np.zeros(2)  # where the last scan was taken from (the static test's range)
        self._cache: ObstacleSet | None = None

    def __len__(self) -> int:
        return int(self._ids.shape[0])

    def update(self, scan: ObstacleScan, position_ne_m: NE, yaw_rad: float, time_usec: int | None = None,
               known: ObstacleSet | None = None) -> None:  # fmt: skip
        """One scan, taken at ``time_usec`` (default: the scan's own) from ``position_ne_m`` with ``yaw_rad``; the
        hits on ``known`` obstacles are left out (``cluster_scan``)."""
        p = self.params
        t = int(scan.time_usec if time_usec is None else time_usec)
        clusters = cluster_scan(scan, position_ne_m, yaw_rad, p, known)
        self._cache = None
        self._time_usec = max(self._time_usec, t)
        self._own = np.array(position_ne_m[:2], dtype=float)
        # drop the stale tracks
        fresh = (t - self._seen) * 1e-6 <= self._life_s()
        if not fresh.all():
            self._select(fresh)
        k = len(clusters)
        meas_c = np.array([c.center_ne_m for c in clusters], dtype=float).reshape(k, 2)
        meas_r = np.array([c.radius_m for c in clusters], dtype=float)
        hidden = np.array([c.occluded for c in clusters], dtype=bool)
        used = np.zeros(k, dtype=bool)
        nt = self._ids.shape[0]
        if nt and k:
            dt = np.maximum((t - self._seen) * 1e-6, 1e-3)  # (T,)
            pred = self._c + self._v * dt[:, None]
            dist = np.hypot(*(pred[:, None, :] - meas_c[None, :, :]).transpose(2, 0, 1))  # (T, K)
            anchored = self._anchored()
            gate = np.where(anchored, p.anchor_gate_m + 0.25 * self._r, p.gate_m + 0.5 * self._r)
            dist = np.where(dist <= gate[:, None], dist, np.inf)
            for _ in range(min(nt, k)):  # greedy nearest-neighbour assignment
                flat = int(np.argmin(dist))
                i, j = divmod(flat, k)
                if not math.isfinite(dist[i, j]):
                    break
                if hidden[j]:  # part of the body: coast, and grow only
                    self._c[i] = pred[i]
                    self._r[i] += p.radius_gain * max(meas_r[j] - self._r[i], 0.0)
                    self._clear[i] = False
                elif anchored[i]:  # a fixed body: no velocity
                    self._c[i] = pred[i] + p.anchor_alpha * (meas_c[j] - pred[i])
                    self._r[i] += p.radius_gain * (meas_r[j] - self._r[i])
                    self._hits[i] += 1
                    self._clear[i] = True
                    self._release_if_walking(i, t)
                else:
                    res = meas_c[j] - pred[i]
                    # seen clear before, and no jump: the residual is motion (a velocity step is a measured one)
                    if self._clear[i] and res[0] * res[0] + res[1] * res[1] <= p.jump_m * p.jump_m:
                        self._c[i] = pred[i] + p.alpha * res
                        self._v[i] = self._v[i] + (p.beta / dt[i]) * res
                    else:  # the first clear view after a hidden one, or a jump: its center, no velocity step
                        self._c[i] = meas_c[j]
                    self._r[i] += p.radius_gain * (meas_r[j] - self._r[i])
                    self._hits[i] += 1
                    self._clear[i] = True
                    slow = math.hypot(self._v[i, 0], self._v[i, 1]) < p.static_speed_m_s
                    self._still[i] = self._still[i] + 1 if slow else 0
                    if self._still[i] >= p.anchor_hits:
                        self._v[i] = 0.0
                        self._anchor_c[i], self._anchor_t[i] = self._c[i], t
                self._seen[i] = t
                used[j] = True
                dist[i, :] = np.inf
                dist[:, j] = np.inf
        new = np.flatnonzero(~used)
        if new.size:
            m = new.size
            self._ids = np.r_[self._ids, np.arange(self._next_id, self._next_id + m, dtype=np.int64)]
            self._next_id += m
            self._c = np.vstack((self._c, meas_c[new]))
            self._v = np.vstack((self._v, np.zeros((m, 2))))
            self._r = np.r_[self._r, meas_r[new]]
            self._seen = np.r_[self._seen, np.full(m, t, dtype=np.int64)]
            self._hits = np.r_[self._hits, (~hidden[new]).astype(np.int64)]
            self._clear = np.r_[self._clear, ~hidden[new]]
            self._still = np.r_[self._still, (~hidden[new]).astype(np.int64)]
            self._anchor_c = np.vstack((self._anchor_c, meas_c[new]))
            self._anchor_t = np.r_[self._anchor_t, np.full(m, t, dtype=np.int64)]

    def _release_if_walking(self, i: int, t: int) -> None:
        """Release anchored track ``i`` when its center has left its gate around where it was anchored at the
        release speed or more (a body run together with it in the scan drags it only within the gate)."""
        p = self.params
        drift = self._c[i] - self._anchor_c[i]
        dist = math.hypot(drift[0], drift[1])
        age_s = (t - self._anchor_t[i]) * 1e-6
        if dist > p.anchor_gate_m + 0.25 * self._r[i] and age_s > 0.0 and dist / age_s >= p.anchor_release_speed_m_s:
            self._still[i] = 0
            self._v[i] = drift / age_s

    def _select(self, keep: NDArray[np.bool_]) -> None:
        self._ids, self._c, self._v = self._ids[keep], self._c[keep], self._v[keep]
        self._r, self._seen, self._hits = self._r[keep], self._seen[keep], self._hits[keep]
        self._clear, self._still = self._clear[keep], self._still[keep]
        self._anchor_c, self._anchor_t = self._anchor_c[keep], self._anchor_t[keep]

    def _anchored(self) -> NDArray[np.bool_]:
        return self._still >= self.params.anchor_hits

    def _life_s(self) -> FloatArray:
        """How long each track lives unseen."""
        p = self.params
        return np.where(self._anchored(), p.anchor_drop_after_s, p.drop_after_s)

    def anchored_ids(self) -> IntArray:
        """The ids of the anchored tracks (fixed bodies: for ``fuse``)."""
        return self._ids[self._anchored()]

    def obstacles(self, now_usec: int) -> ObstacleSet:
        """The tracks seen within ``drop_after_s`` of ``now_usec`` (``anchor_drop_after_s`` when anchored),
        extrapolated to it."""
        p = self.params
        fresh = (now_usec - self._seen) * 1e-6 <= self._life_s()
        speed = np.hypot(self._v[:, 0], self._v[:, 1])
        gap = np.maximum(np.hypot(*(self._c - self._own).T) - self._r, 0.0)
        moving = (speed >= p.static_speed_m_s + p.static_speed_per_m * gap) & (self._hits >= p.confirm_hits)
        v = np.where(moving[:, None], self._v, 0.0)
        c = self._c + v * ((now_usec - self._seen) * 1e-6)[:, None]
        return ObstacleSet.build(c[fresh], self._r[fresh], v[fresh], SENSED, self._seen[fresh], self._ids[fresh],
                                 now_usec)  # fmt: skip


# --- TRAFFIC: ADS-B -------------------------------------------------------------------------------------------

class TrafficTable:
    """TRAFFIC obstacles: the latest ADS-B report per ICAO address, extrapolated by its velocity.

    ADS-B carries no size: every target is a circle of ``radius_m`` (default a RUAV's rotor radius; the other RUAVs
    are the traffic of the paper's scenario 3), or of ``radii_by_icao[icao]`` when given. A target not heard from
    for ``stale_s`` is dropped. Reports from ``own_icao`` (our own transponder) are ignored, and so are reports
    without valid coordinates; one without a valid heading or velocity is taken as static. With ``vertical_gate_m``
    and an own altitude passed to ``obstacles``, targets whose valid altitude differs by more are left out.
    """

    def __init__(
        self,
        own_icao: int | None = None,
        radius_m: float = RUAV_RADIUS_M,
        stale_s: float = 3.0,
        radii_by_icao: dict[int, float] | None = None,
        vertical_gate_m: float = math.inf,
    ) -> None:
        self.own_icao = own_icao
        self.radius_m = radius_m
        self.stale_s = stale_s
        self.radii_by_icao = dict(radii_by_icao or {})
        self.vertical_gate_m = vertical_gate_m
        self._row: dict[int, int] = {}
        self._icao = np.zeros(0, dtype=np.int64)
        self._c = np.zeros((0, 2))
        self._v = np.zeros((0, 2))
        self._r = np.zeros(0)
        self._alt = np.zeros(0)  # NaN: unknown
        self._seen = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        return len(self._row)

    def update(self, report: TrafficReport, frame: LocalFrame, time_usec: int) -> None:
        if report.icao_address == self.own_icao or not report.coords_valid:
            return
        n, e, _ = frame.to_ned(GeoPoint(report.lat_deg, report.lon_deg, frame.home.alt_msl_m))
        vel = report.velocity_ne_m_s if report.heading_valid and report.velocity_valid else (0.0, 0.0)
        alt = report.altitude_msl_m if report.altitude_valid else math.nan
        # tslc: seconds since the target was last heard by the receiver; the position is that old
        seen = int(time_usec) - int(max(report.time_since_last_contact_s, 0) * 1_000_000)
        row = self._row.get(report.icao_address)
        if row is None:
            row = len(self._row)
            self._row[report.icao_address] = row
            self._icao = np.r_[self._icao, report.icao_address]
            self._c = np.vstack((self._c, np.zeros((1, 2))))
            self._v = np.vstack((self._v, np.zeros((1, 2))))
            self._r = np.r_[self._r, self.radii_by_icao.get(report.icao_address, self.radius_m)]
            self._alt = np.r_[self._alt, math.nan]
            self._seen = np.r_[self._seen, 0]
        self._c[row] = (n, e)
        self._v[row] = vel
        self._alt[row] = alt
        self._seen[row] = seen
        self._prune(int(time_usec))

    def _prune(self, now_usec: int) -> None:
        stale = (now_usec - self._seen) * 1e-6 > self.stale_s
        if stale.any():
            keep = ~stale
            self._icao, self._c, self._v = self._icao[keep], self._c[keep], self._v[keep]
            self._r, self._alt, self._seen = self._r[keep], self._alt[keep], self._seen[keep]
            self._row = {int(a): i for i, a in enumerate(self._icao.tolist())}

    def obstacles(self, now_usec: int, altitude_msl_m: float | None = None) -> ObstacleSet:
        """The targets heard within ``stale_s`` of ``now_usec``, each extrapolated to it."""
        age = (now_usec - self._seen) * 1e-6
        keep = age <= self.stale_s
        if altitude_msl_m is not None and math.isfinite(self.vertical_gate_m):
            far = np.abs(self._alt - altitude_msl_m) > self.vertical_gate_m  # NaN (unknown) compares False: kept
            keep &= ~far
        c = self._c + self._v * np.maximum(age, 0.0)[:, None]
        return ObstacleSet.build(c[keep], self._r[keep], self._v[keep], TRAFFIC, self._seen[keep], self._icao[keep],
                                 now_usec)  # fmt: skip
