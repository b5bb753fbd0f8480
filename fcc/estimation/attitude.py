"""Attitude from gyro, accelerometer and magnetometer: a Mahony complementary filter with gyro-bias estimation.

The gyro is integrated; the accelerometer corrects roll and pitch by comparing the measured specific force with
the one the current attitude predicts (gravity minus the vehicle's own acceleration, which the inertial navigation
supplies, so turns and speed changes do not tilt the estimate); the magnetometer corrects yaw alone (its
horizontal part only, so a disturbed field cannot tilt the estimate either). Mahony, Hamel, Pflimlin, "Nonlinear
complementary filters on the special orthogonal group", IEEE TAC 53(5), 2008.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fcc.estimation.kernels import attitude_step

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True, slots=True)
class AttitudeGains:
    accel_kp_rad_s: float = 1.0  # roll/pitch correction gain: a time constant of ~1 s
    mag_kp_rad_s: float = 0.8  # yaw correction gain
    bias_ki_rad_s2: float = 0.1  # gyro-bias integral gain: the bias settles in ~10 s
    max_bias_rad_s: float = 0.1
    # Specific force far from 1 g (hard manoeuvre or a knock) says little about gravity: weight it down.
    accel_trust_band_m_s2: float = 3.0
    # At this much of the vehicle's own acceleration the accelerometer no longer corrects roll and pitch at all.
    manoeuvre_band_m_s2: float = 3.0
    # For this long after initialisation (on the ground, before arming) the gains are raised, so the gyro biases
    # are learnt in seconds, not tens of seconds (as PX4's attitude estimators do at start).
    boost_s: float = 3.0
    boost_factor: float = 5.0


def quat_rotate(q: Quat, v: Vec3) -> Vec3:
    """Body vector v expressed in NED."""
    w, x, y, z = q
    vx, vy, vz = v
    # Float literals: int-float arithmetic is not specialised by the interpreter (this runs several times a sample)
    return (
        (1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y - w * z) * vy + 2.0 * (x * z + w * y) * vz,
        2.0 * (x * y + w * z) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy + 2.0 * (y * z - w * x) * vz,
        2.0 * (x * z - w * y) * vx + 2.0 * (y * z + w * x) * vy + (1.0 - 2.0 * (x * x + y * y)) * vz,
    )


def quat_rotate_inverse(q: Quat, v: Vec3) -> Vec3:
    """NED vector v expressed in body axes: ``quat_rotate`` by the conjugate (the transposed matrix), written out."""
    w, x, y, z = q
    vx, vy, vz = v
    return (
        (1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y + w * z) * vy + 2.0 * (x * z - w * y) * vz,
        2.0 * (x * y - w * z) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy + 2.0 * (y * z + w * x) * vz,
        2.0 * (x * z + w * y) * vx + 2.0 * (y * z - w * x) * vy + (1.0 - 2.0 * (x * x + y * y)) * vz,
    )


def quat_multiply(a: Quat, b: Quat) -> Quat:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)  # fmt: skip


def quat_from_accel_mag(accel_frd: Vec3, mag_frd: Vec3, declination_rad: float = 0.0) -> Quat:
    """The attitude at rest: roll and pitch from gravity, yaw from the field's horizontal part."""
    ax, ay, az = accel_frd
    roll = math.atan2(-ay, -az)
    pitch = math.atan2(ax, math.hypot(ay, az))
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    mx, my, mz = mag_frd
    # de-rotate the field by roll and pitch into the local level frame
    mxh = mx * cp + my * sr * sp + mz * cr * sp
    myh = my * cr - mz * sr
    yaw = math.atan2(-myh, mxh) + declination_rad
    hr, hp, hy = 0.5 * roll, 0.5 * pitch, 0.5 * yaw
    c1, s1, c2, s2, c3, s3 = math.cos(hr), math.sin(hr), math.cos(hp), math.sin(hp), math.cos(hy), math.sin(hy)
    return (c1 * c2 * c3 + s1 * s2 * s3, s1 * c2 * c3 - c1 * s2 * s3, c1 * s2 * c3 + s1 * c2 * s3,
            c1 * c2 * s3 - s1 * s2 * c3)  # fmt: skip


class AttitudeFilter:
    """State: the quaternion and the gyro bias. ``update`` advances both by one IMU sample."""

    def __init__(self, gains: AttitudeGains | None = None, declination_rad: float = 0.0) -> None:
        self.gains = gains or AttitudeGains()
        self.declination_rad = declination_rad
        self.q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.gyro_bias_rad_s: Vec3 = (0.0, 0.0, 0.0)
        self.initialized = False
        self.last_rates_rad_s: Vec3 = (0.0, 0.0, 0.0)
        self._boost_left_s = 0.0
        self._kernel_gains_of: AttitudeGains | None = None
        self._kernel_gains = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def initialize(self, accel_frd: Vec3, mag_frd: Vec3) -> None:
        self.q = quat_from_accel_mag(accel_frd, mag_frd, self.declination_rad)
        self.gyro_bias_rad_s = (0.0, 0.0, 0.0)
        self.initialized = True
        self._boost_left_s = self.gains.boost_s

    def align_tilt(self, accel_frd: Vec3, specific_force_ned: Vec3) -> None:
        """Reset roll and pitch so the attitude maps the measured specific force onto ``specific_force_ned`` (the
        one GPS acceleration predicts): the smallest rotation that does it, so heading is kept (the magnetometer
        corrects what remains)."""
        mx, my, mz = accel_frd
        px, py, pz = quat_rotate_inverse(self.q, specific_force_ned)
        m_n = math.sqrt(mx * mx + my * my + mz * mz)
        p_n = math.sqrt(px * px + py * py + pz * pz)
        if m_n < 1e-3 or p_n < 1e-3:
            return
        mx, my, mz, px, py, pz = mx / m_n, my / m_n, mz / m_n, px / p_n, py / p_n, pz / p_n
        # r rotates the measured direction onto the predicted one (body axes): q r then maps measured to NED.
        ax, ay, az = my * pz - mz * py, mz * px - mx * pz, mx * py - my * px
        s = math.sqrt(ax * ax + ay * ay + az * az)
        c = mx * px + my * py + mz * pz
        if s < 1e-9:
            return
        half = 0.5 * math.atan2(s, c)
        k = math.sin(half) / s
        w1, x1, y1, z1 = quat_multiply(self.q, (math.cos(half), ax * k, ay * k, az * k))
        n = 1.0 / math.sqrt(w1 * w1 + x1 * x1 + y1 * y1 + z1 * z1)
        self.q = (w1 * n, x1 * n, y1 * n, z1 * n) if w1 >= 0.0 else (-w1 * n, -x1 * n, -y1 * n, -z1 * n)

    def update(
        self,
        gyro_frd: Vec3,
        accel_frd: Vec3,
        mag_frd: Vec3 | None,
        dt_s: float,
        accel_ned_m_s2: Vec3 = (0.0, 0.0, 0.0),
        manoeuvre_m_s2: float = 0.0,
        accel_weight: float = 1.0,
    ) -> Quat:
        """One step.

        ``accel_ned_m_s2`` is the vehicle's own acceleration, known independently of this filter (from GPS);
        ``manoeuvre_m_s2`` how hard it is manoeuvring now (the larger of that and the inertial navigation's own
        acceleration), which scales the accelerometer's say down; ``accel_weight`` scales it further (without GPS
        there is no independent acceleration: a rotorcraft's accelerometer then reads "level" at any tilt).
        """
        self.q, self.gyro_bias_rad_s, self.last_rates_rad_s = attitude_step(
            self.q, self.gyro_bias_rad_s, gyro_frd, accel_frd, mag_frd if mag_frd is not None else (0.0, 0.0, 0.0),
            mag_frd is not None, dt_s, accel_ned_m_s2, manoeuvre_m_s2, accel_weight, self.take_boost(dt_s),
            self.kernel_gains, float(self.declination_rad), (0.0, 0.0, 0.0), False,
        )  # fmt: skip
        return self.q

    def take_boost(self, dt_s: float) -> float:
        """The gain factor of a step of ``dt_s``: ``gains.boost_factor`` while the start-up boost lasts, else 1."""
        if self._boost_left_s > 0.0:
            self._boost_left_s -= dt_s
            return float(self.gains.boost_factor)
        return 1.0

    @property
    def kernel_gains(self) -> tuple[float, float, float, float, float, float]:
        """The gains as ``kernels.attitude_step`` takes them (kept with ``gains``, which a GCS may retune)."""
        g = self.gains
        if self._kernel_gains_of is not g:
            self._kernel_gains_of = g
            self._kernel_gains = (float(g.accel_kp_rad_s), float(g.mag_kp_rad_s), float(g.bias_ki_rad_s2),
                                  float(g.max_bias_rad_s), float(g.accel_trust_band_m_s2),
                                  float(g.manoeuvre_band_m_s2))  # fmt: skip
        return self._kernel_gains
