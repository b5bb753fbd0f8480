"""The vehicle's onboard sensors: IMU, barometer, magnetometer and GPS, from the plant's truth (docs/plant-world.md).

Each sensor's parameters are a frozen dataclass; every field carries its unit in its name and a source tag:
  [ADIS]  ETH Zurich rotors_simulator / PX4 sitl_gazebo IMU plugin defaults, "for the ADIS16448" (its datasheet
          noise figures times a safety factor of 2): noise densities, bias random walks, correlation times and
          turn-on bias sigmas.
  [MPU]   InvenSense MPU-6000 datasheet: resolution at +-8 g (4096 LSB/g) and +-250 deg/s (131 LSB/(deg/s)).
  [ISA]   International Standard Atmosphere, troposphere (ICAO Doc 7488): p = p0 (1 - 2.25577e-5 h)^5.25588,
          T = 15 degC - 6.5 K/km.
  [PX4]   PX4-Autopilot simulation modules (SensorBaroSim: 1 Pa RMS pressure noise; EKF2_GPS_DELAY default 110 ms).
  [WMM]   Earth's field near Zurich (47.4 N, 8.5 E): about 48 uT, inclination about 63 deg; see the note on
          MagParams about the declination.
  [P]     a choice of this project, physically plausible, documented in docs/plant-world.md.

Randomness comes only from the `numpy.random.Generator` handed to `SensorSuite`; normal deviates are drawn in blocks
(one generator call per few hundred IMU samples); `imu_sample`'s arithmetic is one numba kernel
(plant/sensors_kernel.py), which takes those deviates as they come and gives the floats the pure Python gave.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from hil_bridge.contract import FIELDS_ALL, GpsFix, SensorSample
from hil_bridge.geo import LocalFrame
from plant.dynamics.heli import rotate_ned_to_body
from plant.dynamics.state import CALM, RotorcraftState, Vec3

STANDARD_GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True, slots=True)
class ImuParams:
    """Accelerometer and gyroscope: white noise, bias (turn-on constant + Gauss-Markov drift), quantization, range.

    The white-noise densities give the per-sample sigma at the actual sample interval dt: sigma = density / sqrt(dt)
    (at 250 Hz: accel 0.063 m/s^2, gyro 0.0054 rad/s). The drift is a first-order Gauss-Markov process whose driving
    noise is the random-walk density and whose time constant is the correlation time.
    """

    nominal_rate_hz: float = 250.0  # [P] docs/hil-link.md; used for the first sample's dt
    accel_noise_density_m_s2_rthz: float = 0.004  # [ADIS] 2 x 2.0e-3
    accel_bias_random_walk_m_s3_rthz: float = 0.006  # [ADIS] 2 x 3.0e-3
    accel_bias_correlation_time_s: float = 300.0  # [ADIS]
    # [P] what is left after the FCC's accelerometer calibration (PX4 and ArduPilot calibrate offsets on the
    # ground); the uncalibrated ADIS turn-on bias is 20 mg (0.196 m/s^2), which a complementary filter reads as tilt.
    accel_bias_initial_sigma_m_s2: float = 0.03
    accel_quantization_m_s2: float = STANDARD_GRAVITY_M_S2 / 4096.0  # [MPU] +-8 g: 0.00239 m/s^2 per LSB
    accel_range_m_s2: float = 8.0 * STANDARD_GRAVITY_M_S2  # [MPU] +-8 g full scale
    gyro_noise_density_rad_s_rthz: float = 2.0 * 35.0 / 3600.0 / 180.0 * math.pi  # [ADIS] 3.39e-4
    gyro_bias_random_walk_rad_s2_rthz: float = 2.0 * 4.0 / 3600.0 / 180.0 * math.pi  # [ADIS] 3.88e-5
    gyro_bias_correlation_time_s: float = 1000.0  # [ADIS]
    gyro_bias_initial_sigma_rad_s: float = 0.5 / 180.0 * math.pi  # [ADIS] turn-on bias, 0.5 deg/s
    gyro_quantization_rad_s: float = math.radians(1.0 / 131.0)  # [MPU] +-250 deg/s: 1.33e-4 rad/s per LSB
    gyro_range_rad_s: float = math.radians(250.0)  # [MPU] +-250 deg/s full scale


@dataclass(frozen=True, slots=True)
class BaroParams:
    """Static pressure from the ISA troposphere at the vehicle's altitude MSL, plus white noise."""

    sea_level_pressure_pa: float = 101_325.0  # [ISA]
    isa_coefficient_per_m: float = 2.25577e-5  # [ISA] L / T0 = 0.0065 / 288.15
    isa_exponent: float = 5.25588  # [ISA] g M / (R L)
    sea_level_temperature_degc: float = 15.0  # [ISA]
    lapse_rate_k_per_m: float = 0.0065  # [ISA]
    pressure_noise_sigma_pa: float = 1.0  # [PX4] SensorBaroSim "1 Pa RMS noise" (about 8 cm of altitude)
    temperature_noise_sigma_degc: float = 0.01  # [P]


@dataclass(frozen=True, slots=True)
class MagParams:
    """A constant local field in NED, rotated into the body frame, plus white noise.

    The default is the field near Zurich, about (0.216, 0.017, 0.424) gauss: 0.476 gauss total, inclination 63 deg
    (as world magnetic model maps give for 47.4 N 8.5 E). Its declination, atan(0.017 / 0.216) = 4.5 deg, is about
    1.5 deg east of WMM2020's value there (about 3 deg): close enough for a simulation, not a survey value.
    """

    field_ned_gauss: Vec3 = (0.216, 0.017, 0.424)  # [WMM] approximate, see above
    noise_sigma_gauss: float = 0.002  # [P] about 2 LSB of an HMC5883L at +-1.3 Ga (1090 LSB/gauss, datasheet)


@dataclass(frozen=True, slots=True)
class GpsParams:
    """A 3D fix at a fixed rate, computed from the truth `latency_s` earlier.

    Position error = a first-order Gauss-Markov process per axis (stationary sigma, correlation time: a slowly
    wandering error, as a receiver's is) + a small white jitter; velocity error is white.
    """

    rate_hz: float = 10.0  # [P] docs/hil-link.md
    latency_s: float = 0.1  # [PX4] of the order of EKF2_GPS_DELAY's default 110 ms
    horizontal_sigma_m: float = 0.4  # [P] stationary sigma per horizontal axis (a single-band receiver, open sky)
    vertical_sigma_m: float = 0.8  # [P] stationary sigma of the down axis
    correlation_time_s: float = 30.0  # [P] of the Gauss-Markov position error
    position_white_sigma_m: float = 0.02  # [P] per-fix jitter on each axis
    horizontal_velocity_sigma_m_s: float = 0.05  # [P] per axis
    vertical_velocity_sigma_m_s: float = 0.08  # [P]
    satellites_visible: int = 12  # [P]
    # Reported accuracies (HIL_GPS eph/epv): the model's own sigmas.
    reported_eph_m: float = 0.4  # [P] = horizontal_sigma_m
    reported_epv_m: float = 0.8  # [P] = vertical_sigma_m


@dataclass(frozen=True, slots=True)
class SensorParams:
    """All of one vehicle's sensors."""

    imu: ImuParams = field(default_factory=ImuParams)
    baro: BaroParams = field(default_factory=BaroParams)
    mag: MagParams = field(default_factory=MagParams)
    gps: GpsParams = field(default_factory=GpsParams)

    @classmethod
    def noiseless(cls) -> SensorParams:
        """Ideal sensors: no noise, no bias, no quantization, no GPS error (latency and rates kept)."""
        return cls(
            imu=ImuParams(
                accel_noise_density_m_s2_rthz=0.0,
                accel_bias_random_walk_m_s3_rthz=0.0,
                accel_bias_initial_sigma_m_s2=0.0,
                accel_quantization_m_s2=0.0,
                gyro_noise_density_rad_s_rthz=0.0,
                gyro_bias_random_walk_rad_s2_rthz=0.0,
                gyro_bias_initial_sigma_rad_s=0.0,
                gyro_quantization_rad_s=0.0,
            ),
            baro=BaroParams(pressure_noise_sigma_pa=0.0, temperature_noise_sigma_degc=0.0),
            mag=MagParams(noise_sigma_gauss=0.0),
            gps=GpsParams(
                horizontal_sigma_m=0.0,
                vertical_sigma_m=0.0,
                position_white_sigma_m=0.0,
                horizontal_velocity_sigma_m_s=0.0,
                vertical_velocity_sigma_m_s=0.0,
            ),
        )


# --- pure helpers ----------------------------------------------------------------------------------------------


def isa_pressure_pa(altitude_msl_m: float, params: BaroParams | None = None) -> float:
    """ISA static pressure at an altitude above mean sea level (troposphere, below 11 km)."""
    p = params or BaroParams()
    return p.sea_level_pressure_pa * (1.0 - p.isa_coefficient_per_m * altitude_msl_m) ** p.isa_exponent


def isa_altitude_m(pressure_pa: float, params: BaroParams | None = None) -> float:
    """The inverse of `isa_pressure_pa`: the pressure altitude MSL."""
    p = params or BaroParams()
    return (1.0 - (max(pressure_pa, 0.0) / p.sea_level_pressure_pa) ** (1.0 / p.isa_exponent)) / p.isa_coefficient_per_m


def ned_to_body(q: tuple[float, float, float, float], vec_ned: Vec3) -> Vec3:
    """Rotate an NED vector into body FRD axes by the inverse of the body -> NED quaternion q (scalar first)."""
    return rotate_ned_to_body(q, vec_ned)


def _gauss_markov_coefficients(sigma_rw: float, tau_s: float, dt_s: float) -> tuple[float, float]:
    """(phi, sigma_d) of x_k+1 = phi x_k + sigma_d n for a Gauss-Markov process driven by white noise of density
    sigma_rw with time constant tau_s (a pure random walk when tau_s is infinite or <= 0)."""
    if not math.isfinite(tau_s) or tau_s <= 0.0:
        return 1.0, sigma_rw * math.sqrt(dt_s)
    phi = math.exp(-dt_s / tau_s)
    return phi, sigma_rw * math.sqrt(0.5 * tau_s * (1.0 - phi * phi))


def _floats(values: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


# --- the suite -------------------------------------------------------------------------------------------------

_IMU_DRAWS = 16  # normals per IMU sample: accel 3, gyro 3, accel drift 3, gyro drift 3, mag 3, baro 1
_TEMP_DRAWS = 1
_BLOCK_SAMPLES = 256  # IMU samples per generator call


class SensorSuite:
    """One vehicle's IMU, barometer, magnetometer and GPS; holds their state (biases, GPS error, history).

    Call `imu_sample` and `gps_fix` every simulation step, in time order: `gps_fix` records the truth on every call
    and answers with a fix only when one is due (`GpsParams.rate_hz`), built from the truth `latency_s` earlier.
    The IMU and the GPS draw from two independent streams spawned from `rng`, so changing one's parameters does
    not change the other's noise.
    """

    def __init__(self, params: SensorParams, frame: LocalFrame, rng: np.random.Generator) -> None:
        self.params = params
        self.frame = frame
        try:
            imu_rng, gps_rng = rng.spawn(2)
        except (AttributeError, TypeError, ValueError):  # a generator without a SeedSequence: share it
            imu_rng = gps_rng = rng
        self._imu_rng = imu_rng
        self._gps_rng = gps_rng

        imu = params.imu
        a0, g0 = imu.accel_bias_initial_sigma_m_s2, imu.gyro_bias_initial_sigma_rad_s
        init = imu_rng.standard_normal(6).tolist()
        self._accel_turn_on = (a0 * init[0], a0 * init[1], a0 * init[2])
        self._gyro_turn_on = (g0 * init[3], g0 * init[4], g0 * init[5])
        # The sample's maths is a numba kernel (plant/sensors_kernel.py), imported here so that importing this module
        # for its parameter classes does not start numba.
        from plant import sensors_kernel as k

        self._imu = k.imu
        self._drift = np.zeros(6)  # Gauss-Markov drifts: accel xyz, gyro xyz (the kernel advances them in place)
        self._buf = np.empty(0)  # a block of normal deviates from the IMU stream, consumed from index _i
        self._i = 0
        self._last_imu_usec: int | None = None
        self._dt_usec = -1
        baro, mag = params.baro, params.mag
        c = self._c = np.zeros(k.N_CONSTANTS)
        c[k.AT0], c[k.AT1], c[k.AT2] = self._accel_turn_on
        c[k.GT0], c[k.GT1], c[k.GT2] = self._gyro_turn_on
        c[k.QA], c[k.LA] = imu.accel_quantization_m_s2, imu.accel_range_m_s2
        c[k.QG], c[k.LG] = imu.gyro_quantization_rad_s, imu.gyro_range_rad_s
        c[k.SM] = mag.noise_sigma_gauss
        c[k.FIELD_N], c[k.FIELD_E], c[k.FIELD_D] = mag.field_ned_gauss
        c[k.HOME_ALT] = frame.home.alt_msl_m
        c[k.P0], c[k.KH], c[k.EXP] = baro.sea_level_pressure_pa, baro.isa_coefficient_per_m, baro.isa_exponent
        c[k.INV_EXP] = 1.0 / baro.isa_exponent
        c[k.SIGMA_P] = baro.pressure_noise_sigma_pa
        c[k.T0], c[k.LAPSE] = baro.sea_level_temperature_degc, baro.lapse_rate_k_per_m
        c[k.SIGMA_T] = baro.temperature_noise_sigma_degc
        self._set_dt(max(1, round(1e6 / imu.nominal_rate_hz)))

        gps = params.gps
        self._gps_period_usec = max(1, round(1e6 / gps.rate_hz))
        self._gps_latency_usec = max(0, round(gps.latency_s * 1e6))
        self._next_fix_usec: int | None = None
        self._last_gps_usec: int | None = None
        self._history: deque[tuple[int, Vec3, Vec3]] = deque()
        e = gps_rng.standard_normal(3).tolist()  # the error process starts in its stationary distribution
        self._gps_err = [gps.horizontal_sigma_m * e[0], gps.horizontal_sigma_m * e[1], gps.vertical_sigma_m * e[2]]
        self._gps_phi = math.exp(-1.0 / (gps.rate_hz * gps.correlation_time_s)) if gps.correlation_time_s > 0 else 0.0

    # -- truth the tests and diagnostics may read --

    @property
    def accel_bias_frd_m_s2(self) -> Vec3:
        """The accelerometer's current total bias (turn-on + drift)."""
        t, d = self._accel_turn_on, self._drift.tolist()
        return (t[0] + d[0], t[1] + d[1], t[2] + d[2])

    @property
    def gyro_bias_frd_rad_s(self) -> Vec3:
        """The gyroscope's current total bias (turn-on + drift)."""
        t, d = self._gyro_turn_on, self._drift.tolist()
        return (t[0] + d[3], t[1] + d[4], t[2] + d[5])

    @property
    def gps_error_ned_m(self) -> Vec3:
        """The GPS position error process's current value (without the white jitter)."""
        e = self._gps_err
        return (e[0], e[1], e[2])

    # -- IMU, baro, mag --

    def _set_dt(self, dt_usec: int) -> None:
        imu = self.params.imu
        dt = dt_usec * 1e-6
        pa, sa = _gauss_markov_coefficients(imu.accel_bias_random_walk_m_s3_rthz, imu.accel_bias_correlation_time_s, dt)
        pg, sg = _gauss_markov_coefficients(imu.gyro_bias_random_walk_rad_s2_rthz, imu.gyro_bias_correlation_time_s, dt)
        inv_sqrt_dt = 1.0 / math.sqrt(dt)
        c = self._c
        c[0:6] = (
            imu.accel_noise_density_m_s2_rthz * inv_sqrt_dt,
            imu.gyro_noise_density_rad_s_rthz * inv_sqrt_dt,
            pa,
            sa,
            pg,
            sg,
        )  # plant/sensors_kernel.py's SA, SG, PA, DA, PG, DG
        self._dt_usec = dt_usec

    def imu_sample(
        self, time_usec: int, state: RotorcraftState, specific_force_frd_m_s2: Vec3, wind_ned_m_s: Vec3 = CALM
    ) -> SensorSample:
        """HIL_SENSOR at `time_usec`: accelerometer (the specific force), gyroscope, barometer, magnetometer and a
        pitot along the body x axis (diff_pressure = rho/2 u_air^2 for air coming from ahead, else 0)."""
        last = self._last_imu_usec
        if last is not None and time_usec > last:
            dt_usec = time_usec - last
            if dt_usec != self._dt_usec:
                self._set_dt(dt_usec)
        self._last_imu_usec = time_usec

        i = self._i
        if i + _IMU_DRAWS + _TEMP_DRAWS > len(self._buf):
            self._buf = self._imu_rng.standard_normal(_BLOCK_SAMPLES * (_IMU_DRAWS + _TEMP_DRAWS))
            i = 0
        self._i = i + _IMU_DRAWS + _TEMP_DRAWS

        args = (
            specific_force_frd_m_s2, state.body_rates_frd_rad_s, state.attitude_q, state.position_ned_m[2],
            state.velocity_ned_m_s, wind_ned_m_s,
        )  # fmt: skip
        try:
            accel, gyro, mag, pressure_hpa, diff_hpa, pressure_alt, temperature = self._imu(
                self._c, self._drift, self._buf, i, *args
            )
        except TypeError:  # not tuples of numbers (lists, arrays): the same values as float tuples
            sf, rates, q, down, vel, wind = args
            accel, gyro, mag, pressure_hpa, diff_hpa, pressure_alt, temperature = self._imu(
                self._c, self._drift, self._buf, i, _floats(sf), _floats(rates), _floats(q), float(down),
                _floats(vel), _floats(wind),
            )  # fmt: skip
        return SensorSample(
            time_usec=time_usec,
            accel_frd_m_s2=accel,
            gyro_frd_rad_s=gyro,
            mag_frd_gauss=mag,
            abs_pressure_hpa=pressure_hpa,
            diff_pressure_hpa=diff_hpa,
            pressure_alt_m=pressure_alt,
            temperature_degc=temperature,
            fields_updated=FIELDS_ALL,
        )

    # -- GPS --

    def gps_fix(self, time_usec: int, state: RotorcraftState) -> GpsFix | None:
        """Record the truth at `time_usec`; a fix when one is due (None between fixes).

        The fix is stamped `time_usec` (when it is delivered) and describes the truth `latency_s` earlier, linearly
        interpolated in the recorded history (the oldest record when the history does not reach back that far).
        """
        last = self._last_gps_usec
        if last is None or time_usec > last:
            self._history.append((time_usec, state.position_ned_m, state.velocity_ned_m_s))
            self._last_gps_usec = time_usec
        if self._next_fix_usec is None:
            self._next_fix_usec = time_usec
        if time_usec < self._next_fix_usec:
            return None
        self._next_fix_usec += self._gps_period_usec
        if self._next_fix_usec <= time_usec:  # time jumped ahead: resume the schedule from now
            self._next_fix_usec = time_usec + self._gps_period_usec

        pos, vel = self._delayed(time_usec - self._gps_latency_usec)
        gps = self.params.gps
        n = self._gps_rng.standard_normal(9).tolist()
        phi = self._gps_phi
        k = math.sqrt(max(0.0, 1.0 - phi * phi))
        err = self._gps_err
        err[0] = phi * err[0] + gps.horizontal_sigma_m * k * n[0]
        err[1] = phi * err[1] + gps.horizontal_sigma_m * k * n[1]
        err[2] = phi * err[2] + gps.vertical_sigma_m * k * n[2]
        w = gps.position_white_sigma_m
        north = pos[0] + err[0] + w * n[3]
        east = pos[1] + err[1] + w * n[4]
        down = pos[2] + err[2] + w * n[5]
        sh, sv = gps.horizontal_velocity_sigma_m_s, gps.vertical_velocity_sigma_m_s
        velocity = (vel[0] + sh * n[6], vel[1] + sh * n[7], vel[2] + sv * n[8])
        geo = self.frame.to_geodetic(north, east, down)
        return GpsFix(
            time_usec=time_usec,
            lat_deg=geo.lat_deg,
            lon_deg=geo.lon_deg,
            alt_msl_m=geo.alt_msl_m,
            velocity_ned_m_s=velocity,
            eph_m=gps.reported_eph_m,
            epv_m=gps.reported_epv_m,
            fix_type=3,
            satellites_visible=gps.satellites_visible,
        )

    def _delayed(self, target_usec: int) -> tuple[Vec3, Vec3]:
        h = self._history
        while len(h) >= 2 and h[1][0] <= target_usec:
            h.popleft()
        t0, p0, v0 = h[0]
        if target_usec <= t0 or len(h) < 2:
            return p0, v0
        t1, p1, v1 = h[1]
        a = (target_usec - t0) / (t1 - t0)
        b = 1.0 - a
        return (
            (b * p0[0] + a * p1[0], b * p0[1] + a * p1[1], b * p0[2] + a * p1[2]),
            (b * v0[0] + a * v1[0], b * v0[1] + a * v1[1], b * v0[2] + a * v1[2]),
        )


__all__ = [
    "STANDARD_GRAVITY_M_S2",
    "BaroParams",
    "GpsParams",
    "ImuParams",
    "MagParams",
    "SensorParams",
    "SensorSuite",
    "isa_altitude_m",
    "isa_pressure_pa",
    "ned_to_body",
]
