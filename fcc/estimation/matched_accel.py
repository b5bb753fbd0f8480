"""The accelerometer's acceleration put beside the GPS's over the same interval, through the same filter.

The attitude filter learns roll and pitch by comparing the measured specific force with the one the vehicle's
acceleration predicts, and that acceleration comes from GPS: velocity differences between fixes that describe the
vehicle a receiver's delay ago, low-passed. Compared with the accelerometer of now, it is late by the delay plus
the filter's lag, and in a turn the difference is that lag, not a tilt error: the filter had to stop listening to
the accelerometer while manoeuvring, the tilt then drifted, and through the magnetic dip (63 deg) a few degrees of
tilt became 5-10 deg of heading (docs/fcc.md, "Attitude in turns").

ArduPilot's DCM compares like with like instead: the accelerometer rotated into NED by the attitude estimate and
averaged over the very interval of the GPS velocity difference. ``MatchedAcceleration`` does that: it integrates the
accelerometer's NED acceleration (the specific force rotated, plus gravity), takes its mean over each fix
interval shifted by the delay, and low-passes it as the GPS acceleration is. Their difference, ``lag_ned_m_s2``,
is what the attitude gets wrong, with no lag between the two sides: near zero in a well-estimated turn, however
hard.
"""

from __future__ import annotations

from collections import deque

Vec3 = tuple[float, float, float]
HORIZON_S = 1.0  # how far back the integral is kept: the delay (0.1 s) and a fix interval (0.1-0.5 s) fit


class MatchedAcceleration:
    """The running integral of the accelerometer's NED acceleration, and its low-passed mean over fix intervals."""

    def __init__(self, horizon_s: float = HORIZON_S) -> None:
        self._horizon_usec = int(horizon_s * 1e6)
        self._history: deque[tuple[int, Vec3]] = deque()  # (time, integral since the start) per IMU sample
        self._integral: Vec3 = (0.0, 0.0, 0.0)
        self.filtered_ned_m_s2: Vec3 = (0.0, 0.0, 0.0)  # the mean over fix intervals, low-passed
        self.matched = False  # the last fix interval was covered by the history

    def clear(self) -> None:
        self._history.clear()
        self._integral = (0.0, 0.0, 0.0)
        self.filtered_ned_m_s2 = (0.0, 0.0, 0.0)
        self.matched = False

    def add(self, time_usec: int, accel_ned_m_s2: Vec3, dt_s: float) -> None:
        """One IMU sample: the acceleration it measured (NED, gravity removed) over the ``dt_s`` before it."""
        n, e, d = self._integral
        h = self._history
        if not h:  # the history begins where this sample's interval does
            h.append((time_usec - round(dt_s * 1e6), self._integral))
        self._integral = (n + accel_ned_m_s2[0] * dt_s, e + accel_ned_m_s2[1] * dt_s, d + accel_ned_m_s2[2] * dt_s)
        h.append((time_usec, self._integral))
        while len(h) > 2 and h[1][0] < time_usec - self._horizon_usec:
            h.popleft()

    def _integral_at(self, time_usec: int) -> Vec3 | None:
        """The integral at ``time_usec``, linear between samples; None outside the history."""
        h = self._history
        if not h or time_usec < h[0][0] or time_usec > h[-1][0]:
            return None
        for k in range(len(h) - 1, -1, -1):  # the instants asked for are recent: search from the end
            t0, s0 = h[k]
            if t0 <= time_usec:
                if t0 == time_usec:  # always so for the last sample: later instants were refused above
                    return s0
                t1, s1 = h[k + 1]
                f = (time_usec - t0) / (t1 - t0)
                return (s0[0] + f * (s1[0] - s0[0]), s0[1] + f * (s1[1] - s0[1]), s0[2] + f * (s1[2] - s0[2]))
        return None

    def on_fix_interval(self, start_usec: int, end_usec: int, alpha: float, gps_filtered_ned_m_s2: Vec3) -> bool:
        """The GPS velocity difference spanned ``start_usec``..``end_usec`` (the fixes' times less the delay):
        the accelerometer's mean over it, into the low-pass with the GPS acceleration's ``alpha``. When the
        history does not cover the interval (after a reset or a gap) the low-pass takes the GPS side's value, so
        the two start again level, and this interval is not matched (False)."""
        a, b = self._integral_at(start_usec), self._integral_at(end_usec)
        if a is None or b is None or end_usec <= start_usec:
            self.filtered_ned_m_s2 = gps_filtered_ned_m_s2
            self.matched = False
            return False
        dt = (end_usec - start_usec) * 1e-6
        self.filtered_ned_m_s2 = tuple(  # type: ignore[assignment]
            f + alpha * ((s1 - s0) / dt - f) for f, s0, s1 in zip(self.filtered_ned_m_s2, a, b, strict=True)
        )
        self.matched = True
        return True
