"""The FCC's state estimator: HIL_SENSOR and HIL_GPS in, NavState out. Sensors only, never the plant's truth.

Every sample is checked before it is used: a NaN, an infinite or a physically absurd value (beyond what the
sensor could measure) rejects the whole sample and is counted; a run of rejected IMU samples raises
``imu_failed``, which the FCC's failsafe acts on instead of flying on garbage. GPS fixes without a 3D fix, out of
range, or jumping far from the estimate are rejected likewise.

The local NED frame's origin is the first good GPS fix (latitude, longitude and GPS altitude); heights come from
the barometer, referenced to that same instant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fcc.estimation.attitude import AttitudeFilter, AttitudeGains
from fcc.estimation.inertial_nav import GRAVITY_M_S2, GpsInnovation, InertialNav, InertialNavGains
from fcc.estimation.innovation import (
    DivergenceMonitor,
    FailTimer,
    InnovationGates,
    Trust,
    grown_variance,
    innovation_test_ratio,
)
from fcc.estimation.kernels import imu_step
from fcc.estimation.matched_accel import MatchedAcceleration
from fcc.nav_state import NavState
from hil_bridge.contract import FIELD_ABS_PRESSURE, FIELD_ACCEL, FIELD_GYRO, FIELD_MAG, GpsFix, SensorSample
from hil_bridge.geo import GeoPoint, LocalFrame
from hil_bridge.runtime import slots_constructor

# What the sensors can physically report (a ±16 g accelerometer, a ±2000 deg/s gyro, the Earth's field with
# margin, the atmosphere from sea level to far above a helicopter's ceiling): beyond it a value is garbage.
MAX_ACCEL_M_S2 = 16 * 9.80665
MAX_GYRO_RAD_S = math.radians(2000.0)
MAX_MAG_GAUSS = 4.0
PRESSURE_RANGE_HPA = (300.0, 1100.0)
GPS_ACCEL_TAU_S = 0.3  # low-pass of the GPS-derived acceleration (velocity noise differentiated is loud)
_ZERO = (0.0, 0.0, 0.0)
MAX_DT_S = 0.1  # corrections are applied over at most this much (a longer gap would overshoot the gains)
# A gap up to this long (a starved process: samples late or lost) is integrated as one step; a longer one is a
# restart of the attitude. Not re-initialising at shorter gaps matters in flight: a rotorcraft's accelerometer
# reads the rotor's thrust, along the body's z axis whatever the tilt, so "level" is all it could say.
MAX_GAP_S = 1.0
GPS_LOST_ACCEL_WEIGHT = 0.1  # the accelerometer's share in roll and pitch while GPS is lost (a 10 s time constant)
LANDED_MAX_HEIGHT_M = 0.7  # above the start height: higher than this the vehicle is flying, however still
_new_nav_state = slots_constructor(NavState)  # NavState(...) positionally, without the frozen __init__'s cost


@dataclass(frozen=True, slots=True)
class EstimatorConfig:
    attitude: AttitudeGains = AttitudeGains()
    nav: InertialNavGains = InertialNavGains()
    declination_rad: float = math.radians(4.5)  # the local field's declination (a parameter, as PX4's EKF2_MAG_DECL)
    imu_fail_after: int = 25  # consecutive rejected IMU samples: 0.1 s at 250 Hz
    gps_timeout_s: float = 1.0
    gates: InnovationGates = InnovationGates()  # innovation checks and resets (fcc.estimation.innovation)
    converge_after_s: float = 3.0  # of clean IMU data and GPS before arming is allowed
    landed_after_s: float = 1.0


@dataclass
class EstimatorCounters:
    imu_rejected: int = 0
    gps_rejected: int = 0
    time_rejected: int = 0


class Estimator:
    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self.config = config or EstimatorConfig()
        self.reset()

    def reconfigure(self, config: EstimatorConfig) -> None:
        """New parameters without losing the estimate (a GCS tuning in flight)."""
        self.config = config
        self.attitude.gains = config.attitude
        self.attitude.declination_rad = config.declination_rad
        self.nav.set_gains(config.nav)

    def reset(self) -> None:
        """Forget everything: at start, and when the plant signals a simulation reset."""
        self.divergence = DivergenceMonitor(self.config.gates)
        self._gps_pos_fail, self._gps_vel_fail = FailTimer(), FailTimer()
        self._baro_fail, self._tilt_fail = FailTimer(), FailTimer()
        self._gps_fused_usec: int | None = None
        self._baro_fused_usec: int | None = None
        self._pos_failed = self._vel_failed = False
        self.attitude = AttitudeFilter(self.config.attitude, self.config.declination_rad)
        self.nav = InertialNav(self.config.nav)
        self.counters = EstimatorCounters()
        self.frame: LocalFrame | None = None
        self.last_time_usec: int | None = None
        self.last_gps_usec: int | None = None
        self.consecutive_imu_rejects = 0
        self.imu_failed = False
        self._baro_ref_alt_m: float | None = None
        self._last_baro_alt_m: float | None = None
        self._clean_since_usec: int | None = None
        self._still_since_usec: int | None = None
        self.state: NavState | None = None
        # The vehicle's acceleration from GPS velocity, low-passed: independent of the attitude estimate, so it
        # can tell the attitude filter how much of the specific force is not gravity (the inertial navigation's
        # own acceleration is the accelerometer rotated by that very attitude, and would only echo it back).
        self._gps_accel_ned_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._last_gps_velocity: tuple[int, tuple[float, float, float]] | None = None
        # ... and the accelerometer's over the same intervals through the same filter (fcc.estimation.matched_accel)
        self._imu_accel = MatchedAcceleration()

    # --- health -------------------------------------------------------------------------------------------
    @property
    def trust(self) -> Trust:
        """Whether the estimate can be trusted (innovation checks; fcc.estimation.innovation)."""
        return self.divergence.trust

    def gps_ok(self, now_usec: int | None = None) -> bool:
        now = self.last_time_usec if now_usec is None else now_usec
        return (
            self.last_gps_usec is not None
            and now is not None
            and now - self.last_gps_usec <= self.config.gps_timeout_s * 1e6
        )

    @property
    def converged(self) -> bool:
        """Attitude, position and height have had clean data for long enough: arming may be allowed."""
        if self.imu_failed or self._clean_since_usec is None or self.last_time_usec is None:
            return False
        clean_s = (self.last_time_usec - self._clean_since_usec) * 1e-6
        return (
            clean_s >= self.config.converge_after_s
            and self.gps_ok()
            and self.nav.horizontal_initialized
            and self.nav.last_gps_innovation_m < 3.0
        )

    # --- inputs -------------------------------------------------------------------------------------------
    def on_sensor(self, sample: SensorSample) -> NavState | None:
        """Fuse one HIL_SENSOR; the new estimate, or None when the sample was refused or nothing is known yet."""
        if not _imu_sample_ok(sample):
            self.counters.imu_rejected += 1
            self._imu_bad()
            return None
        if sample.reset:
            self.reset()  # the simulation restarted: so do we
        if self.last_time_usec is not None and sample.time_usec <= self.last_time_usec:
            self.counters.time_rejected += 1
            return None
        dt = 0.0 if self.last_time_usec is None else (sample.time_usec - self.last_time_usec) * 1e-6
        self.last_time_usec = sample.time_usec
        self.consecutive_imu_rejects = 0
        if self._clean_since_usec is None:
            self._clean_since_usec = sample.time_usec
        has_mag = sample.fields_updated & FIELD_MAG == FIELD_MAG
        if not self.attitude.initialized or dt > MAX_GAP_S:
            self.attitude.initialize(sample.accel_frd_m_s2, sample.mag_frd_gauss)
            self._imu_accel.clear()  # the integral has a hole here
            self._clean_since_usec = sample.time_usec
            dt = 0.0
        gps_ok = self.gps_ok(sample.time_usec)  # once a sample: only a fix (on_gps) changes it
        if dt > 0.0:
            self._imu_step(sample, has_mag, dt, gps_ok)
        if sample.fields_updated & FIELD_ABS_PRESSURE:
            self._fuse_baro(sample.pressure_alt_m, sample.time_usec, min(dt, MAX_DT_S))
        self.divergence.tick(sample.time_usec)
        p, v = self.nav.position_ned_m, self.nav.velocity_ned_m_s
        state = _new_nav_state(sample.time_usec, (p[0], p[1], p[2]), (v[0], v[1], v[2]), self.attitude.q,
                               self.attitude.last_rates_rad_s, self._landed(sample.time_usec),
                               self.nav.horizontal_initialized and gps_ok)  # fmt: skip
        self.state = state
        return state

    def on_gps(self, fix: GpsFix) -> bool:
        """Fuse one HIL_GPS; False (and counted) when it was refused."""
        if not _gps_fix_ok(fix):
            self.counters.gps_rejected += 1
            return False
        if self.frame is None:
            if self._last_baro_alt_m is None:
                return False  # wait for the barometer so both heights refer to the same instant
            self.frame = LocalFrame(GeoPoint(fix.lat_deg, fix.lon_deg, fix.alt_msl_m))
            self._baro_ref_alt_m = self._last_baro_alt_m
            self.nav.reset_horizontal(0.0, 0.0, fix.velocity_ned_m_s[0], fix.velocity_ned_m_s[1])
            self.nav.reset_vertical(0.0, fix.velocity_ned_m_s[2])
            self.last_gps_usec = fix.time_usec
            return True
        self._update_gps_accel(fix)
        north, east, _ = self.frame.to_ned(GeoPoint(fix.lat_deg, fix.lon_deg, fix.alt_msl_m))
        vn, ve = fix.velocity_ned_m_s[0], fix.velocity_ned_m_s[1]
        dt = 0.1 if self.last_gps_usec is None else min(max((fix.time_usec - self.last_gps_usec) * 1e-6, 0.0), 1.0)
        outage = not self.gps_ok(fix.time_usec)
        # The receiver is healthy whatever the checks say: a fix that fails them does not make GPS "lost".
        self.last_gps_usec = fix.time_usec
        if outage:  # after an outage, start again from the fix
            self.nav.reset_horizontal(north, east, vn, ve)
            self._gps_fused_usec = fix.time_usec
            return True
        innov = self.nav.gps_innovation(fix.time_usec, north, east, vn, ve)
        if self._gps_checks_pass(fix, innov):
            self.nav.correct_gps(innov, min(dt, MAX_DT_S))
            self._gps_fused_usec = fix.time_usec
            return True
        self.counters.gps_rejected += 1
        reset_after = self.config.gates.reset_after_s
        pos_due = self._gps_pos_fail.update(True, fix.time_usec, reset_after) if self._pos_failed else False
        vel_due = self._gps_vel_fail.update(True, fix.time_usec, reset_after) if self._vel_failed else False
        if pos_due or vel_due:
            self.nav.reset_horizontal(north, east, vn, ve)
            self._gps_fused_usec = fix.time_usec
            self._gps_pos_fail.clear()
            self._gps_vel_fail.clear()
            self.divergence.reset_done(fix.time_usec, "GPS position" if pos_due else "GPS velocity")
        return False

    # --- internals ----------------------------------------------------------------------------------------
    def _update_gps_accel(self, fix: GpsFix) -> None:
        last = self._last_gps_velocity
        self._last_gps_velocity = (fix.time_usec, fix.velocity_ned_m_s)
        if last is None:
            return
        dt = (fix.time_usec - last[0]) * 1e-6
        if not 0.0 < dt <= 0.5:
            self._gps_accel_ned_m_s2 = (0.0, 0.0, 0.0)
            self._imu_accel.clear()
            return
        alpha = dt / (GPS_ACCEL_TAU_S + dt)
        self._gps_accel_ned_m_s2 = tuple(  # type: ignore[assignment]
            a + alpha * ((v - v0) / dt - a)
            for a, v, v0 in zip(self._gps_accel_ned_m_s2, fix.velocity_ned_m_s, last[1], strict=True)
        )
        delay_usec = int(self.config.nav.gps_delay_s * 1e6)  # both fixes describe the vehicle this long before
        self._imu_accel.on_fix_interval(last[0] - delay_usec, fix.time_usec - delay_usec, alpha,
                                        self._gps_accel_ned_m_s2)  # fmt: skip

    def _imu_bad(self) -> None:
        self.consecutive_imu_rejects += 1
        self._clean_since_usec = None
        if self.consecutive_imu_rejects >= self.config.imu_fail_after:
            self.imu_failed = True

    def _gps_checks_pass(self, fix: GpsFix, innov: GpsInnovation) -> bool:
        """Position and velocity against their gates (EKF2: the larger of the two axes' test ratios)."""
        g = self.config.gates
        since_s = 0.0 if self._gps_fused_usec is None else (fix.time_usec - self._gps_fused_usec) * 1e-6
        pos_noise = max(g.gps_pos_noise_m, fix.eph_m or 0.0)
        pos_var = pos_noise * pos_noise + grown_variance(g.pos_state_sigma_m, g.pos_growth_m_s, since_s)
        vel_var = g.gps_vel_noise_m_s**2 + grown_variance(g.vel_state_sigma_m_s, g.vel_growth_m_s2, since_s)
        pos_ratio = max(innovation_test_ratio(x, pos_var, g.gate_sigma) for x in (innov.north_m, innov.east_m))
        vel_ratio = max(innovation_test_ratio(x, vel_var, g.gate_sigma) for x in (innov.vn_m_s, innov.ve_m_s))
        c = self.divergence.counters
        c.worst_gps_ratio = max(c.worst_gps_ratio, pos_ratio, vel_ratio)
        self._pos_failed, self._vel_failed = pos_ratio > 1.0, vel_ratio > 1.0
        c.gps_pos_failed += self._pos_failed
        c.gps_vel_failed += self._vel_failed
        if not self._pos_failed:
            self._gps_pos_fail.clear()
        if not self._vel_failed:
            self._gps_vel_fail.clear()
        if self._pos_failed or self._vel_failed:
            self.divergence.failed(fix.time_usec)
            return False
        return True

    def _imu_step(self, sample: SensorSample, has_mag: bool, dt: float, gps_ok: bool) -> None:
        """Attitude, inertial navigation and the tilt check for one sample: the maths in one compiled call
        (``kernels.imu_step``: ``AttitudeFilter.update``, ``InertialNav.predict`` and the tilt check's angle)."""
        att, nav = self.attitude, self.nav
        boost = att.take_boost(dt)
        an, ae, _ = nav.accel_ned_m_s2
        # GPS lost after it was had (in flight, typically): roll and pitch from the gyro, the accelerometer's
        # say cut to GPS_LOST_ACCEL_WEIGHT, for it cannot tell a tilt held to brake from level.
        weight = GPS_LOST_ACCEL_WEIGHT if nav.horizontal_initialized and not gps_ok else 1.0
        p, v, b = nav.position_ned_m, nav.velocity_ned_m_s, nav.accel_bias_ned_m_s2
        accel = sample.accel_frd_m_s2
        # GPS and accelerometer compared over the same delayed intervals: their difference is the attitude's
        # error alone, in a turn as in the hover, so manoeuvring does not weigh the accelerometer down then
        imu_acc, gps_acc = self._imu_accel, self._gps_accel_ned_m_s2
        matched = imu_acc.matched
        lag = tuple(g - m for g, m in zip(gps_acc, imu_acc.filtered_ned_m_s2, strict=True)) if matched else _ZERO
        manoeuvre = 0.0 if matched else math.hypot(an, ae)
        att.q, att.gyro_bias_rad_s, att.last_rates_rad_s, nav.accel_ned_m_s2, p1, v1, tilt_rad = imu_step(
            att.q, att.gyro_bias_rad_s, sample.gyro_frd_rad_s, accel, sample.mag_frd_gauss, has_mag, dt,
            gps_acc, gps_ok, manoeuvre, weight, boost, att.kernel_gains, float(att.declination_rad),
            (p[0], p[1], p[2]), (v[0], v[1], v[2]), (b[0], b[1], b[2]), lag, matched,
        )  # fmt: skip
        a = nav.accel_ned_m_s2
        imu_acc.add(sample.time_usec, (a[0] - b[0], a[1] - b[1], a[2] - b[2]), dt)  # the bias is the nav's own
        p[0], p[1], p[2] = p1
        v[0], v[1], v[2] = v1
        nav.record(sample.time_usec, p1, v1)
        if gps_ok and nav.horizontal_initialized and self._last_gps_velocity:
            self._tilt_checked(sample, math.degrees(tilt_rad) > self.config.gates.tilt_gate_deg)

    def _tilt_checked(self, sample: SensorSample, failed: bool) -> None:
        g = self.config.gates
        an, ae, ad = self._gps_accel_ned_m_s2
        predicted_ned = (an, ae, ad - GRAVITY_M_S2)
        if failed:
            self.divergence.counters.tilt_failed += 1
            self.divergence.failed(sample.time_usec)
        if self._tilt_fail.update(failed, sample.time_usec, g.reset_after_s):
            self.attitude.align_tilt(sample.accel_frd_m_s2, predicted_ned)
            self._imu_accel.clear()  # what it integrated went through the attitude just thrown away
            self._tilt_fail.clear()
            self.divergence.reset_done(sample.time_usec, "tilt")

    def _fuse_baro(self, pressure_alt_m: float, now_usec: int, dt_s: float) -> None:
        self._last_baro_alt_m = pressure_alt_m
        if self._baro_ref_alt_m is None:
            return
        down = -(pressure_alt_m - self._baro_ref_alt_m)
        if not self.nav.vertical_initialized:
            self.nav.reset_vertical(down)
            self._baro_fused_usec = now_usec
            return
        if dt_s <= 0.0:
            return
        g = self.config.gates
        since_s = 0.0 if self._baro_fused_usec is None else (now_usec - self._baro_fused_usec) * 1e-6
        var = g.baro_noise_m**2 + grown_variance(g.height_state_sigma_m, g.height_growth_m_s, since_s)
        ratio = innovation_test_ratio(down - self.nav.position_ned_m[2], var, g.gate_sigma)
        c = self.divergence.counters
        c.worst_baro_ratio = max(c.worst_baro_ratio, ratio)
        failed = ratio > 1.0
        if not failed:
            self._baro_fail.clear()
            self.nav.correct_height(down, dt_s)
            self._baro_fused_usec = now_usec
            return
        c.baro_failed += 1
        self.divergence.failed(now_usec)
        if self._baro_fail.update(True, now_usec, g.reset_after_s):
            vd = (
                self._last_gps_velocity[1][2]
                if self._last_gps_velocity and self.gps_ok(now_usec)
                else self.nav.velocity_ned_m_s[2]
            )
            self.nav.reset_vertical(down, vd)
            self._baro_fused_usec = now_usec
            self._baro_fail.clear()
            self.divergence.reset_done(now_usec, "baro")

    def _landed(self, now_usec: int) -> bool:
        v = self.nav.velocity_ned_m_s
        rates = self.attitude.last_rates_rad_s
        # Still is not enough (a steady hover is still): it must also be near the ground, taken as the height
        # where the FCC started (no terrain data: flat ground, as in the plant's world).
        still = (
            self.nav.position_ned_m[2] > -LANDED_MAX_HEIGHT_M
            and abs(v[2]) < 0.3
            and math.hypot(v[0], v[1]) < 0.5
            and math.sqrt(rates[0] ** 2 + rates[1] ** 2 + rates[2] ** 2) < 0.15
        )
        if not still:
            self._still_since_usec = None
            return False
        if self._still_since_usec is None:
            self._still_since_usec = now_usec
        return (now_usec - self._still_since_usec) * 1e-6 >= self.config.landed_after_s


def _finite(values: tuple[float, ...]) -> bool:
    return all(math.isfinite(x) for x in values)


def _imu_sample_ok(s: SensorSample) -> bool:
    need = FIELD_ACCEL | FIELD_GYRO
    if s.fields_updated & need != need:
        return False
    # Chained comparisons, no generators (every cycle): NaN fails every comparison, so these also refuse it.
    ax, ay, az = s.accel_frd_m_s2
    gx, gy, gz = s.gyro_frd_rad_s
    mx, my, mz = s.mag_frd_gauss
    a, w, m = MAX_ACCEL_M_S2, MAX_GYRO_RAD_S, MAX_MAG_GAUSS
    if not (-a <= ax <= a and -a <= ay <= a and -a <= az <= a and -w <= gx <= w and -w <= gy <= w
            and -w <= gz <= w and -m <= mx <= m and -m <= my <= m and -m <= mz <= m):  # fmt: skip
        return False
    if not math.isfinite(s.pressure_alt_m):
        return False
    if s.fields_updated & FIELD_ABS_PRESSURE:
        lo, hi = PRESSURE_RANGE_HPA
        if not (lo <= s.abs_pressure_hpa <= hi):
            return False
    return True


def _gps_fix_ok(f: GpsFix) -> bool:
    return (
        f.fix_type >= 3
        and _finite((f.lat_deg, f.lon_deg, f.alt_msl_m, *f.velocity_ned_m_s))
        and -90.0 <= f.lat_deg <= 90.0
        and -180.0 <= f.lon_deg <= 180.0
        and max(abs(x) for x in f.velocity_ned_m_s) < 100.0
    )
