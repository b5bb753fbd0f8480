"""Files written off the control loop: the parameter file after a PARAM_SET, the signing timestamps every second.

The GCS endpoint runs in the FCC's control loop, between HIL_SENSOR cycles, so it must not wait on a disk. It
hands a snapshot of a file's whole text to ``BackgroundWriter.submit`` (a dictionary store and a notify: a few
microseconds) and one daemon thread writes it, atomically (a temporary file, then ``os.replace``). A newer text
for a path replaces one still waiting, so a burst of PARAM_SETs ends in one write of the last state. ``flush``
waits until everything submitted is on disk (``close`` does it; so does the restart test).
"""

from __future__ import annotations

import os
import threading
from pathlib import Path


class BackgroundWriter:
    def __init__(self) -> None:
        self._pending: dict[Path, str] = {}
        self._busy = False
        self._closed = False
        self._cond = threading.Condition()
        self.writes = 0
        self.errors = 0  # e.g. a read-only directory: the FCC flies on, only without the file
        self.last_error: str | None = None
        self._thread = threading.Thread(target=self._run, name="fcc file writer", daemon=True)
        self._thread.start()

    def submit(self, path: Path, text: str) -> None:
        with self._cond:
            self._pending[path] = text
            self._cond.notify()

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until every submitted text is written (True), or ``timeout_s`` passes (False)."""
        with self._cond:
            return self._cond.wait_for(lambda: not self._pending and not self._busy, timeout_s)

    def close(self, timeout_s: float = 5.0) -> None:
        self.flush(timeout_s)
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self._thread.join(timeout_s)

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._pending or self._closed)
                if not self._pending:
                    return
                path, text = self._pending.popitem()
                self._busy = True
            try:
                write_atomically(path, text)
                self.writes += 1
            except OSError as exc:
                self.errors += 1
                self.last_error = f"{path}: {exc.strerror or exc}"
            with self._cond:
                self._busy = False
                self._cond.notify_all()


def write_atomically(path: Path, text: str) -> None:
    """``text`` into ``path`` so that a crash mid-write never leaves half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
