"""The truth log: every vehicle's true state over time, for figures and scoring (never seen by an FCC).

Recorded at ``rate_hz`` (decimated from the step rate): ``.npz`` (numpy arrays, one row per sample and vehicle)
or ``.csv`` (the same columns as text). So that a run killed (SIGKILL) leaves a log readable to its last second,
the file is brought up to date every ``flush_every_s`` of wall clock: a ``.csv`` by appending the new rows, a
``.npz`` by an atomic rewrite (an uncompressed ``.npz`` written beside it, then renamed over it) on a thread, the
new rows turned into an array chunk first, so the simulation's thread pays for the new rows only; a rewrite still
under way when the next is due is skipped, not queued. ``close`` writes the final (compressed) file.
"""

from __future__ import annotations

import csv
import io
import os
import threading
import time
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
    def __init__(self, path: Path | None, rate_hz: float = 50.0, flush_every_s: float = 1.0) -> None:
        """``path`` None: kept in memory only (``as_arrays``), never written (the sweep's in-process lane)."""
        self.path = None if path is None else Path(path)
        if self.path is not None and self.path.suffix not in (".npz", ".csv"):
            raise ValueError(f"{self.path}: the truth log must end in .npz or .csv")
        self.period_usec = round(1e6 / rate_hz)
        self.flush_every_s = flush_every_s
        self._next_usec = 0
        self._rows: list[tuple[float, ...]] = []
        self._flushed_rows = 0
        # The rows already turned into an array (.npz), grown by doubling: a flush adds only its new rows, and the
        # writer thread reads a view of the first rows, which later flushes never touch.
        self._table = np.empty((1024, len(COLUMNS)), order="F")  # column-major: each column written as one block
        self._next_flush_s = time.monotonic() + flush_every_s
        self._writer: threading.Thread | None = None
        self._csv_started = False
        self.flushes = 0
        self.flushes_skipped = 0  # a rewrite was still under way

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
        now = time.monotonic()
        if self.path is not None and now >= self._next_flush_s:
            self._next_flush_s = now + self.flush_every_s
            self.flush()

    def as_arrays(self) -> dict[str, np.ndarray]:
        table = np.array(self._rows, dtype=float).reshape(-1, len(COLUMNS))
        return {name: table[:, i] for i, name in enumerate(COLUMNS)}

    def flush(self) -> None:
        """Bring the file up to date with the rows recorded so far (readable if the process dies next)."""
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = self._rows[self._flushed_rows:]
        if self.path.suffix == ".csv":
            self._append_csv(new)
            self._flushed_rows = len(self._rows)
            self.flushes += 1
            return
        if self._writer is not None and self._writer.is_alive():
            self.flushes_skipped += 1
            return
        n, k = self._flushed_rows, len(new)
        if n + k > len(self._table):
            grown = np.empty((max(2 * len(self._table), n + k), len(COLUMNS)), order="F")
            grown[:n] = self._table[:n]
            self._table = grown
        if k:
            self._table[n:n + k] = np.array(new, dtype=float).reshape(-1, len(COLUMNS))
            self._flushed_rows = n + k
        self._writer = threading.Thread(target=_write_npz_atomically, args=(self.path, self._table[:n + k], False),
                                        name="truth log", daemon=True)  # fmt: skip
        self._writer.start()
        self.flushes += 1

    def close(self) -> None:
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self._writer is not None:
            self._writer.join()
        if self.path.suffix == ".npz":
            _write_npz_atomically(self.path, np.array(self._rows, dtype=float).reshape(-1, len(COLUMNS)), True)
        else:
            self._append_csv(self._rows[self._flushed_rows:])
            self._flushed_rows = len(self._rows)

    def _append_csv(self, rows: list[tuple[float, ...]]) -> None:
        buf = io.StringIO()
        writer = csv.writer(buf)
        mode = "a" if self._csv_started else "w"
        if not self._csv_started:
            writer.writerow(COLUMNS)
            self._csv_started = True
        writer.writerows(rows)
        with self.path.open(mode, newline="") as f:
            f.write(buf.getvalue())  # one write: a kill leaves whole lines


def _write_npz_atomically(path: Path, table: np.ndarray, compressed: bool) -> None:
    tmp = path.with_name(path.name + ".tmp")
    columns = {name: table[:, i] for i, name in enumerate(COLUMNS)}
    with tmp.open("wb") as f:
        (np.savez_compressed if compressed else np.savez)(f, **columns)
    os.replace(tmp, path)


def load_truth_log(path: Path) -> dict[str, np.ndarray]:
    """Read a truth log written by ``TruthLog`` (either format) back as columns."""
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path) as data:
            return {name: data[name] for name in COLUMNS}
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: table[:, i] for i, name in enumerate(COLUMNS)}
