"""The FCC processes of a run, forked from one that has already imported the FCC and loaded its compiled kernels.

Started one by one as ``python -m fcc``, each FCC spends about a CPU second importing numpy, pymavlink and numba and
loading its kernels (docs/fcc.md) before it answers: 16 of them took some 20 CPU seconds, ten wall seconds on two
cores, of a 16-RUAV run (docs/scale.md, "Sixth round"). Here a multiprocessing fork server does that once
(its preload, ``ruav_sim.fcc_preload``, imports the FCC and loads the kernels), and every FCC is a fork of it
running ``fcc.node.main`` with the same arguments: the same code on the same inputs, started in milliseconds.

The fork server is a fresh interpreter (not a fork of ruav-sim with its threads), started at the first run and
kept for the process's later runs. A daemonic process (a multiprocessing pool's worker) may not have children of
its own: there, and with ``SimOptions.fork_fccs`` off, ruav-sim starts ``python -m fcc`` as before.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Mapping, Sequence
from multiprocessing.context import ForkServerContext
from pathlib import Path

PRELOAD = "ruav_sim.fcc_preload"  # imported by the fork server, not here: ruav-sim itself needs no FCC kernels
_CONTEXT: ForkServerContext | None = None


def fork_available() -> bool:
    """Whether this process may fork FCCs from a fork server (not from a daemonic multiprocessing worker)."""
    return not multiprocessing.current_process().daemon


def start_server(env: Mapping[str, str]) -> None:
    """Start the fork server now, if not yet (it imports and loads the kernels meanwhile: ruav-sim starts it beside
    the plant, so the two start-ups overlap on two cores)."""
    _context(env)


def _context(env: Mapping[str, str]) -> ForkServerContext:
    """The fork-server context, its server started with ``env``'s variables set (its environment is the FCCs')."""
    global _CONTEXT
    if _CONTEXT is None:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload([PRELOAD])
        saved = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        try:
            from multiprocessing import forkserver

            forkserver.ensure_running()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        _CONTEXT = ctx
    return _CONTEXT


def _fcc_main(argv: list[str], log_path: str) -> None:
    """The forked FCC: its output to ``log_path`` (as ruav-sim's Popen gave it), then ``ruav-fcc ARGV``."""
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    import fcc.node  # loaded already, in the fork server

    sys.exit(fcc.node.main(argv))


class ForkedFcc:
    """One forked FCC process, with the few ``subprocess.Popen`` methods ruav-sim uses."""

    def __init__(self, argv: Sequence[str], log_path: Path, env: Mapping[str, str]) -> None:
        self._process = _context(env).Process(target=_fcc_main, args=(list(argv), str(log_path)),
                                              name=f"ruav-fcc {' '.join(argv[:4])}")  # fmt: skip
        self._process.start()
        self.pid = self._process.pid

    def poll(self) -> int | None:
        return self._process.exitcode

    def wait(self, timeout: float | None = None) -> int:
        import subprocess

        self._process.join(timeout)
        if self._process.exitcode is None:
            raise subprocess.TimeoutExpired("ruav-fcc", timeout or 0.0)
        return self._process.exitcode

    def send_signal(self, sig: int) -> None:
        if self._process.exitcode is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self._process.kill()
