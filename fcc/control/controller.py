"""HeliController: the loops of fcc/control/loops.py chained, with their small state (integrators, held targets).

    nav (NavState) + setpoint (ControlSetpoint) + dt_s -> Actuators

Chain per axis (docs/fcc-control.md): horizontal position -> NE velocity (limited) -> heading-frame speed PI ->
roll/pitch command (tilt limited) -> cyclic PD; height -> climb rate (limited) -> collective PI; heading -> yaw
rate (limited) -> tail-pitch PI. No clock: time enters only as dt_s.

Input guard: a NavState with a non-finite value (or a degenerate quaternion) is not flown on: the controller
answers its last good output (the trims before the first) and leaves its state alone; `invalid_inputs` counts
those. Outputs are always finite and within [-1, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fcc.control.gains import DEFAULT_GAINS, HeliGains
from fcc.control.kernels import INVALID_INPUT, INVALID_OUTPUT, control_step, flat_gains
from fcc.control.loops import (
    altitude_rate,
    attitude_cyclic,
    clamp,
    climb_collective,
    heading_rate,
    heading_tail,
    limit_norm,
    position_velocity,
    speed_attitude,
)
from fcc.control.setpoint import Actuators, ControlSetpoint
from fcc.nav_state import NavState
from hil_bridge.runtime import slots_constructor

MAX_DT_S = 0.1  # a longer gap is a pause, not a step: integrate at most this much
_new_actuators = slots_constructor(Actuators)  # Actuators(...) without the frozen __init__'s cost (per cycle)
_MAX_TILT_FACTOR = 2.0  # 1 / cos(60 deg): beyond, tilt compensation would only add to the upset


def _valid(x: float | None) -> float | None:
    """The setpoint field, or None when absent or not finite (a non-finite field holds, it is not flown)."""
    return x if x is not None and math.isfinite(x) else None


def _valid_pair(v: tuple[float, float] | None) -> tuple[float, float] | None:
    return v if v is not None and math.isfinite(v[0] + v[1]) else None


@dataclass(frozen=True, slots=True)
class LoopState:
    """A snapshot of the controller's state and last internal commands (telemetry, tests)."""

    integ_forward_rad: float
    integ_side_rad: float
    integ_yaw: float
    integ_collective: float
    roll_cmd_rad: float
    pitch_cmd_rad: float
    yaw_rate_cmd_rad_s: float
    down_rate_cmd_m_s: float
    velocity_cmd_ne_m_s: tuple[float, float]
    invalid_inputs: int


class HeliController:
    """The helicopter's inner loops. Call `reset()` when arming; `update()` once per control cycle."""

    def __init__(self, gains: HeliGains = DEFAULT_GAINS) -> None:
        self.gains = gains
        t = gains.trim
        self._trim_tilt_factor = 1.0 / (math.cos(t.roll_rad) * math.cos(t.pitch_rad))
        self._kernel_gains_of = gains
        self._kernel_gains = flat_gains(gains)
        self._trim_out = Actuators(
            clamp(t.lateral_cyclic, -1.0, 1.0), clamp(t.longitudinal_cyclic, -1.0, 1.0),
            clamp(t.tail_pitch, -1.0, 1.0), clamp(t.collective, -1.0, 1.0),
        )  # fmt: skip
        self.invalid_inputs = 0
        self.reset()

    def reset(self) -> None:
        """Forget integrators, held targets and the last output (on arming)."""
        self._integ_n = 0.0  # the speed loop's integrators, held in the NE frame (see update)
        self._integ_e = 0.0
        self._integ_yaw = 0.0
        self._integ_col = 0.0
        self._hold_ne: tuple[float, float] | None = None
        self._hold_down: float | None = None
        self._hold_yaw: float | None = None
        self._last: Actuators | None = None
        self._cmds = (0.0, 0.0, 0.0, 0.0, (0.0, 0.0), 0.0)

    @property
    def state(self) -> LoopState:
        roll, pitch, rate, down_rate, vel, yaw = self._cmds
        cy, sy = math.cos(yaw), math.sin(yaw)
        integ_fwd, integ_side = cy * self._integ_n + sy * self._integ_e, cy * self._integ_e - sy * self._integ_n
        return LoopState(integ_fwd, integ_side, self._integ_yaw, self._integ_col, roll, pitch, rate,
                         down_rate, vel, self.invalid_inputs)  # fmt: skip

    def _safe(self) -> Actuators:
        self.invalid_inputs += 1
        return self._last if self._last is not None else self._trim_out

    def update(self, nav: NavState, sp: ControlSetpoint, dt_s: float) -> Actuators:
        """One control cycle: the actuators for this NavState and setpoint, dt_s after the previous cycle.

        The maths is ``kernels.control_step`` (compiled), bit for bit ``update_reference``'s."""
        pos, vel, down, climb, yaw, rate = (sp.position_ne_m, sp.velocity_ne_m_s, sp.down_m, sp.climb_rate_m_s,
                                            sp.yaw_rad, sp.yaw_rate_rad_s)  # fmt: skip
        nan = math.nan
        hold_ne, hold_down, hold_yaw = self._hold_ne, self._hold_down, self._hold_yaw
        if self.gains is not self._kernel_gains_of:  # retuned
            self._kernel_gains_of, self._kernel_gains = self.gains, flat_gains(self.gains)
        (status, lat, lon, tail, col, integ_n, integ_e, integ_c, integ_y, roll_c, pitch_c, r_c, vd_c, vn_c, ve_c,
         yaw_est, hold_ne_set, hold_n, hold_e, hold_down_set, hold_d, hold_yaw_set, hold_y) = control_step(
            self._kernel_gains, nav.attitude_q, nav.position_ned_m, nav.velocity_ned_m_s, nav.body_rates_frd_rad_s,
            float(dt_s), bool(nav.on_ground),
            nan if pos is None else float(pos[0]), nan if pos is None else float(pos[1]),
            nan if vel is None else float(vel[0]), nan if vel is None else float(vel[1]),
            nan if down is None else float(down), nan if climb is None else float(climb),
            nan if yaw is None else float(yaw), nan if rate is None else float(rate),
            self._integ_n, self._integ_e, self._integ_yaw, self._integ_col,
            hold_ne is not None, 0.0 if hold_ne is None else hold_ne[0], 0.0 if hold_ne is None else hold_ne[1],
            hold_down is not None, 0.0 if hold_down is None else hold_down,
            hold_yaw is not None, 0.0 if hold_yaw is None else hold_yaw,
        )  # fmt: skip
        if status == INVALID_INPUT:
            return self._safe()
        # A held target is kept as the very object it was (the reference keeps it so: no new tuple a cycle)
        self._hold_ne = None if not hold_ne_set else hold_ne if hold_ne is not None else (hold_n, hold_e)
        self._hold_down = hold_d if hold_down_set else None
        self._hold_yaw = hold_y if hold_yaw_set else None
        if status == INVALID_OUTPUT:
            return self._safe()
        self._integ_n, self._integ_e, self._integ_col, self._integ_yaw = integ_n, integ_e, integ_c, integ_y
        self._cmds = (roll_c, pitch_c, r_c, vd_c, (vn_c, ve_c), yaw_est)
        out = _new_actuators(lat, lon, tail, col)
        self._last = out
        return out

    def update_reference(self, nav: NavState, sp: ControlSetpoint, dt_s: float) -> Actuators:
        """``update`` in plain Python over ``fcc.control.loops``: the reference the compiled kernel is tested
        against (tests/fcc/test_kernels.py)."""
        g = self.gains
        qw, qx, qy, qz = nav.attitude_q
        pn, pe, pd = nav.position_ned_m
        vn, ve, vd = nav.velocity_ned_m_s
        p, q, r = nav.body_rates_frd_rad_s
        # One sum checks all 13 for NaN/inf (a sum that overflows is absurd input too).
        if not math.isfinite(qw + qx + qy + qz + pn + pe + pd + vn + ve + vd + p + q + r):
            return self._safe()
        nq = qw * qw + qx * qx + qy * qy + qz * qz
        if not 0.25 < nq < 4.0:  # far from a unit quaternion: not an attitude
            return self._safe()
        if nq != 1.0:
            s = 1.0 / math.sqrt(nq)
            qw, qx, qy, qz = qw * s, qx * s, qy * s, qz * s
        if 0.0 < dt_s <= MAX_DT_S:
            dt = dt_s
        else:  # a long gap integrates MAX_DT_S; NaN, zero or negative: nothing this cycle
            dt = MAX_DT_S if dt_s > MAX_DT_S else 0.0
        hold = nav.on_ground  # the skids hold it: nothing to integrate against

        # Attitude (3-2-1 Euler) and the tilt's cosine (R[2][2] = cos roll cos pitch)
        cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
        roll = math.atan2(2.0 * (qw * qx + qy * qz), cos_tilt)
        pitch = math.asin(clamp(2.0 * (qw * qy - qz * qx), -1.0, 1.0))
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

        # Horizontal: position -> NE velocity command (+ feed-forward), limited to the envelope
        pos_sp = _valid_pair(sp.position_ne_m)
        vel_sp = _valid_pair(sp.velocity_ne_m_s)
        vn_c, ve_c = vel_sp if vel_sp is not None else (0.0, 0.0)
        target = pos_sp
        if pos_sp is not None or vel_sp is not None:
            self._hold_ne = None
        else:
            if self._hold_ne is None:
                self._hold_ne = (pn, pe)
            target = self._hold_ne
        if target is not None:
            dvn, dve = position_velocity(g.position, target[0], target[1], pn, pe)
            vn_c += dvn
            ve_c += dve
        vn_c, ve_c = limit_norm(vn_c, ve_c, g.speed.max_speed_m_s)

        # Speeds in the heading frame -> roll and pitch commands -> cyclic. The speed integrators are kept in the
        # NE frame and turned into the heading frame each cycle: what they learn is mostly a steady wind's drag (the
        # airframe's own trim is the feed-forward), which stays put in NE as the heading turns.
        cy, sy = math.cos(yaw), math.sin(yaw)
        roll_c, pitch_c, integ_f, integ_s = speed_attitude(
            g.speed, g.attitude.max_tilt_rad, g.trim, cy * vn_c + sy * ve_c, cy * ve_c - sy * vn_c,
            cy * vn + sy * ve, cy * ve - sy * vn, cy * self._integ_n + sy * self._integ_e,
            cy * self._integ_e - sy * self._integ_n, dt, hold,
        )  # fmt: skip
        integ_n, integ_e = cy * integ_f - sy * integ_s, sy * integ_f + cy * integ_s
        lat, lon = attitude_cyclic(g.attitude, g.trim, roll_c, pitch_c, roll, pitch, p, q)

        # Vertical: height -> down-rate command -> collective
        climb = _valid(sp.climb_rate_m_s)
        down_ff = -climb if climb is not None else 0.0
        down_target = _valid(sp.down_m)
        if down_target is not None or climb is not None:
            self._hold_down = None
        else:
            if self._hold_down is None:
                self._hold_down = pd
            down_target = self._hold_down
        vg = g.vertical
        if down_target is not None:
            vd_c = altitude_rate(vg, down_target, pd, down_ff)
        else:
            vd_c = clamp(down_ff, -vg.max_climb_m_s, vg.max_descent_m_s)
        tilt_factor = 1.0 / cos_tilt if cos_tilt > 1.0 / _MAX_TILT_FACTOR else _MAX_TILT_FACTOR
        col, integ_c = climb_collective(
            vg, g.trim, vd_c, vd, tilt_factor - self._trim_tilt_factor, self._integ_col, dt, hold
        )
        col = clamp(col, -1.0, 1.0)

        # Heading -> yaw-rate command -> tail pitch
        rate_sp = _valid(sp.yaw_rate_rad_s)
        rate_ff = rate_sp if rate_sp is not None else 0.0
        yaw_sp = _valid(sp.yaw_rad)
        hg = g.heading
        if yaw_sp is not None:
            self._hold_yaw = None
            r_c = heading_rate(hg, yaw_sp, yaw, rate_ff)
        elif rate_sp is not None:
            self._hold_yaw = None
            r_c = clamp(rate_ff, -hg.max_yaw_rate_rad_s, hg.max_yaw_rate_rad_s)
        else:
            if self._hold_yaw is None:
                self._hold_yaw = yaw
            r_c = heading_rate(hg, self._hold_yaw, yaw, 0.0)
        tail, integ_y = heading_tail(hg, g.trim, r_c, r, col, self._integ_yaw, dt, hold)

        lat = clamp(lat, -1.0, 1.0)
        lon = clamp(lon, -1.0, 1.0)
        tail = clamp(tail, -1.0, 1.0)
        # Belt and braces: whatever slipped through (inf - inf in a setpoint), never fly a NaN
        if not math.isfinite(lat + lon + tail + col + integ_f + integ_s + integ_c + integ_y):
            return self._safe()
        self._integ_n, self._integ_e, self._integ_col, self._integ_yaw = integ_n, integ_e, integ_c, integ_y
        self._cmds = (roll_c, pitch_c, r_c, vd_c, (vn_c, ve_c), yaw)
        out = Actuators(lat, lon, tail, col)
        self._last = out
        return out
