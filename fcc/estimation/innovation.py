"""Innovation checks: each GPS and barometer measurement against the estimator's prediction, and what to do when
they keep failing (docs/fcc.md, "Divergence detection").

The test is EKF2's: a measurement's test ratio is innovation^2 / (gate^2 * innovation variance), where the
innovation variance is the measurement's variance plus the state's; above 1 the check fails and the measurement
is not fused (EKF2_GPS_P_GATE, EKF2_GPS_V_GATE and EKF2_BARO_GATE are all 5 sigma). A complementary filter has no
covariance, so the state's variance is a stated steady-state figure that grows with the time since that state
was last corrected (as a Kalman filter's prediction does): a late sample after a starved burst gets a wider gate,
not a rejection. The tilt check has no EKF2 counterpart: it compares the measured specific force with the one the
attitude predicts from GPS acceleration, the error a Mahony filter corrects only slowly while manoeuvring.

When a check fails without a break for ``reset_after_s`` the state is reset to the measurement (EKF2 resets to GPS
after its own timeout, ``EKF2_NOAID_TOUT``; ours is shorter because a small helicopter at 10 m has less margin). A
reset followed by ``recovered_after_s`` of passing checks is a recovery. ``untrusted_resets`` resets within
``untrusted_window_s`` mean the estimate cannot be trusted (the commander's failsafe: HOLD, then LAND); it is
trusted again after ``trusted_after_s`` of passing checks.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import Enum


@dataclass(frozen=True, slots=True)
class InnovationGates:
    gate_sigma: float = 5.0  # EKF2_GPS_P_GATE = EKF2_GPS_V_GATE = EKF2_BARO_GATE = 5
    # Measurement sigmas: EKF2's defaults where they fit (EKF2_GPS_P_NOISE 0.5 m, the fix's eph if larger;
    # EKF2_GPS_V_NOISE 0.3 m/s). The baro's is ours: EKF2_BARO_NOISE (3.5 m) allows for ground effect and
    # dynamic pressure on a real airframe, and a 17.5 m gate would not see a helicopter at 10 m believing it is
    # on the ground; 0.5 m is six times the plant's barometer noise (1 Pa, 8 cm).
    gps_pos_noise_m: float = 0.5
    gps_vel_noise_m_s: float = 0.3
    baro_noise_m: float = 0.5
    # The filter's steady-state sigmas (the RMS innovations of a normal flight are within them: docs/fcc.md) and
    # how fast they grow while the state goes uncorrected (the prediction's own drift).
    pos_state_sigma_m: float = 0.5
    vel_state_sigma_m_s: float = 0.3
    height_state_sigma_m: float = 0.3
    pos_growth_m_s: float = 2.0
    vel_growth_m_s2: float = 2.0
    height_growth_m_s: float = 1.0
    # Tilt: the GPS acceleration is low-passed (0.3 s) and late (0.1 s), so in a hard manoeuvre the predicted
    # specific force is off by several degrees; 5 sigma of a normal flight's tilt innovation, rounded up.
    tilt_gate_deg: float = 25.0
    reset_after_s: float = 1.0
    recovered_after_s: float = 2.0
    untrusted_resets: int = 3
    untrusted_window_s: float = 30.0
    trusted_after_s: float = 10.0


def innovation_test_ratio(innovation: float, variance: float, gate_sigma: float) -> float:
    """EKF2's normalized innovation test ratio: above 1 fails the gate."""
    return innovation * innovation / (gate_sigma * gate_sigma * variance)


def grown_variance(sigma: float, growth_per_s: float, since_s: float) -> float:
    return sigma * sigma + (growth_per_s * since_s) ** 2


class Trust(Enum):
    """The estimator's verdict on its own estimate (for the commander's failsafe)."""

    TRUSTED = "trusted"
    UNTRUSTED = "untrusted"


class FailTimer:
    """How long one check has failed without a break; ``due`` when that reaches the reset time."""

    def __init__(self) -> None:
        self.since_usec: int | None = None

    def update(self, failed: bool, now_usec: int, after_s: float) -> bool:
        if not failed:
            self.since_usec = None
            return False
        if self.since_usec is None:
            self.since_usec = now_usec
        return (now_usec - self.since_usec) * 1e-6 >= after_s

    def clear(self) -> None:
        self.since_usec = None


@dataclass
class DivergenceCounters:
    gps_pos_failed: int = 0  # measurements that failed their gate (not fused)
    gps_vel_failed: int = 0
    baro_failed: int = 0
    tilt_failed: int = 0
    resets: int = 0  # divergences detected: a check failed for reset_after_s and the state was reset
    recovered: int = 0  # resets followed by recovered_after_s of passing checks
    untrusted: int = 0  # times the estimate was declared untrustworthy
    worst_gps_ratio: float = 0.0
    worst_baro_ratio: float = 0.0


class DivergenceMonitor:
    """Resets, recoveries and the trust verdict, from the checks' pass/fail results over time."""

    def __init__(self, gates: InnovationGates) -> None:
        self.gates = gates
        self.counters = DivergenceCounters()
        self.trust = Trust.TRUSTED
        self._resets_usec: deque[int] = deque()
        self._last_fail_usec: int | None = None
        self._awaiting_recovery = False
        self.last_reset_why = ""

    def failed(self, now_usec: int) -> None:
        self._last_fail_usec = now_usec

    def reset_done(self, now_usec: int, why: str) -> None:
        g = self.gates
        self.counters.resets += 1
        self.last_reset_why = why
        self._awaiting_recovery = True
        self._resets_usec.append(now_usec)
        while self._resets_usec and (now_usec - self._resets_usec[0]) * 1e-6 > g.untrusted_window_s:
            self._resets_usec.popleft()
        if len(self._resets_usec) >= g.untrusted_resets and self.trust == Trust.TRUSTED:
            self.trust = Trust.UNTRUSTED
            self.counters.untrusted += 1

    def tick(self, now_usec: int) -> None:
        """Once per sample: recoveries and the return of trust, after enough time of passing checks."""
        g = self.gates
        last_fail = self._last_fail_usec
        last_reset = self._resets_usec[-1] if self._resets_usec else None
        clean_since = max(0, last_fail or 0, last_reset or 0)  # no generator: this runs every sample
        clean_s = (now_usec - clean_since) * 1e-6
        if self._awaiting_recovery and clean_s >= g.recovered_after_s:
            self._awaiting_recovery = False
            self.counters.recovered += 1
        if self.trust == Trust.UNTRUSTED and clean_s >= g.trusted_after_s:
            self.trust = Trust.TRUSTED
            self._resets_usec.clear()


def angle_between_rad(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    na = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    nb = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
    if na < 1e-6 or nb < 1e-6:
        return 0.0
    c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (na * nb)
    return math.acos(max(-1.0, min(1.0, c)))
