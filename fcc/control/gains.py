"""Gains and limits of the helicopter's loops, as frozen values.

The numbers are designed on the plant's model, not tuned by trial: `python tools/design_gains.py` trims and
linearizes the model around hover, places the poles of each axis loop by loop (docs/fcc-control.md, "Gains") and
prints these defaults; `--check` compares them with what is shipped here. The FCC ships only the numbers.

Units: the control channels are normalized ([-1, 1], RotorControls' scale), so a gain such as `roll_p_per_rad`
is "lateral cyclic per radian of roll error". Every gain is positive; the signs live in the loops.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class TrimFeedForward:
    """Hover trim of the design model (out of ground effect, 10 m): the loops' feed-forward.

    The integrators of the speed, yaw-rate and climb loops absorb whatever the real airframe's trim differs by, so
    these only have to be close. From `plant.dynamics.trim.hover_trim` via tools/design_gains.py.
    """

    lateral_cyclic: float = 0.01765
    longitudinal_cyclic: float = 0.003239
    tail_pitch: float = 0.2155
    collective: float = 0.2156
    roll_rad: float = 0.08056  # right side low: the rotor leans against the tail rotor's thrust
    pitch_rad: float = -0.001452
    # Tail pitch per unit of collective that cancels the main rotor's torque change: -B[r, col] / B[r, tail].
    tail_per_collective: float = 0.4938
    # Collective per unit of extra thrust / weight (g / -B[w, col]): tilt compensation, 1 / (cos roll cos pitch).
    collective_per_weight: float = 0.5331


@dataclass(frozen=True, slots=True)
class AttitudeLoopGains:
    """Roll and pitch by cyclic, PD with rate damping (paper eq. 18-19).

    Placed: a real attitude pole at -4 rad/s, the rotor-body mode kept at its open-loop frequency (which is what
    fixes the small rate gains: the rotor's flapping already damps the body rate, docs/fcc-control.md).
    """

    roll_p_per_rad: float = 0.9097  # lateral cyclic per rad of roll error
    roll_rate_d_per_rad_s: float = 0.01344  # lateral cyclic per rad/s of roll rate
    pitch_p_per_rad: float = 0.9124  # longitudinal cyclic per rad of pitch error
    pitch_rate_d_per_rad_s: float = 0.02532  # longitudinal cyclic per rad/s of pitch rate
    max_tilt_rad: float = 0.4363  # 25 deg: limit of the commanded tilt (roll and pitch together)


@dataclass(frozen=True, slots=True)
class SpeedLoopGains:
    """Forward and side speed (heading frame) -> pitch and roll commands, PI.

    Placed on each axis with its attitude loop closed: real poles at -1.5 rad/s (the response) and -0.35 rad/s
    (the integrator's slow tail, which trims out drag and trim errors).
    """

    forward_p_rad_per_m_s: float = 0.1072  # nose-down pitch per m/s of forward-speed error
    forward_i_rad_per_m: float = 0.02758  # pitch per m of integrated forward-speed error
    side_p_rad_per_m_s: float = 0.1048  # right roll per m/s of side-speed error
    side_i_rad_per_m: float = 0.02958
    integrator_limit_rad: float = 0.1396  # 8 deg of attitude: the trim roll (4.6 deg) with margin
    max_speed_m_s: float = 10.0  # envelope: any horizontal velocity command is limited to this


@dataclass(frozen=True, slots=True)
class PositionLoopGains:
    """Horizontal position error -> velocity command (P, limited), over the speed loops.

    The largest gain that keeps the slow poles' damping ratio at 0.7 (the pitch axis's, the slower of the two:
    one gain for both so a position error is flown at in a straight line).
    """

    p_per_s: float = 0.3116  # m/s of velocity command per m of position error
    max_speed_m_s: float = 5.0  # what position hold may ask for (its approach speed)


@dataclass(frozen=True, slots=True)
class HeadingLoopGains:
    """Heading (P) -> yaw-rate command (limited) -> tail pitch (PI on the yaw rate) (paper eq. 21).

    Placed: the yaw-rate loop's pair at 6 rad/s with damping 0.8, then the heading's real pole at -1.5 rad/s.
    """

    heading_p_per_s: float = 1.539  # rad/s of yaw-rate command per rad of heading error
    rate_p_per_rad_s: float = 0.1917  # tail pitch per rad/s of yaw-rate error
    rate_i_per_rad: float = 0.8093  # tail pitch per rad of integrated yaw-rate error
    integrator_limit: float = 0.3  # tail pitch the integrator may add
    max_yaw_rate_rad_s: float = 1.047  # 60 deg/s


@dataclass(frozen=True, slots=True)
class VerticalLoopGains:
    """Altitude (P) -> climb-rate command (limited) -> collective (PI on the vertical speed) (paper eq. 20).

    Placed: the vertical-speed loop's pair at 3 rad/s with damping 0.8, then the altitude's real pole at -0.8 rad/s.
    """

    altitude_p_per_s: float = 0.7971  # m/s of climb-rate command per m of altitude error
    climb_p_per_m_s: float = 0.2167  # collective per m/s of vertical-speed error
    climb_i_per_m: float = 0.4892  # collective per m of integrated vertical-speed error
    integrator_limit: float = 0.3  # collective the integrator may add or take away
    max_climb_m_s: float = 2.0
    max_descent_m_s: float = 1.5


@dataclass(frozen=True, slots=True)
class HeliGains:
    trim: TrimFeedForward = field(default_factory=TrimFeedForward)
    attitude: AttitudeLoopGains = field(default_factory=AttitudeLoopGains)
    speed: SpeedLoopGains = field(default_factory=SpeedLoopGains)
    position: PositionLoopGains = field(default_factory=PositionLoopGains)
    heading: HeadingLoopGains = field(default_factory=HeadingLoopGains)
    vertical: VerticalLoopGains = field(default_factory=VerticalLoopGains)


DEFAULT_GAINS = HeliGains()
