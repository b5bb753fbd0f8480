"""Position and velocity from the accelerometer, GPS and barometer: a third-order complementary filter per axis.

The accelerometer, rotated to NED with gravity added back, is integrated to velocity and position every IMU
sample; GPS position (10 Hz) and the barometer (every sample, vertical only) correct position, velocity and an
accelerometer bias through the gains of a third-order complementary filter with time constant tau (k1 = 3/tau,
k2 = 3/tau^2, k3 = 1/tau^3; ArduPilot's AP_InertialNav). GPS fixes describe the vehicle ``gps_delay_s`` ago, so
they are compared with the position the filter had then (kept in a short history), as PX4's EKF2 does with its
delayed horizon, and the correction is applied to the present.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

Vec3 = tuple[float, float, float]

GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True, slots=True)
class InertialNavGains:
    horizontal_tau_s: float = 1.5  # GPS fusion time constant
    vertical_tau_s: float = 1.0  # baro fusion time constant
    gps_velocity_gain: float = 0.5  # fraction of the GPS velocity error fused per fix (1/s at 10 Hz -> 5 /s)
    gps_delay_s: float = 0.1  # the receiver's latency: PX4 EKF2_GPS_DELAY
    max_accel_bias_m_s2: float = 1.0


@dataclass(frozen=True, slots=True)
class GpsInnovation:
    """A fix minus the estimate of the instant it describes: horizontal position and velocity."""

    north_m: float
    east_m: float
    vn_m_s: float
    ve_m_s: float


def _gains(tau_s: float) -> tuple[float, float, float]:
    return 3.0 / tau_s, 3.0 / (tau_s * tau_s), 1.0 / (tau_s * tau_s * tau_s)


class InertialNav:
    """State: NED position and velocity, an accelerometer bias in NED; a history of positions for delayed fixes."""

    HISTORY_S = 0.5

    def __init__(self, gains: InertialNavGains | None = None) -> None:
        self.gains = gains or InertialNavGains()
        self.position_ned_m = [0.0, 0.0, 0.0]
        self.velocity_ned_m_s = [0.0, 0.0, 0.0]
        self.accel_bias_ned_m_s2 = [0.0, 0.0, 0.0]
        self.accel_ned_m_s2: Vec3 = (0.0, 0.0, 0.0)  # the last bias-corrected acceleration (for the attitude filter)
        self._history: deque[tuple[int, Vec3, Vec3]] = deque()  # (time_usec, position, velocity)
        self._h_gains = _gains(self.gains.horizontal_tau_s)
        self._v_gains = _gains(self.gains.vertical_tau_s)
        self.horizontal_initialized = False
        self.vertical_initialized = False
        self.last_gps_innovation_m = 0.0

    def set_gains(self, gains: InertialNavGains) -> None:
        self.gains = gains
        self._h_gains = _gains(gains.horizontal_tau_s)
        self._v_gains = _gains(gains.vertical_tau_s)

    def reset_horizontal(self, north_m: float, east_m: float, vn: float, ve: float) -> None:
        self.position_ned_m[0:2] = [north_m, east_m]
        self.velocity_ned_m_s[0:2] = [vn, ve]
        self.accel_bias_ned_m_s2[0:2] = [0.0, 0.0]
        self._history.clear()
        self.horizontal_initialized = True

    def reset_vertical(self, down_m: float, vd: float = 0.0) -> None:
        self.position_ned_m[2] = down_m
        self.velocity_ned_m_s[2] = vd
        self.accel_bias_ned_m_s2[2] = 0.0
        self._history.clear()
        self.vertical_initialized = True

    def predict(self, time_usec: int, specific_force_ned_m_s2: Vec3, dt_s: float) -> None:
        """Integrate one IMU sample (specific force already rotated to NED)."""
        p, v, b = self.position_ned_m, self.velocity_ned_m_s, self.accel_bias_ned_m_s2
        a = (
            specific_force_ned_m_s2[0] + b[0],
            specific_force_ned_m_s2[1] + b[1],
            specific_force_ned_m_s2[2] + GRAVITY_M_S2 + b[2],
        )
        self.accel_ned_m_s2 = a
        for i in range(3):
            p[i] += (v[i] + 0.5 * a[i] * dt_s) * dt_s
            v[i] += a[i] * dt_s
        self.record(time_usec, (p[0], p[1], p[2]), (v[0], v[1], v[2]))

    def record(self, time_usec: int, position: Vec3, velocity: Vec3) -> None:
        """The state just predicted into the history of delayed fixes (``predict``; the estimator's compiled step
        integrates and then calls this)."""
        hist = self._history
        hist.append((time_usec, position, velocity))
        horizon = time_usec - int(self.HISTORY_S * 1e6)
        while hist and hist[0][0] < horizon:
            hist.popleft()

    def _state_at(self, time_usec: int) -> tuple[Vec3, Vec3]:
        for t, pos, vel in reversed(self._history):
            if t <= time_usec:
                return pos, vel
        if self._history:
            _, pos, vel = self._history[0]
            return pos, vel
        p, v = self.position_ned_m, self.velocity_ned_m_s
        return (p[0], p[1], p[2]), (v[0], v[1], v[2])

    def gps_innovation(self, time_usec: int, north_m: float, east_m: float, vn: float, ve: float) -> GpsInnovation:
        """The fix taken at ``time_usec`` against the estimate of then (the receiver's delay subtracted)."""
        then_p, then_v = self._state_at(time_usec - int(self.gains.gps_delay_s * 1e6))
        return GpsInnovation(north_m - then_p[0], east_m - then_p[1], vn - then_v[0], ve - then_v[1])

    def correct_gps(self, innovation: GpsInnovation, dt_s: float) -> None:
        """Fuse a horizontal GPS fix, given as its innovation (``gps_innovation``)."""
        g = self.gains
        k1, k2, k3 = self._h_gains
        p, v, b = self.position_ned_m, self.velocity_ned_m_s, self.accel_bias_ned_m_s2
        lim = g.max_accel_bias_m_s2
        err_n, err_e = innovation.north_m, innovation.east_m
        self.last_gps_innovation_m = (err_n * err_n + err_e * err_e) ** 0.5
        for i, err, verr in ((0, err_n, innovation.vn_m_s), (1, err_e, innovation.ve_m_s)):
            p[i] += k1 * err * dt_s
            v[i] += k2 * err * dt_s + g.gps_velocity_gain * verr
            b[i] = min(max(b[i] + k3 * err * dt_s, -lim), lim)
        self._shift_history(k1 * err_n * dt_s, k1 * err_e * dt_s)

    def correct_height(self, down_m: float, dt_s: float) -> None:
        """Fuse a height measurement (the barometer's, as NED down) taken now."""
        k1, k2, k3 = self._v_gains
        p, v, b = self.position_ned_m, self.velocity_ned_m_s, self.accel_bias_ned_m_s2
        err = down_m - p[2]
        p[2] += k1 * err * dt_s
        v[2] += k2 * err * dt_s
        lim = self.gains.max_accel_bias_m_s2
        b[2] = min(max(b[2] + k3 * err * dt_s, -lim), lim)

    def _shift_history(self, dn: float, de: float) -> None:
        # The correction applies to the past positions too, or the next fix would be compared with stale ones.
        self._history = deque([(t, (pos[0] + dn, pos[1] + de, pos[2]), vel) for t, pos, vel in self._history])
