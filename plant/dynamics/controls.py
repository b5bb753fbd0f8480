"""Guard between the HIL link and the dynamics: whatever arrives, the model only sees finite values in [-1, 1]."""

from __future__ import annotations

from plant.dynamics.state import RotorControls

# What a NaN becomes: the centre of each channel's travel (0 deg cyclic, mid collective, mid tail pitch).
NEUTRAL_INPUT = 0.0


def _fix(value: float) -> tuple[float, int]:
    if value != value:  # NaN
        return NEUTRAL_INPUT, 1
    if value > 1.0:
        return 1.0, 1
    if value < -1.0:
        return -1.0, 1
    return float(value), 0


def sanitize_controls(controls: RotorControls) -> tuple[RotorControls, int]:
    """Clamp each input to [-1, 1] (+-inf included) and replace NaN by the neutral value.

    Returns the safe controls and how many of the four inputs had to be fixed, so the node can count them.
    """
    lat = controls.lateral_cyclic
    lon = controls.longitudinal_cyclic
    ped = controls.tail_pitch
    col = controls.collective
    # Fast path: chained comparisons are False for NaN, so this accepts only finite in-range values.
    if -1.0 <= lat <= 1.0 and -1.0 <= lon <= 1.0 and -1.0 <= ped <= 1.0 and -1.0 <= col <= 1.0:
        return controls, 0
    lat, n_lat = _fix(lat)
    lon, n_lon = _fix(lon)
    ped, n_ped = _fix(ped)
    col, n_col = _fix(col)
    return RotorControls(lat, lon, ped, col), n_lat + n_lon + n_ped + n_col
