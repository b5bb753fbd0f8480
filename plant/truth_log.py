"""The truth log: every vehicle's true state over time, for figures and scoring (never seen by an FCC).

Recorded at ``rate_hz`` (decimated from the step rate) and written on close: ``.npz`` (numpy arrays, one row per
sample and vehicle) or ``.csv`` (the same columns as text).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from plant.simulation import TruthSample

COLUMNS = (
    "time_s", "sysid", "north_m", "east_m", "down_m", "vn_m_s", "ve_m_s", "vd_m_s",
    "qw", "qx", "qy", "qz", "p_rad_s", "q_rad_s", "r_rad_s",
    "lateral_cyclic", "longitudinal_cyclic", "tail_pitch", "collective", "armed", "on_ground",
)  # fmt: skip


class TruthLog:
    def __init__(self, path: Path, rate_hz: float = 50.0) -> None:
        self.path = Path(path)
        if self.path.suffix not in (".npz", ".csv"):
            raise ValueError(f"{self.path}: the truth log must end in .npz or .csv")
        self.period_usec = round(1e6 / rate_hz)
        self._next_usec = 0
        self._rows: list[tuple[float, ...]] = []

    def record(self, samples: Sequence[TruthSample]) -> None:
        if not samples or samples[0].time_usec < self._next_usec:
            return
        self._next_usec = samples[0].time_usec + self.period_usec
        for s in samples:
            st, c = s.state, s.controls
            self._rows.append((
                s.time_usec * 1e-6, s.sysid, *st.position_ned_m, *st.velocity_ned_m_s, *st.attitude_q,
                *st.body_rates_frd_rad_s, c.lateral_cyclic, c.longitudinal_cyclic, c.tail_pitch, c.collective,
                float(s.armed), float(st.on_ground),
            ))  # fmt: skip

    def as_arrays(self) -> dict[str, np.ndarray]:
        table = np.array(self._rows, dtype=float).reshape(-1, len(COLUMNS))
        return {name: table[:, i] for i, name in enumerate(COLUMNS)}

    def close(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.suffix == ".npz":
            np.savez_compressed(self.path, **self.as_arrays())
        else:
            with self.path.open("w", newline="") as f:
                writer = csv.writer(f)
                writer.writerow(COLUMNS)
                writer.writerows(self._rows)


def load_truth_log(path: Path) -> dict[str, np.ndarray]:
    """Read a truth log written by ``TruthLog`` (either format) back as columns."""
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path) as data:
            return {name: data[name] for name in COLUMNS}
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: table[:, i] for i, name in enumerate(COLUMNS)}
