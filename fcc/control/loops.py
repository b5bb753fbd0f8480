"""The helicopter's loops as pure functions over plain floats (no I/O, no clock: dt is passed in, in seconds).

Each loop returns its output and, where it has one, its integrator's next value; the caller keeps the state.
Sign conventions (RotorControls'): + lateral cyclic rolls right, + longitudinal cyclic pitches nose up, + tail
pitch yaws right, + collective climbs. NED: down is +, so a climb is a negative down rate.

Anti-windup everywhere: an integrator is clamped to its limit, does not move while `hold` is set (on the ground,
where the skids hold the vehicle), and does not move while the output it feeds is saturated.
"""

from __future__ import annotations

import math

from fcc.control.gains import (
    AttitudeLoopGains,
    HeadingLoopGains,
    PositionLoopGains,
    SpeedLoopGains,
    TrimFeedForward,
    VerticalLoopGains,
)

_TAU = 2.0 * math.pi


def clamp(x: float, lo: float, hi: float) -> float:
    """x limited to [lo, hi]; +-inf are limited too (NaN passes through: callers check finiteness)."""
    return lo if x < lo else hi if x > hi else x


def wrap_pi(angle_rad: float) -> float:
    """The angle in [-pi, pi] (IEEE remainder: exact, and cheap even for large angles)."""
    return math.remainder(angle_rad, _TAU)


def limit_norm(x: float, y: float, limit: float) -> tuple[float, float]:
    """(x, y) scaled down to a length of at most limit, its direction kept (inf components are clamped first)."""
    x = clamp(x, -limit, limit)
    y = clamp(y, -limit, limit)
    n2 = x * x + y * y
    if n2 > limit * limit:
        s = limit / math.sqrt(n2)
        return x * s, y * s
    return x, y


def attitude_cyclic(
    g: AttitudeLoopGains, trim: TrimFeedForward, roll_cmd_rad: float, pitch_cmd_rad: float, roll_rad: float,
    pitch_rad: float, roll_rate_rad_s: float, pitch_rate_rad_s: float,
) -> tuple[float, float]:  # fmt: skip
    """(lateral, longitudinal) cyclic: PD on roll and pitch with rate damping (paper eq. 18-19).

    A roll above its command gives left (negative) lateral cyclic; a nose above its command, forward (negative)
    longitudinal cyclic. Unclamped: the caller clamps to [-1, 1].
    """
    lat = trim.lateral_cyclic + g.roll_p_per_rad * (roll_cmd_rad - roll_rad) - g.roll_rate_d_per_rad_s * roll_rate_rad_s
    lon = (
        trim.longitudinal_cyclic
        + g.pitch_p_per_rad * (pitch_cmd_rad - pitch_rad)
        - g.pitch_rate_d_per_rad_s * pitch_rate_rad_s
    )
    return lat, lon


def speed_attitude(
    g: SpeedLoopGains, max_tilt_rad: float, trim: TrimFeedForward, forward_cmd_m_s: float, side_cmd_m_s: float,
    forward_m_s: float, side_m_s: float, integ_forward_rad: float, integ_side_rad: float, dt_s: float, hold: bool,
) -> tuple[float, float, float, float]:  # fmt: skip
    """(roll_cmd, pitch_cmd, integ_forward, integ_side): speeds in the heading frame -> attitude, PI.

    Too slow forward -> nose down; too slow to the right -> roll right. The trim attitude is the feed-forward;
    the commanded tilt (trim included) is limited to max_tilt_rad as a vector, so a combined command keeps its
    direction.
    """
    err_f = forward_cmd_m_s - forward_m_s
    err_s = side_cmd_m_s - side_m_s
    pitch_cmd = trim.pitch_rad - (g.forward_p_rad_per_m_s * err_f + integ_forward_rad)
    roll_cmd = trim.roll_rad + g.side_p_rad_per_m_s * err_s + integ_side_rad
    tilt2 = roll_cmd * roll_cmd + pitch_cmd * pitch_cmd
    if tilt2 > max_tilt_rad * max_tilt_rad:
        s = max_tilt_rad / math.sqrt(tilt2)
        return roll_cmd * s, pitch_cmd * s, integ_forward_rad, integ_side_rad  # saturated: integrators held
    if not hold and dt_s > 0.0:
        lim = g.integrator_limit_rad
        integ_forward_rad = clamp(integ_forward_rad + g.forward_i_rad_per_m * err_f * dt_s, -lim, lim)
        integ_side_rad = clamp(integ_side_rad + g.side_i_rad_per_m * err_s * dt_s, -lim, lim)
    return roll_cmd, pitch_cmd, integ_forward_rad, integ_side_rad


def position_velocity(
    g: PositionLoopGains, north_sp_m: float, east_sp_m: float, north_m: float, east_m: float
) -> tuple[float, float]:
    """NE velocity command toward a horizontal position setpoint: P, limited to g.max_speed_m_s (straight at it)."""
    return limit_norm(g.p_per_s * (north_sp_m - north_m), g.p_per_s * (east_sp_m - east_m), g.max_speed_m_s)


def heading_tail(
    g: HeadingLoopGains, trim: TrimFeedForward, yaw_rate_cmd_rad_s: float, yaw_rate_rad_s: float,
    collective: float, integ: float, dt_s: float, hold: bool,
) -> tuple[float, float]:  # fmt: skip
    """(tail_pitch, integ): PI on the yaw rate, plus the torque feed-forward of collective.

    Yawing right faster than commanded -> less tail pitch. The rate command comes from `heading_rate`.
    """
    err = yaw_rate_cmd_rad_s - yaw_rate_rad_s
    out = trim.tail_pitch + trim.tail_per_collective * (collective - trim.collective) + g.rate_p_per_rad_s * err + integ
    if not hold and dt_s > 0.0 and ((-1.0 < out < 1.0) or (out >= 1.0 and err < 0.0) or (out <= -1.0 and err > 0.0)):
        lim = g.integrator_limit
        integ = clamp(integ + g.rate_i_per_rad * err * dt_s, -lim, lim)
    return out, integ


def heading_rate(g: HeadingLoopGains, yaw_sp_rad: float, yaw_rad: float, yaw_rate_ff_rad_s: float) -> float:
    """Yaw-rate command (rad/s, + right) holding a heading: P on the wrapped error plus a feed-forward, limited."""
    cmd = g.heading_p_per_s * wrap_pi(yaw_sp_rad - yaw_rad) + yaw_rate_ff_rad_s
    return clamp(cmd, -g.max_yaw_rate_rad_s, g.max_yaw_rate_rad_s)


def altitude_rate(g: VerticalLoopGains, down_sp_m: float, down_m: float, down_rate_ff_m_s: float) -> float:
    """Down-rate command (m/s, NED: negative climbs) holding a height: P plus a feed-forward, limited."""
    return clamp(g.altitude_p_per_s * (down_sp_m - down_m) + down_rate_ff_m_s, -g.max_climb_m_s, g.max_descent_m_s)


def climb_collective(
    g: VerticalLoopGains, trim: TrimFeedForward, down_rate_cmd_m_s: float, down_rate_m_s: float,
    tilt_excess: float, integ: float, dt_s: float, hold: bool,
) -> tuple[float, float]:  # fmt: skip
    """(collective, integ): PI on the vertical speed, hover collective and tilt compensation as feed-forward.

    Sinking faster than commanded -> more collective. tilt_excess = 1 / (cos roll cos pitch) minus its trim value:
    the extra thrust (per weight) a tilted rotor needs to hold the same vertical force.
    """
    err = down_rate_m_s - down_rate_cmd_m_s
    out = trim.collective + trim.collective_per_weight * tilt_excess + g.climb_p_per_m_s * err + integ
    if not hold and dt_s > 0.0 and ((-1.0 < out < 1.0) or (out >= 1.0 and err < 0.0) or (out <= -1.0 and err > 0.0)):
        lim = g.integrator_limit
        integ = clamp(integ + g.climb_i_per_m * err * dt_s, -lim, lim)
    return out, integ
