"""Obstacle Detection (ODA) and Obstacle Avoidance (OAA), paper 4.2-4.3 in docs/paper.md's corrected form.

Horizontal plane, NED (north, east) metres; local frames have x along the box's direction and y to its right.
Positions are complex numbers n + i e inside this module (a rotation is one complex product; i times a direction
is the direction 90 deg to its right), floats at its interface. Everything that runs over the obstacles is one
numpy expression over all of them; the chosen obstacle is then worked out in plain Python floats.

* ``detect``: the detection box along the velocity relative to each obstacle (for a static one the vehicle's
  velocity), l_d = l_dmin + G_s S_l, half width = vehicle radius + safety margin; candidates within l_d + r; drop
  C_x < 0; E_br = r + half width; keep |C_y| < E_br; x_ip = C_x - sqrt(E_br^2 - C_y^2) (C_x + ... when that is
  <= 0); the closest x_ip wins. In the relative frame C_x / |v_rel| is OpenSteer's time of closest approach
  t = -(dp . dv) / |dv|^2 and |C_y| the miss distance there.
* ``avoidance_velocity``: L_f = s (E_br + s C_y) M_x, M_x = 1 + (l_d - C_x) / l_d, s the side (+1 right, -1 left;
  with the natural side s = -sign(C_y) this is docs/paper.md's -sign(C_y) (E_br - |C_y|) M_x); B_f = -B_w (l_d - C_x)
  / l_d along the (relative) velocity; rotated back to NED.
* ``avoidance_waypoint``: the tangent point from the vehicle to the circle of radius E_br + a margin around the
  obstacle on the chosen side (for a mover: in the frame moving with it).
* ``SteeringAvoider`` (``OA_ALGO`` 1, the default): per FCC cycle, the guidance's desired velocity in, the command
  out (docs/avoidance.md); one implementation of ``fcc.avoidance.base.AvoiderProtocol``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from fcc.avoidance.base import SAFETY_MARGIN_M, AvoidanceCommand
from fcc.avoidance.crowd import CrowdParams, guard_command
from fcc.avoidance.kernels import closest_threat, first_blocker
from fcc.avoidance.obstacles import ALL_SOURCES, RUAV_RADIUS_M, TRAFFIC, Obstacle, ObstacleSet
from fcc.avoidance.stopping import StoppingParams, limit_approach

NE = tuple[float, float]
_STOP = StoppingParams()
_CROWD = CrowdParams()
RIGHT = 1
LEFT = -1
RESIDE_FLIPS_PER_LEG = 2  # rule 20 hands a held obstacle to its other side at most this often on one leg


@dataclass(frozen=True, slots=True)
class AvoidanceParams:
    enabled: bool = True
    sources: int = ALL_SOURCES  # bitmask of the obstacle sources avoided (KNOWN 1, SENSED 2, TRAFFIC 4)
    l_dmin_m: float = 10.0  # l_dmin of eq. 22
    look_ahead_s: float = 3.0  # S_l of eq. 22
    braking_weight_m_s: float = 1.0  # B_w: the speed taken off at contact
    vehicle_radius_m: float = RUAV_RADIUS_M
    safety_margin_m: float = SAFETY_MARGIN_M  # OA_MARGIN_M
    lateral_gain_1_s: float = 0.5  # L_f (m) -> m/s
    max_avoid_speed_m_s: float = 3.0  # limit of the force's velocity correction
    max_speed_m_s: float = 5.0  # envelope of the command when the caller gives none
    waypoint_margin_m: float = 0.5  # the avoidance waypoint's circle: E_br + this
    release_margin_m: float = 0.3  # passed: the desired path clears E_br by this
    hover_speed_m_s: float = 0.3  # slower: the box points along the desired direction
    dead_ahead_m: float = 0.05  # |C_y| below this: dead ahead, pass right
    head_on_angle_deg: float = 30.0  # a mover within this of our reciprocal course is head-on
    head_on_fraction: float = 0.5  # head-on with |C_y| < this x E_br: both pass right (rules of the air)
    moving_speed_m_s: float = 0.1  # an obstacle faster than this is a mover
    # The deviations from the paper (docs/avoidance.md, "What the steering behaviours add"); paper=True (OA_ALGO
    # `paper`) flies the corrected equations without them.
    paper: bool = False
    right_of_way_fraction: float = 0.5  # a mover with |C_y| < this x E_br, on any course: pass RIGHT
    side_commit_s: float = 4.0  # a static obstacle nearly ahead this soon after the last one: the same side
    max_turn_deg: float = 90.0  # the command turns at most this far off the desired direction; beyond: slower
    deadlock_s: float = 2.0  # braked this long (both ways blocked): creep on around the obstacle
    creep_speed_m_s: float = 1.0  # the deadlock breaker's speed
    reciprocity: float = 1.0  # the share of the correction taken against ADS-B traffic (1: all of it)
    chain_length: int = 4  # obstacles of a group the side is held through (the way around each, in turn)
    mover_margin_m: float = 0.3  # added to the waypoint circle of a mover (extrapolated from a 2 Hz picture)
    turn_accel_m_s2: float = 3.0  # how fast the vehicle changes its velocity: its path while turning is predicted
    crowd_speed_fraction: float = 0.5  # right of way kept through other movers: at most this share of the speed
    crowd_horizon_s: float = _CROWD.horizon_s  # the movers' guard: no command into a mover's E_br this soon (0: off)
    force_check: bool = True  # the OAA's force left out where it would turn the command into another E_br (rule 17)
    escape_speed_m_s: float = _CROWD.escape_speed_m_s  # a stopped vehicle leaves a mover's way this fast (18; 0: off)
    follow_cone_deg: float = _CROWD.follow_cone_deg  # a mover followed may turn back: its reversed cone too (22)
    follow_closing_m_s: float = _CROWD.follow_closing_m_s  # ... when caught up on by this much (not the stream)
    static_force: float = 0.0  # the share of the OAA's lateral force flown against a static obstacle (rule 19)
    reside_fraction: float = 0.5  # a held static obstacle this x E_br across the way to the goal: the other side
    # (rule 20; 0: the side is held until the obstacle is passed)
    reside_wait_fraction: float = 0.5  # while rule 20's turn would cross E_br: at most this share of the speed
    # the last guard (fcc/avoidance/stopping.py): no approach faster than a stop short of stop_clearance_m allows
    stop_for_movers: bool = True  # the guard on the movers too, relative to each (rule 21; False: static only)
    stop_traffic_share: float = 0.5  # of the cut on the approach to another RUAV, the share taken (it takes the rest)
    stop_accel_m_s2: float = _STOP.brake_accel_m_s2
    stop_reaction_s: float = _STOP.reaction_s
    stop_clearance_m: float = _STOP.clearance_m

    @property
    def half_width_m(self) -> float:
        return self.vehicle_radius_m + self.safety_margin_m

    @property
    def stopping(self) -> StoppingParams:
        return StoppingParams(self.stop_accel_m_s2, self.stop_reaction_s, self.stop_clearance_m)

    @property
    def crowd(self) -> CrowdParams:
        return CrowdParams(horizon_s=self.crowd_horizon_s, accel_m_s2=self.turn_accel_m_s2,
                           escape_speed_m_s=self.escape_speed_m_s, follow_cone_deg=self.follow_cone_deg,
                           follow_closing_m_s=self.follow_closing_m_s)  # fmt: skip


DEFAULT_PARAMS = AvoidanceParams()


@dataclass(frozen=True, slots=True)
class Detection:
    """One obstacle in the local frame of the detection box (x along ``direction_ne``, y to its right)."""

    index: int  # in the ObstacleSet
    c_x_m: float
    c_y_m: float
    e_br_m: float  # expanded bounding radius: r + half the box width
    l_d_m: float  # box length
    x_ip_m: float  # where the box's center line enters the expanded circle
    direction_ne: NE  # unit x axis of the box in NED: the frame's rotation
    relative_velocity_ne_m_s: NE  # the vehicle's velocity relative to the obstacle (its own for a static one)
    center_ne_m: NE  # the obstacle's center now
    radius_m: float
    obstacle_velocity_ne_m_s: NE
    moving: bool
    side: int  # the side to pass on: RIGHT (+1) or LEFT (-1)
    t_ca_s: float  # time of closest approach, clamped to [0, the box's length in time]
    center_at_tca_ne_m: NE  # the obstacle's center then
    in_box: bool  # a threat by the ODA's tests (always True from detect)
    source: int
    id: int


@dataclass(frozen=True, slots=True)
class AvoidanceOutput(AvoidanceCommand):
    """The steering behaviours' command (velocity_ne_m_s, active) with what the box method worked out."""

    target_ne_m: NE | None = None  # the avoidance waypoint being flown around the obstacle
    obstacle_index: int = -1
    side: int = 0  # RIGHT, LEFT, or 0 (inactive, or braking because both sides are blocked)
    braking: bool = False
    detection: Detection | None = None


# --- ODA --------------------------------------------------------------------------------------------------------


def _own_velocity(velocity_ne_m_s: NE, desired: NE | None, p: AvoidanceParams) -> complex:
    """The velocity the box is laid along: the vehicle's, or when it hovers, hover speed toward the target."""
    vn, ve = velocity_ne_m_s
    if math.hypot(vn, ve) >= p.hover_speed_m_s:
        return complex(vn, ve)
    if desired is not None:
        dn, de = desired
        s = math.hypot(dn, de)
        if s > 1e-6:
            return complex(dn, de) * (p.hover_speed_m_s / s)
    return 0j


def _box_velocity(velocity_ne_m_s: NE, desired: NE, p: AvoidanceParams) -> complex:
    """The velocity the avoider lays its boxes along. The paper: the vehicle's own (``_own_velocity``). Beyond it:
    the guidance's desired velocity whenever it asks for more than hover speed, because while the vehicle turns
    (at a corner, or back to its leg after an avoidance) a box along the present velocity finds obstacles the
    vehicle is turning away from, and flying around them carries it on away from its goal: a loop that feeds
    itself (docs/avoidance.md, rule 8)."""
    if not p.paper and math.hypot(desired[0], desired[1]) >= p.hover_speed_m_s:
        return complex(desired[0], desired[1])
    return _own_velocity(velocity_ne_m_s, desired, p)


def _centers(obstacles: ObstacleSet, at_usec: int | None) -> np.ndarray:
    """The centers (complex) at ``at_usec``: the movers extrapolated from the set's time."""
    if obstacles.moving and at_usec is not None and at_usec != obstacles.time_usec:
        return obstacles.z + obstacles.vz * ((at_usec - obstacles.time_usec) * 1e-6)
    return obstacles.z


Derived = tuple[np.ndarray, np.ndarray, np.ndarray]  # E_br, r + l_dmin, and whether it moves, per obstacle


def _arrays(obstacles: ObstacleSet, p: AvoidanceParams) -> Derived:
    """E_br = r + half width, r + l_dmin and the movers, per obstacle (``SteeringAvoider`` keeps them per picture)."""
    movers = np.abs(obstacles.vz) > p.moving_speed_m_s
    return obstacles.radii_m + p.half_width_m, obstacles.radii_m + p.l_dmin_m, movers


def _detect_core(
    obstacles: ObstacleSet, p: AvoidanceParams, w: complex, d: np.ndarray, exclude: int, derived: Derived,
    reach_m: float = math.inf, w_movers: complex | None = None,
) -> int:
    """The index of the closest threat (ODA steps 1-6) for own velocity w and relative positions d, or -1
    (fcc/avoidance/kernels.py: ``closest_threat``).

    ``reach_m``: a static obstacle whose x_ip lies beyond it (the goal's distance) is no threat to this leg.
    ``w_movers``: the own velocity of the movers' boxes when it is not w."""
    e, r_lmin, movers = derived
    s = abs(w)
    u = w.conjugate() / s if s > 0.0 else 0j  # the static picture's one box
    wm = w if w_movers is None else w_movers
    return closest_threat(d, obstacles.vconj, e, r_lmin, movers, obstacles.source, p.sources, exclude,
                          obstacles.moving, w.real, w.imag, wm.real, wm.imag, u.real, u.imag, p.look_ahead_s,
                          reach_m)  # fmt: skip


def _natural_side(cy: float, e_br: float, vo: complex, w: complex, p: AvoidanceParams) -> int:
    """-sign(C_y); dead ahead, or head-on with a mover and roughly ahead: RIGHT (both vehicles pass right).

    Beyond the paper: a mover roughly ahead (|C_y| < right_of_way_fraction x E_br) on any course is passed RIGHT;
    seen from each of two vehicles that is the same rule, and both turning right add up in the relative motion."""
    if abs(cy) <= p.dead_ahead_m:
        return RIGHT
    so, sw = abs(vo), abs(w)
    if not p.paper and so > p.moving_speed_m_s and abs(cy) < p.right_of_way_fraction * e_br:
        return RIGHT
    if so > p.moving_speed_m_s and sw > 1e-6 and abs(cy) < p.head_on_fraction * e_br:
        cos_a = (vo * w.conjugate()).real / (so * sw)
        if cos_a < -math.cos(math.radians(p.head_on_angle_deg)):
            return RIGHT
    return LEFT if cy > 0.0 else RIGHT


def _engage(obstacles: ObstacleSet, k: int, zp: complex, w: complex, zk: complex, p: AvoidanceParams) -> Detection:
    """Obstacle k (center zk now) in the box frame of own velocity w, in plain floats."""
    vo = obstacles.vz.item(k)
    r = obstacles.radii_m.item(k)
    e = r + p.half_width_m
    d = zk - zp
    rv = w - vo
    rs = abs(rv)
    if rs > 1e-9:
        u = rv / rs
    else:  # no relative motion: no box; its frame looks at the obstacle
        dist = abs(d)
        u = d / dist if dist > 1e-9 else 1 + 0j
    loc = d * u.conjugate()
    cx, cy = loc.real, loc.imag
    l_d = p.l_dmin_m + p.look_ahead_s * rs
    h = math.sqrt(max(e * e - cy * cy, 0.0))
    x_ip = cx - h if cx - h > 0.0 else cx + h
    t_ca = min(max(cx / rs, 0.0), l_d / rs) if rs > 1e-9 else 0.0  # OpenSteer: -(dp . dv) / |dv|^2
    at_tca = zk + vo * t_ca
    in_box = rs > 1e-9 and cx >= 0.0 and abs(cy) < e and abs(d) < l_d + r
    return Detection(
        index=k,
        c_x_m=cx,
        c_y_m=cy,
        e_br_m=e,
        l_d_m=l_d,
        x_ip_m=x_ip,
        direction_ne=(u.real, u.imag),
        relative_velocity_ne_m_s=(rv.real, rv.imag),
        center_ne_m=(zk.real, zk.imag),
        radius_m=r,
        obstacle_velocity_ne_m_s=(vo.real, vo.imag),
        moving=abs(vo) > p.moving_speed_m_s,
        side=_natural_side(cy, e, vo, w, p),
        t_ca_s=t_ca,
        center_at_tca_ne_m=(at_tca.real, at_tca.imag),
        in_box=in_box,
        source=obstacles.source.item(k),
        id=obstacles.ids.item(k),
    )


def detect(
    position_ne_m: NE,
    velocity_ne_m_s: NE,
    obstacles: ObstacleSet,
    params: AvoidanceParams = DEFAULT_PARAMS,
    desired_direction_ne: NE | None = None,
    exclude: int = -1,
    at_usec: int | None = None,
) -> Detection | None:
    """The obstacle to avoid this cycle (the closest intersection x_ip), or None.

    ``desired_direction_ne`` (any vector toward the target, e.g. the guidance's velocity) lays the box when the
    vehicle hovers (speed < hover_speed_m_s), so it does not fly into something from rest; without it a hovering
    vehicle only sees movers coming at it. ``exclude`` leaves one index out; ``at_usec`` extrapolates the movers
    from the set's time.
    """
    if len(obstacles) == 0 or not params.enabled:
        return None
    w = _own_velocity(velocity_ne_m_s, desired_direction_ne, params)
    zp = complex(position_ne_m[0], position_ne_m[1])
    z = _centers(obstacles, at_usec)
    k = _detect_core(obstacles, params, w, z - zp, exclude, _arrays(obstacles, params))
    return None if k < 0 else _engage(obstacles, k, zp, w, z.item(k), params)


def engage(
    position_ne_m: NE,
    velocity_ne_m_s: NE,
    obstacles: ObstacleSet,
    index: int,
    params: AvoidanceParams = DEFAULT_PARAMS,
    desired_direction_ne: NE | None = None,
    at_usec: int | None = None,
) -> Detection:
    """Obstacle ``index`` in the detection box's frame whether or not it is a threat (``in_box`` says)."""
    w = _own_velocity(velocity_ne_m_s, desired_direction_ne, params)
    zk = _centers(obstacles, at_usec)[index].item()
    return _engage(obstacles, index, complex(position_ne_m[0], position_ne_m[1]), w, zk, params)


# --- OAA --------------------------------------------------------------------------------------------------------


def _limit(v: complex, limit: float) -> complex:
    if limit <= 0.0:
        return 0j
    s = abs(v)
    return v * (limit / s) if s > limit else v


def avoidance_velocity(detection: Detection, params: AvoidanceParams = DEFAULT_PARAMS, side: int | None = None) -> NE:
    """The lateral and braking forces of the OAA as a velocity correction (north, east), m/s.

    L_f = s (E_br + s C_y) M_x with M_x = 1 + (l_d - C_x) / l_d, times lateral_gain_1_s; B_f = -B_w (l_d - C_x) / l_d
    along the box; C_x clamped to [0, l_d]; rotated back to NED and limited to max_avoid_speed_m_s. Zero when the
    obstacle is not in the box (not a threat along the current velocity).
    """
    if not detection.in_box:
        return (0.0, 0.0)
    dv = _force(detection, params, detection.side if side is None else side)
    return (dv.real, dv.imag)


def _force(det: Detection, p: AvoidanceParams, s: int, lateral: float = 1.0) -> complex:
    """The OAA's forces as a velocity correction, the lateral one scaled by ``lateral`` (rule 19)."""
    l_d = det.l_d_m
    cx = min(max(det.c_x_m, 0.0), l_d)
    m_x = 1.0 + (l_d - cx) / l_d
    l_f = s * max(det.e_br_m + s * det.c_y_m, 0.0) * m_x
    b_f = -p.braking_weight_m_s * (l_d - cx) / l_d
    un, ue = det.direction_ne
    return _limit(complex(b_f, lateral * p.lateral_gain_1_s * l_f) * complex(un, ue), p.max_avoid_speed_m_s)


def _tangent(d: complex, radius: float, side: int) -> complex:
    """From the vehicle (origin) to the tangent point of the circle of ``radius`` around ``d`` on ``side``.

    Inside the circle there is no tangent: a point ``radius`` away, around the circle on ``side`` and outward.
    """
    dist = abs(d)
    if dist < 1e-9:
        return complex(0.0, side * radius)
    x = d / dist
    if dist > radius * (1.0 + 1e-9):
        l2 = dist * dist - radius * radius
        return complex(l2 / dist, side * math.sqrt(l2) * radius / dist) * x
    around = complex(-(radius - dist) / radius, side) * x  # outward and around
    return around * (radius / abs(around))


def _waypoint_rel(zp: complex, det: Detection, p: AvoidanceParams, side: int) -> complex:
    cn, ce = det.center_ne_m
    extra = p.mover_margin_m if det.moving and not p.paper else 0.0  # beyond the paper: movers are less certain
    return _tangent(complex(cn, ce) - zp, det.e_br_m + p.waypoint_margin_m + extra, side)


def _to_ground(zp: complex, det: Detection, t_rel: complex) -> complex:
    """A point given relative to the vehicle in the frame moving with the obstacle, where it is reached in NED."""
    if not det.moving:
        return zp + t_rel
    rs = math.hypot(*det.relative_velocity_ne_m_s)
    t = abs(t_rel) / rs if rs > 1e-6 else 0.0
    return zp + t_rel + complex(*det.obstacle_velocity_ne_m_s) * t


def _path_blocked(
    obstacles: ObstacleSet, p: AvoidanceParams, d: np.ndarray, seg: complex, speed: float, exclude: int, e: np.ndarray
) -> bool:
    """Whether the straight path ``seg`` (from the vehicle, flown at ``speed``) enters some E_br (``e``);
    d: centers - own."""
    return _first_blocker(obstacles, p, d, seg, speed, exclude, e) >= 0


def _first_blocker(
    obstacles: ObstacleSet, p: AvoidanceParams, d: np.ndarray, seg: complex, speed: float, exclude: int, e: np.ndarray
) -> int:
    """The obstacle whose E_br the straight path ``seg`` meets first (nearest closest approach along it), or -1
    (fcc/avoidance/kernels.py: ``first_blocker``)."""
    length = abs(seg)
    if length < 1e-6:
        return -1
    u = seg.conjugate() / length
    return first_blocker(d, obstacles.vz, e, obstacles.source, p.sources, exclude, obstacles.moving, seg.real,
                         seg.imag, length, length / max(speed, p.hover_speed_m_s), u.real, u.imag)  # fmt: skip


def path_clear(
    position_ne_m: NE,
    target_ne_m: NE,
    speed_m_s: float,
    obstacles: ObstacleSet,
    params: AvoidanceParams = DEFAULT_PARAMS,
    exclude: int = -1,
    at_usec: int | None = None,
) -> bool:
    """Whether flying straight to ``target_ne_m`` at ``speed_m_s`` stays out of every E_br (movers moving on)."""
    if len(obstacles) == 0:
        return True
    zp = complex(position_ne_m[0], position_ne_m[1])
    seg = complex(target_ne_m[0], target_ne_m[1]) - zp
    d = _centers(obstacles, at_usec) - zp
    return not _path_blocked(obstacles, params, d, seg, speed_m_s, exclude, _arrays(obstacles, params)[0])


def _way(zp: complex, det: Detection, p: AvoidanceParams, s: int) -> complex:
    """The way around ``det`` on side s: to the waypoint and on along the tangent by E_br (NED, from the vehicle)."""
    t_rel = _waypoint_rel(zp, det, p, s)
    dist = abs(t_rel)
    if dist > 1e-6:
        t_rel *= (dist + det.e_br_m) / dist
    return _to_ground(zp, det, t_rel) - zp


def _momentum_threat(
    obstacles: ObstacleSet, p: AvoidanceParams, v: complex, desired: complex, d: np.ndarray, derived: Derived
) -> int:
    """Beyond the paper: the static obstacle whose E_br the vehicle's own momentum carries it into while it turns
    from velocity ``v`` onto ``desired`` (or -1). Their boxes lie along the desired velocity (``_box_velocity``),
    so this covers the turn itself: the velocity taken to change linearly at turn_accel_m_s2, the path a parabola,
    checked as two chords (to its middle and its end; the chords are within |dv|^2 / (32 a) of the arc). The
    movers' boxes lie along the vehicle's own velocity already."""
    e = np.where(derived[2], -1.0, derived[0])  # movers never block here
    dv = desired - v
    t_turn = abs(dv) / p.turn_accel_m_s2
    if t_turn < 0.05:
        return -1
    half = 0.5 * t_turn
    mid = v * half + dv * (0.25 * half)  # v t + dv t^2 / (2 T) at t = T / 2
    end = (v + desired) * half
    speed = max(abs(v), abs(desired), p.hover_speed_m_s)
    j = _first_blocker(obstacles, p, d, mid, speed, -1, e)
    if j >= 0:
        return j
    return _first_blocker(obstacles, p, d - mid, end - mid, speed, -1, e)


def _choose_side(
    zp: complex, det: Detection, obstacles: ObstacleSet, p: AvoidanceParams, first: int, speed: float, d: np.ndarray,
    e: np.ndarray,
) -> int:
    for s in (first, -first):
        if not _path_blocked(obstacles, p, d, _way(zp, det, p, s), speed, det.index, e):
            return s
    return 0


def _other_side_clearly(held: Detection, side: int, p: AvoidanceParams, zp: complex, goal: complex | None) -> bool:
    """Beyond the paper (rule 20): whether a held static obstacle now lies well on the other side of the straight
    way to the goal (ahead on it, |C_y| >= reside_fraction x E_br, its natural side not the one held), so that the
    way round on the held side is the long one. The side was chosen where the obstacle was engaged; when the
    vehicle's course and the way to its goal diverge after that (it was engaged on the turn's path, rule 10, or a
    mover pushed the vehicle past its waypoint), holding the side flew it right round the obstacle. The way to the
    goal, not the guidance's desired velocity, whose cross-track correction swings it as the vehicle rounds the
    obstacle; and not within the waypoint circle, where C_y swings with every metre flown. The band about the line
    keeps rule 3's hold on an obstacle nearly ahead. Not for another RUAV that has stopped: it moves on, and the
    side it expects is the one the rules gave (1, 13)."""
    f = p.reside_fraction
    if f <= 0.0 or p.paper or goal is None or held.moving or held.source == TRAFFIC:
        return False
    to_goal = goal - zp
    dist = abs(to_goal)
    rel = complex(*held.center_ne_m) - zp
    if dist < 1e-6 or abs(rel) <= held.e_br_m + p.waypoint_margin_m:
        return False
    loc = rel * to_goal.conjugate() / dist  # x along the way to the goal, y to its right
    natural = LEFT if loc.imag > 0.0 else RIGHT
    return 0.0 < loc.real < dist and natural != side and abs(loc.imag) >= f * held.e_br_m


def _turn_clear(
    zp: complex, velocity_ne_m_s: NE, desired_velocity_ne_m_s: NE, det: Detection, side: int, obstacles: ObstacleSet,
    p: AvoidanceParams, d: np.ndarray, derived: Derived, max_speed_m_s: float | None,
) -> bool:
    """Rule 20's second condition: the turn from the vehicle's velocity onto the tangent of ``det`` on ``side`` is
    predicted (``_momentum_threat``) to stay out of every static E_br, the obstacle's own included. A change of
    side decided late, the obstacle near and the vehicle heading past its other flank, swings the vehicle through
    the E_br it is meant to keep out of (static-known-s100-00185: 0.66 m clearance). Until the turn fits, the
    vehicle flies at most ``reside_wait_fraction`` of the speed (``_steer``): holding the side at full speed
    instead flew static-sensed-s100-00376 right round a pole to the waypoint behind it."""
    vmax = p.max_speed_m_s if max_speed_m_s is None else max_speed_m_s
    desired = complex(desired_velocity_ne_m_s[0], desired_velocity_ne_m_s[1])
    turned = _tangent_velocity(_waypoint_rel(zp, det, p, side), det, desired, vmax)
    return _momentum_threat(obstacles, p, complex(*velocity_ne_m_s), turned, d, derived) < 0


def _box_own(ws: tuple[complex, complex], derived: Derived, k: int) -> complex:
    """The own velocity obstacle k's box is laid along: ``ws`` = (the static obstacles', the movers')."""
    return ws[1] if derived[2][k] else ws[0]


def _chain(
    zp: complex, ws: tuple[complex, complex], det: Detection, obstacles: ObstacleSet, p: AvoidanceParams, side: int,
    speed: float, z: np.ndarray, derived: Derived,
) -> Detection | None:
    """Beyond the paper: the obstacle to steer around so that side ``side`` holds through a group. When the way
    around ``det`` on that side meets another obstacle's E_br, the way around that one on the same side is tried,
    up to ``chain_length`` obstacles; the last one whose way is clear of all (None: none is). ``ws``: the own
    velocity of the static obstacles' boxes and of the movers'."""
    d, e = z - zp, derived[0]
    cur, seen = det, {det.index}
    for _ in range(p.chain_length):
        j = _first_blocker(obstacles, p, d, _way(zp, cur, p, side), speed, cur.index, e)
        if j < 0:
            return cur
        if j in seen:
            return None
        seen.add(j)
        cur = _engage(obstacles, j, zp, _box_own(ws, derived, j), z.item(j), p)
    return None


def choose_side(
    position_ne_m: NE,
    detection: Detection,
    obstacles: ObstacleSet,
    params: AvoidanceParams = DEFAULT_PARAMS,
    preferred: int | None = None,
    speed_m_s: float | None = None,
    at_usec: int | None = None,
) -> int:
    """``preferred`` (default the detection's side) if the way around it is clear of the other obstacles, else the
    other side if that one is, else 0 (both blocked: brake). The way is the straight path to the avoidance waypoint
    and on along the tangent by E_br, flown at ``speed_m_s`` (default the relative speed)."""
    first = detection.side if preferred is None else preferred
    speed = math.hypot(*detection.relative_velocity_ne_m_s) if speed_m_s is None else speed_m_s
    zp = complex(position_ne_m[0], position_ne_m[1])
    d = _centers(obstacles, at_usec) - zp
    return _choose_side(zp, detection, obstacles, params, first, speed, d, _arrays(obstacles, params)[0])


def avoidance_waypoint(
    position_ne_m: NE,
    detection: Detection,
    obstacles: ObstacleSet | None = None,
    params: AvoidanceParams = DEFAULT_PARAMS,
    side: int | None = None,
) -> NE | None:
    """The temporary waypoint around the obstacle: the tangent point from the vehicle to the circle of radius
    E_br + waypoint_margin_m on ``side`` (default: the detection's side; with ``obstacles`` and no ``side``, the
    side ``choose_side`` finds clear, None when both are blocked). For a mover the tangent is taken in the frame
    moving with it and the point returned is where the vehicle meets it in NED."""
    s = side
    if s is None:
        s = detection.side if obstacles is None else choose_side(position_ne_m, detection, obstacles, params)
        if s == 0:
            return None
    zp = complex(position_ne_m[0], position_ne_m[1])
    wp = _to_ground(zp, detection, _waypoint_rel(zp, detection, params, s))
    return (wp.real, wp.imag)


def passed(
    position_ne_m: NE,
    velocity_ne_m_s: NE,
    obstacle: Detection | Obstacle,
    params: AvoidanceParams = DEFAULT_PARAMS,
) -> bool:
    """Whether the vehicle, flying ``velocity_ne_m_s`` (give the velocity it would fly on its leg: the guidance's),
    has the obstacle behind it (C_x < 0 in the frame of the motion relative to the obstacle: past the closest
    approach) or beyond its box (l_d + r), so it can resume the leg. A static obstacle is also passed once the
    straight path clears it (|C_y| >= E_br + release_margin_m); a mover is not, because its course can change
    (another RUAV returns to its own leg as soon as it is clear, and both would converge again)."""
    p = params
    if isinstance(obstacle, Detection):
        c, r, vo = obstacle.center_ne_m, obstacle.radius_m, obstacle.obstacle_velocity_ne_m_s
    else:
        c, r, vo = obstacle.center_ne_m, obstacle.radius_m, obstacle.velocity_ne_m_s
    moving = math.hypot(vo[0], vo[1]) > p.moving_speed_m_s
    d = complex(c[0] - position_ne_m[0], c[1] - position_ne_m[1])
    rv = complex(velocity_ne_m_s[0] - vo[0], velocity_ne_m_s[1] - vo[1])
    rs = abs(rv)
    if rs < 1e-6:
        return True  # no closing motion
    loc = d * rv.conjugate() / rs
    l_d = p.l_dmin_m + p.look_ahead_s * rs
    if loc.real < 0.0 or abs(d) >= l_d + r:
        return True
    return not moving and abs(loc.imag) >= r + p.half_width_m + p.release_margin_m


def _pushed_into_another(
    zp: complex, pushed: complex, aim: Detection, cur: Detection, obstacles: ObstacleSet, p: AvoidanceParams,
    side: int, speed: float, d: np.ndarray, e: np.ndarray,
) -> bool:
    """Beyond the paper (rule 17): whether the OAA's force turns the command into another obstacle's E_br. The way
    along the tangent was checked clear of the others; the force adds up to max_avoid_speed_m_s across it (20 deg
    and more at cruise speed), unchecked. Flown out to the way's length along the pushed direction."""
    sp = abs(pushed)
    if sp < 1e-9:
        return False
    seg = pushed * (abs(_way(zp, aim, p, side)) / sp)
    return _path_blocked(obstacles, p, d, seg, speed, cur.index, e)


def _tangent_velocity(t_rel: complex, det: Detection, desired: complex, vmax: float) -> complex:
    """A velocity whose motion relative to the obstacle heads along ``t_rel``: for a static one the desired speed
    toward the waypoint, for a mover v_o + lambda u with |.| <= vmax (the edge of its collision cone)."""
    dist = abs(t_rel)
    if dist < 1e-9:
        return 0j
    u = t_rel / dist
    if not det.moving:
        return u * min(abs(desired), vmax)
    vo = complex(*det.obstacle_velocity_ne_m_s)
    want = abs(desired - vo)
    b = (vo * u.conjugate()).real
    disc = b * b - abs(vo) ** 2 + vmax * vmax
    lam_max = -b + math.sqrt(disc) if disc >= 0.0 else max(-b, 0.0)
    return vo + u * min(want, max(lam_max, 0.0))


def _adapted(v: complex, desired: complex, det: Detection, p: AvoidanceParams, obstacles: ObstacleSet,
             d: np.ndarray, e: np.ndarray) -> complex:  # fmt: skip
    """Beyond the paper: ADS-B traffic (the other RUAVs, avoiding too) gets ``reciprocity`` of the correction, and
    a command more than max_turn_deg off the desired direction is projected onto that bound when the projection's
    straight path for look_ahead_s is clear of every E_br: the vehicle slows instead of turning back (a loop)."""
    if det.source == TRAFFIC and p.reciprocity < 1.0:
        v = desired + (v - desired) * p.reciprocity
    sd = abs(desired)
    if sd < 1e-6 or abs(v) < 1e-9:
        return v
    rel = v * desired.conjugate() / sd  # v in the frame of the desired direction
    bound = math.radians(p.max_turn_deg)
    angle = math.atan2(rel.imag, rel.real)
    if abs(angle) <= bound:
        return v
    axis = complex(math.cos(bound), math.copysign(math.sin(bound), angle)) * (desired / sd)
    slow = axis * max((v * axis.conjugate()).real, 0.0)
    speed = abs(slow)
    if speed < p.creep_speed_m_s or _path_blocked(obstacles, p, d, slow * p.look_ahead_s, speed, -1, e):
        return v  # slowing would not keep clear: turn as far as the avoidance asks
    return slow


class SteeringAvoider:
    """ODA + OAA per FCC cycle (``OA_ALGO`` 1). Pure: no I/O, the time is passed in.

    Holds the obstacle being avoided (by source and id, so a rebuilt picture keeps it) and its side until it is
    passed, so the side does not dither; then the guidance's desired velocity passes through unchanged. The
    parameters can be replaced between cycles (``params = ...``, after a PARAM_SET) without losing the hold.
    """

    def __init__(self, params: AvoidanceParams = DEFAULT_PARAMS) -> None:
        self.params = params
        self._held: tuple[int, int] | None = None  # (source, id)
        self._hint = -1  # its index in the last set
        self._side = 0
        self.engaged_usec: int | None = None  # when the held obstacle was engaged
        self._last_side, self._last_active_usec = 0, -(1 << 62)  # the side flown last, and when (side commitment)
        self._braking_since: int | None = None  # both ways blocked since (the deadlock breaker)
        self._resided: dict[tuple[int, int], int] = {}  # rule 20's changes of side on this leg, per obstacle
        self._resided_goal: complex | None = None  # the leg's goal they belong to
        self._derived: tuple[ObstacleSet, AvoidanceParams, Derived] | None = None  # of the last picture
        self._split: tuple[ObstacleSet, AvoidanceParams, tuple[tuple[np.ndarray, ...], ...]] | None = None  # 12, 14-16

    @property
    def holding(self) -> tuple[int, int] | None:
        """(source, id) of the obstacle being avoided, or None."""
        return self._held

    def reset(self) -> None:
        self._held, self._hint, self._side, self.engaged_usec = None, -1, 0, None
        self._braking_since = None

    def _first_side(self, det: Detection, now_usec: int) -> tuple[int, bool]:
        """The side tried first for a new threat, and whether it is a commitment: its natural side; beyond the
        paper, a static obstacle nearly ahead soon after another is passed on the side flown then (a field is
        crossed on one hand, not weaving)."""
        p = self.params
        if p.paper or det.moving or self._last_side == 0 or abs(det.c_y_m) >= p.right_of_way_fraction * det.e_br_m:
            return det.side, False
        if now_usec - self._last_active_usec <= p.side_commit_s * 1e6:
            return self._last_side, True
        return det.side, False

    def _arrays_for(self, obstacles: ObstacleSet) -> Derived:
        """E_br, r + l_dmin and the movers of this picture, worked out once per picture and parameter set."""
        got = self._derived
        if got is None or got[0] is not obstacles or got[1] is not self.params:
            got = (obstacles, self.params, _arrays(obstacles, self.params))
            self._derived = got
        return got[2]

    def update(
        self,
        position_ne_m: NE,
        velocity_ne_m_s: NE,
        desired_velocity_ne_m_s: NE,
        obstacles: ObstacleSet,
        now_usec: int,
        max_speed_m_s: float | None = None,
        goal_ne_m: NE | None = None,
    ) -> AvoidanceOutput:
        """The velocity command for this cycle from the guidance's desired velocity (docs/avoidance.md). The
        paper's box method does not use the goal; beyond the paper it bounds the static boxes (rule 9), and every
        command, active or not, passes the stopping guard (rules 12, 21)."""
        out = self._steer(position_ne_m, velocity_ne_m_s, desired_velocity_ne_m_s, obstacles, now_usec,
                          max_speed_m_s, goal_ne_m)  # fmt: skip
        p = self.params
        if p.paper or not p.enabled or len(obstacles) == 0:
            return out
        # braking too: a vehicle stopped between two ways blocked must still get out of a mover's way (rule 18)
        stopped = out if out.braking else None
        out = self._clear_of_movers(out, position_ne_m, velocity_ne_m_s, obstacles, now_usec, max_speed_m_s)
        if out is stopped:
            return out  # no mover in the way: stay stopped
        z, radii, vel, shares = self._split_for(obstacles)[2]
        if not z.size:
            return out
        if p.stop_for_movers:  # the movers moved on to now, as _centers does
            z = z + vel * ((now_usec - obstacles.time_usec) * 1e-6)
        v, v0 = complex(out.velocity_ne_m_s[0], out.velocity_ne_m_s[1]), complex(*velocity_ne_m_s)
        guarded = limit_approach(v, z - complex(*position_ne_m), radii, vel, p.vehicle_radius_m, p.stopping, v0, shares)
        if guarded == v:
            return out
        guarded = _limit(guarded, p.max_speed_m_s if max_speed_m_s is None else max_speed_m_s)
        return replace(out, velocity_ne_m_s=(guarded.real, guarded.imag), active=True)

    def _clear_of_movers(self, out: AvoidanceOutput, position_ne_m: NE, velocity_ne_m_s: NE, obstacles: ObstacleSet,
                         now_usec: int, max_speed_m_s: float | None) -> AvoidanceOutput:  # fmt: skip
        """Rule 14: the command checked against every mover's collision cone at once, along the path the vehicle
        flies from its velocity now (rule 15; fcc/avoidance/crowd.py)."""
        p = self.params
        if p.crowd_horizon_s <= 0.0:
            return out
        movers, statics, _ = self._split_for(obstacles)
        if not movers[0].size:
            return out
        v = complex(out.velocity_ne_m_s[0], out.velocity_ne_m_s[1])
        dt_s = (now_usec - obstacles.time_usec) * 1e-6  # the movers moved on to now, as _centers does
        cleared = guard_command(v, complex(*velocity_ne_m_s), movers, (statics[0], statics[2]), dt_s,
                                complex(*position_ne_m), p.crowd)  # fmt: skip
        if cleared == v:
            return out
        cleared = _limit(cleared, p.max_speed_m_s if max_speed_m_s is None else max_speed_m_s)
        return replace(out, velocity_ne_m_s=(cleared.real, cleared.imag), active=True)

    def _split_for(self, obstacles: ObstacleSet) -> tuple[tuple[np.ndarray, ...], ...]:
        """The obstacles avoided (``sources``), once per picture: the movers (centers at the set's time,
        velocities, E_br, speeds) for rules 14-16, the static ones (centers, radii, E_br, zero velocities) for
        rule 16, and those the stopping guard sees (centers, radii, velocities, the share of each cut taken: the
        static ones, and with ``stop_for_movers`` the movers after them; rules 12 and 21). A mover's box sees it
        coming, but not a mover the box has not picked while another is avoided."""
        got = self._split
        if got is None or got[0] is not obstacles or got[1] is not self.params:
            e, _, moving = self._arrays_for(obstacles)
            avoided = (obstacles.source & self.params.sources) != 0
            movers, still = moving & avoided, ~moving & avoided
            vo, zs = obstacles.vz[movers], obstacles.z[still]
            statics = (zs, obstacles.radii_m[still], e[still], np.zeros(zs.shape, complex))
            guard = (zs, statics[1], statics[3], np.ones(zs.size))
            if self.params.stop_for_movers and vo.size:
                traffic = (obstacles.source[movers] & TRAFFIC) != 0
                shares = np.where(traffic, self.params.stop_traffic_share, 1.0)  # another RUAV takes the rest
                guard = (np.concatenate((zs, obstacles.z[movers])),
                         np.concatenate((statics[1], obstacles.radii_m[movers])), np.concatenate((statics[3], vo)),
                         np.concatenate((guard[3], shares)))
            split = ((obstacles.z[movers], vo, e[movers], np.abs(vo)), statics, guard)
            got = (obstacles, self.params, split)
            self._split = got
        return got[2]

    def _steer(
        self,
        position_ne_m: NE,
        velocity_ne_m_s: NE,
        desired_velocity_ne_m_s: NE,
        obstacles: ObstacleSet,
        now_usec: int,
        max_speed_m_s: float | None,
        goal_ne_m: NE | None,
    ) -> AvoidanceOutput:
        """ODA + OAA: the box method's command (with rules 8-11 beyond the paper)."""
        p = self.params
        if not p.enabled or len(obstacles) == 0:
            if self._held is not None:
                self.reset()
            return AvoidanceOutput(velocity_ne_m_s=desired_velocity_ne_m_s)  # inactive: the guidance's command
        derived = self._arrays_for(obstacles)
        zp = complex(position_ne_m[0], position_ne_m[1])
        # the boxes: the movers' along the vehicle's own velocity (the paper), the static obstacles' beyond the
        # paper along the desired one, out to the goal (_box_velocity)
        own = _own_velocity(velocity_ne_m_s, desired_velocity_ne_m_s, p)
        w, reach = _box_velocity(velocity_ne_m_s, desired_velocity_ne_m_s, p), math.inf
        if goal_ne_m is not None and not p.paper:
            reach = abs(complex(goal_ne_m[0], goal_ne_m[1]) - zp)
        ws = (w, own)
        z = _centers(obstacles, now_usec)
        d = z - zp
        k = _detect_core(obstacles, p, w, d, -1, derived, reach, None if w == own else own)
        det = None if k < 0 else _engage(obstacles, k, zp, _box_own(ws, derived, k), z.item(k), p)
        if not p.paper:  # the turn onto the desired velocity, which the boxes along it do not see
            j = _momentum_threat(obstacles, p, complex(*velocity_ne_m_s), complex(*desired_velocity_ne_m_s), d,
                                 derived)  # fmt: skip
            if j >= 0 and j != k:
                k, det = j, _engage(obstacles, j, zp, own, z.item(j), p)
        held: Detection | None = None  # the obstacle held from earlier cycles, not yet passed
        if self._held is not None:
            h = obstacles.index_of(*self._held, self._hint)
            if h < 0:
                self.reset()  # gone from the picture
            elif h == k:
                held = det  # still in the box: not passed
            else:
                held = _engage(obstacles, h, zp, _box_own(ws, derived, h), z.item(h), p)
                beyond_goal = not held.moving and held.x_ip_m > reach
                if beyond_goal or passed(position_ne_m, desired_velocity_ne_m_s, held, p):
                    self.reset()
                    held = None
        resided = 0  # the side rule 20 turns the hold to, this cycle
        waiting = False  # rule 20 would change the side but the turn does not fit yet
        if det is not None and (held is None or det.index != held.index):
            cur, (side, kept) = det, self._first_side(det, now_usec)  # a new threat in the box: avoid it
            self._held, self.engaged_usec = (det.source, det.id), now_usec
        elif held is not None:
            cur, side, kept = held, self._side, True
            goal = None if goal_ne_m is None else complex(goal_ne_m[0], goal_ne_m[1])
            if goal != self._resided_goal:
                self._resided, self._resided_goal = {}, goal
            if self._resided.get(self._held, 0) < RESIDE_FLIPS_PER_LEG and _other_side_clearly(cur, side, p, zp, goal):
                if _turn_clear(zp, velocity_ne_m_s, desired_velocity_ne_m_s, cur, -side, obstacles, p, d, derived,
                               max_speed_m_s):  # fmt: skip
                    side, kept, resided = -side, False, -side  # rule 20: the short way round is the other side now
                else:  # too late to turn at this speed: slower, so that the turn fits a few cycles on
                    waiting = True
        else:
            return AvoidanceOutput(velocity_ne_m_s=desired_velocity_ne_m_s)  # inactive: the guidance's command
        self._hint = cur.index
        vmax = p.max_speed_m_s if max_speed_m_s is None else max_speed_m_s
        desired = complex(desired_velocity_ne_m_s[0], desired_velocity_ne_m_s[1])
        speed = max(abs(desired), p.hover_speed_m_s)
        aim = cur  # the obstacle whose tangent is flown: cur, or beyond the paper the group's outermost on the side
        chained, crowded = None, False
        if not p.paper and (cur.moving or kept):  # right of way, or a side held: kept through a group
            chained = _chain(zp, ws, cur, obstacles, p, side, speed, z, derived)
        if chained is None and not p.paper and cur.moving and side == RIGHT:
            # rule 13: the other RUAVs (ADS-B traffic) do not take the right of way away: they give way right too
            still = np.where(derived[2] & ((obstacles.source & TRAFFIC) != 0), -1.0, derived[0])
            if not _path_blocked(obstacles, p, d, _way(zp, cur, p, RIGHT), speed, cur.index, still):
                chained, crowded = cur, True  # blocked by movers only: right, and slower (they need the time)
        if chained is None:
            first, side = side, _choose_side(zp, cur, obstacles, p, side, speed, d, derived[0])
            if side == 0 and not p.paper:  # static, or a group of movers: around the whole group, either side
                for s in (first, -first):
                    chained = _chain(zp, ws, cur, obstacles, p, s, speed, z, derived)
                    if chained is not None:
                        side = s
                        break
        if chained is not None:
            aim = chained
        if resided and side == resided:
            # a budget per obstacle and leg: when the new side's way is blocked, the side check hands the side back,
            # and this rule would hand it over again (a pole and its neighbour, the hold passing between them and a
            # scan track dropping out of the picture for a cycle, which releases the hold)
            self._resided[self._held] = self._resided.get(self._held, 0) + 1
        creep = False
        if side == 0 and not p.paper:  # the deadlock breaker: braked long enough, creep on around it
            if self._braking_since is None:
                self._braking_since = now_usec
            elif now_usec - self._braking_since >= p.deadlock_s * 1e6:
                side, creep = self._side or cur.side, True
        elif side != 0:
            self._braking_since = None
        if side == 0:  # both ways around blocked: brake
            self._side = cur.side
            return AvoidanceOutput(
                velocity_ne_m_s=(0.0, 0.0),
                active=True,
                target_ne_m=None,
                obstacle_index=cur.index,
                side=0,
                braking=True,
                detection=cur,
            )
        self._side = side
        t_rel = _waypoint_rel(zp, aim, p, side)
        v = _tangent_velocity(t_rel, aim, desired, p.creep_speed_m_s if creep else vmax)
        if cur.in_box:  # rule 19: against a static obstacle the tangent clears it, the lateral force only widens
            pushed = v + _force(cur, p, side, 1.0 if p.paper or cur.moving else p.static_force)
            if p.paper or not p.force_check or not _pushed_into_another(zp, pushed, aim, cur, obstacles, p, side,
                                                                         speed, d, derived[0]):  # fmt: skip
                v = pushed
        if not p.paper:
            v = _adapted(v, desired, cur, p, obstacles, d, derived[0])
            self._last_side, self._last_active_usec = side, now_usec
        v = _limit(v, vmax * p.crowd_speed_fraction if crowded else vmax)
        if waiting:
            v = _limit(v, vmax * p.reside_wait_fraction)
        wp = _to_ground(zp, aim, t_rel)
        return AvoidanceOutput(
            velocity_ne_m_s=(v.real, v.imag),
            active=True,
            target_ne_m=(wp.real, wp.imag),
            obstacle_index=cur.index,
            side=side,
            braking=False,
            detection=cur,
        )


Avoider = SteeringAvoider  # the name the steering behaviours had before the seam (tests, tools/bench_avoid.py)
