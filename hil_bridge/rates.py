"""The HIL line's step rate: one HIL_SENSOR per vehicle and step, one HIL_ACTUATOR_CONTROLS back (docs/hil-link.md).

250 Hz is the bench's rate (PX4's lockstep SITL runs its simulators at the same 4 ms). A bench of many vehicles may
step slower: 100 Hz halves the cost of the FCCs' MAVLink and per-sample work (docs/scale.md) while the plant keeps
its physics sub-step at most 5 ms. Below 50 Hz the one step of actuator delay eats the inner loops' margin (the
rotor-body modes are near 20 rad/s, docs/fcc-control.md) and guidance (50 Hz) would outrun the samples.
"""

from __future__ import annotations

import math

DEFAULT_HIL_RATE_HZ = 250.0
MIN_HIL_RATE_HZ = 50.0
MAX_HIL_RATE_HZ = 1000.0


def hil_rate_problem(rate_hz: float) -> str | None:
    """Why ``rate_hz`` cannot be the HIL step rate, or None when it can."""
    if not (math.isfinite(rate_hz) and MIN_HIL_RATE_HZ <= rate_hz <= MAX_HIL_RATE_HZ):
        return f"{rate_hz:g} Hz is outside {MIN_HIL_RATE_HZ:g}..{MAX_HIL_RATE_HZ:g} Hz"
    return None
