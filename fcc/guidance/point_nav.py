"""Point-navigation guidance along a leg (paper section 4.1, eq. 12-17, as docs/paper.md corrects them).

Pure functions over plain floats, horizontal plane, NE metres:

* the future position P_f = P_c + V_c T (eq. 12-13, the velocity already in NED);
* the target point W_p on the leg W_s -> W_t, |P_f - P_c| ahead of the current position's projection on the leg
  (eq. 14; on the leg this is the printed |P_c - W_s| + |P_f - P_c|, off the leg the projection keeps W_p from
  running ahead), W_t itself once that passes the leg's end;
* the cross-track distance d (eq. 15) against the tube d_tube (twice the rotor radius): inside the tube the
  vehicle heads for W_t, outside it for W_p, back onto the leg;
* desired forward and side speeds u_d = u_max cos(psi_vtw - psi), v_d = v_max sin(psi_vtw - psi) toward the
  target (eq. 16-17), returned rotated to NED for the velocity loops; the heading command is psi_vtw, the nose
  along the way.

Near the leg's end the speed is limited to what a constant deceleration can bring down to the end speed in the
distance left, less what is flown before the velocity loop follows (sqrt(v_end^2 + 2 a (d - t_lag v))): zero at a
stop, a corner speed where the next leg turns, so the vehicle arrives inside its acceptance radius and turns
without overshooting the next leg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fcc.control.loops import wrap_pi  # the one angle wrap, [-pi, pi]

NE = tuple[float, float]


@dataclass(frozen=True, slots=True)
class GuidanceParams:
    lookahead_s: float = 1.5  # T of eq. 12
    min_lookahead_m: float = 3.0  # so a hovering vehicle still has a point ahead to fly to
    tube_m: float = 1.55  # d_tube: twice the rotor radius (X-Cell 60: 0.775 m)
    decel_m_s2: float = 1.0  # planned braking for the stop at a leg's end
    # The velocity loop follows a braking command about this late (its time constant, 0.67 s): the distance flown
    # meanwhile at the speed now is taken off the distance left, so the braking ends at the leg's end, not past it.
    brake_lag_s: float = 0.7
    stop_at_end: bool = True  # False when the next leg continues without a stop
    end_speed_m_s: float = 0.0  # with stop_at_end: the speed allowed at the leg's end (a corner taken flying)


@dataclass(frozen=True, slots=True)
class GuidanceOutput:
    velocity_ne_m_s: NE
    yaw_rad: float  # psi_vtw: toward the point being flown to
    target_ne_m: NE  # W_p or W_t
    cross_track_m: float  # signed, + when right of the leg
    along_track_m: float  # of the current position from W_s
    leg_length_m: float
    distance_to_end_m: float


def future_position(position_ne_m: NE, velocity_ne_m_s: NE, lookahead_s: float) -> NE:
    """Eq. 12-13: P_f = P_c + V_c T."""
    return (position_ne_m[0] + velocity_ne_m_s[0] * lookahead_s, position_ne_m[1] + velocity_ne_m_s[1] * lookahead_s)


def leg_guidance(
    start_ne_m: NE,
    end_ne_m: NE,
    position_ne_m: NE,
    velocity_ne_m_s: NE,
    yaw_rad: float,
    max_forward_m_s: float,
    max_side_m_s: float,
    params: GuidanceParams = GuidanceParams(),
) -> GuidanceOutput:
    """The velocity and heading command that flies the leg ``start -> end`` from the current position."""
    sn, se = start_ne_m
    en, ee = end_ne_m
    pn, pe = position_ne_m
    dn, de = en - sn, ee - se
    length = math.hypot(dn, de)
    to_end = math.hypot(en - pn, ee - pe)
    if length < 1e-6:  # a leg of zero length: fly to its point
        along, cross = 0.0, 0.0
        target = end_ne_m
    else:
        un, ue = dn / length, de / length
        rn, re = pn - sn, pe - se
        along = rn * un + re * ue
        cross = -rn * ue + re * un  # eq. 15, signed: + to the right of the direction of travel
        pf = future_position(position_ne_m, velocity_ne_m_s, params.lookahead_s)
        ahead = max(math.hypot(pf[0] - pn, pf[1] - pe), params.min_lookahead_m)
        s = along + ahead
        if abs(cross) <= params.tube_m or s >= length:
            target = end_ne_m  # inside the tube (or the look-ahead passes the end): straight for W_t
        else:
            target = (sn + un * s, se + ue * s)  # W_p, back onto the leg
    at_target = math.hypot(target[0] - pn, target[1] - pe) < 1e-6
    bearing = yaw_rad if at_target else math.atan2(target[1] - pe, target[0] - pn)
    speed_scale = 1.0
    if params.stop_at_end:
        lag_m = params.brake_lag_s * math.hypot(velocity_ne_m_s[0], velocity_ne_m_s[1])
        reachable = math.sqrt(params.end_speed_m_s**2 + 2.0 * params.decel_m_s2 * max(to_end - lag_m, 0.0))
        speed_scale = min(1.0, reachable / max(max_forward_m_s, 1e-6))
    err = wrap_pi(bearing - yaw_rad)
    u_d = max_forward_m_s * speed_scale * math.cos(err)  # eq. 16
    v_d = max_side_m_s * speed_scale * math.sin(err)  # eq. 17
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    velocity = (u_d * cy - v_d * sy, u_d * sy + v_d * cy)
    return GuidanceOutput(velocity, bearing, target, cross, along, length, to_end)


def passed_finish_line(origin_ne_m: NE, waypoint_ne_m: NE, position_ne_m: NE, within_m: float) -> bool:
    """Whether the position is past the waypoint's finish line (the perpendicular through it to the leg from
    ``origin_ne_m``) and no farther than ``within_m`` from the waypoint (ArduPlane's finish line, bounded)."""
    leg_n, leg_e = waypoint_ne_m[0] - origin_ne_m[0], waypoint_ne_m[1] - origin_ne_m[1]
    off_n, off_e = position_ne_m[0] - waypoint_ne_m[0], position_ne_m[1] - waypoint_ne_m[1]
    if within_m <= 0.0 or math.hypot(leg_n, leg_e) < 1e-6:
        return False
    return off_n * leg_n + off_e * leg_e >= 0.0 and math.hypot(off_n, off_e) <= within_m
