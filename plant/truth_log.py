"""The truth log: every vehicle's true state over time, for figures and scoring (never seen by an FCC).

Recorded at ``rate_hz`` (decimated from the step rate): ``.npz`` (numpy arrays, one row per sample and vehicle)
or ``.csv`` (the same columns as text). So that a run killed (SIGKILL) leaves a log readable to its last second,
the new rows go to disk every ``flush_every_s`` of wall clock, appended, so a flush costs its new rows only:

- ``.csv``: appended to the file itself, whole lines in one write;
- ``.npz``: appended to ``NAME.npz.part.npy`` beside it, a plain ``.npy`` table (rows x COLUMNS) whose header
  is rewritten in place with the new row count after the rows are on disk; ``close`` writes the final
  (compressed) ``.npz`` and removes the part. ``load_truth_log`` reads the part when the run never closed.

A new log removes the files a previous run left at its path, so a reader never mixes two runs.
"""

from __future__ import annotations

import csv
import io
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format

from plant.simulation import TruthSample

COLUMNS = (
    "time_s", "sysid", "north_m", "east_m", "down_m", "vn_m_s", "ve_m_s", "vd_m_s",
    "qw", "qx", "qy", "qz", "p_rad_s", "q_rad_s", "r_rad_s",
    "lateral_cyclic", "longitudinal_cyclic", "tail_pitch", "collective", "armed", "on_ground",
)  # fmt: skip

_PART_HEADER_BYTES = 128  # room for any row count in the .npy header, so it is rewritten in place


def part_path(path: Path) -> Path:
    """Where an unfinished ``.npz`` log's rows are (see the module's docstring)."""
    return path.with_name(path.name + ".part.npy")


def _first_part_path(path: Path) -> Path:
    """Where the first flush writes the part before it appears under its own name."""
    return path.with_name(path.name + ".part.npy.tmp")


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
        self._next_flush_s = time.monotonic() + flush_every_s
        self._started = False  # the file (or the part) begun with its header
        self.flushes = 0
        if self.path is not None:
            for stale in (self.path, part_path(self.path), _first_part_path(self.path)):
                stale.unlink(missing_ok=True)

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
        return _columns(_table(self._rows))

    def flush(self) -> None:
        """Append the rows recorded since the last flush (the file is readable if the process dies next)."""
        if self.path is None:
            return
        new = self._rows[self._flushed_rows:]
        if self.path.suffix == ".csv":
            self._append_csv(new)
        else:
            self._append_part(new)
        self._flushed_rows = len(self._rows)
        self.flushes += 1

    def close(self) -> None:
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.suffix == ".csv":
            self.flush()
            return
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("wb") as f:
            np.savez_compressed(f, **self.as_arrays())
        os.replace(tmp, self.path)
        part_path(self.path).unlink(missing_ok=True)

    def _append_csv(self, rows: list[tuple[float, ...]]) -> None:
        buf = io.StringIO()
        writer = csv.writer(buf)
        if not self._started:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            writer.writerow(COLUMNS)
        writer.writerows(rows)
        with self.path.open("a" if self._started else "w", newline="") as f:
            f.write(buf.getvalue())  # one write: a kill leaves whole lines
        self._started = True

    def _append_part(self, rows: list[tuple[float, ...]]) -> None:
        part = part_path(self.path)
        if not self._started:
            # The first rows go in with their header under another name, then the part appears whole: a reader
            # never sees a begun part with no rows.
            part.parent.mkdir(parents=True, exist_ok=True)
            first = _first_part_path(self.path)
            with first.open("wb") as f:
                f.write(_part_header(len(self._rows)))
                f.write(_table(rows).tobytes())
            os.replace(first, part)
            self._started = True
            return
        with part.open("r+b") as f:
            f.seek(0, os.SEEK_END)
            f.write(_table(rows).tobytes())  # C order: whole rows
            f.flush()
            f.seek(0)
            f.write(_part_header(len(self._rows)))  # after the rows: a kill between the two leaves the old count


def _table(rows: Sequence[tuple[float, ...]]) -> np.ndarray:
    return np.array(rows, dtype="<f8").reshape(-1, len(COLUMNS))


def _columns(table: np.ndarray) -> dict[str, np.ndarray]:
    return {name: np.ascontiguousarray(table[:, i]) for i, name in enumerate(COLUMNS)}


def _part_header(rows: int) -> bytes:
    """A .npy version 1.0 header for a (rows x COLUMNS) little-endian float64 table, padded to a fixed size."""
    header = repr({"descr": "<f8", "fortran_order": False, "shape": (rows, len(COLUMNS))})
    magic = npy_format.magic(1, 0)
    pad = _PART_HEADER_BYTES - len(magic) - 2 - len(header) - 1
    body = (header + " " * pad + "\n").encode("latin1")
    return magic + len(body).to_bytes(2, "little") + body


def load_truth_log(path: Path) -> dict[str, np.ndarray]:
    """Read a truth log written by ``TruthLog`` (either format) back as columns; an ``.npz`` run that never
    closed (killed) is read from its part file, up to its last flush."""
    path = Path(path)
    if path.suffix == ".npz":
        if not path.exists() and part_path(path).exists():
            return _columns(np.load(part_path(path)))
        with np.load(path) as data:
            return {name: data[name] for name in COLUMNS}
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: table[:, i] for i, name in enumerate(COLUMNS)}
