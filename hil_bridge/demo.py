"""The link demo: two processes in lockstep over a virtual serial line.

This process plays the plant; it makes a pty pair (or a paced/faulty cable), starts a stand-in FCC as a second OS
process on the other end, and exchanges HIL_SENSOR / HIL_ACTUATOR_CONTROLS for ``--steps`` steps, checking that
every answer matches the sample it answers and that time strictly increases. Prints a summary (``--json`` for a
machine-readable one) and exits non-zero if anything was lost or wrong.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from hil_bridge.loopback import LockstepResult, run_lockstep
from hil_bridge.serial_line import LineFaults, LinkClosed, VirtualSerialLine


def start_answerer(device: str | Path, baud: int = 921600) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "hil_bridge.loopback", "answer", "--device", str(device), "--baud", str(baud)],
        stderr=subprocess.PIPE,
    )


def run_demo(
    steps: int, *, baud: int = 921600, paced: bool = False, faults: LineFaults | None = None,
    answer_timeout_s: float = 1.0,
) -> tuple[LockstepResult, int, str]:
    """Run the demo; returns the plant side's result, the FCC stand-in's exit code and its stderr.

    ``answer_timeout_s``: how long a step waits for its answer before it counts as late (and unanswered)."""
    faults = faults or LineFaults()
    with tempfile.TemporaryDirectory(prefix="ruav-link-") as tmp:
        link = Path(tmp) / "veh1"
        line = VirtualSerialLine(baud=baud, paced=paced, faults_a_to_b=faults, faults_b_to_a=faults, link_path=link)
        with line:
            fcc = start_answerer(link, baud)
            try:
                with line.open_owner_end() as end:
                    result = run_lockstep(end, steps, answer_timeout_s=answer_timeout_s)
            finally:
                line.hang_up()  # the stand-in sees a hang-up and exits
                try:
                    _, err = fcc.communicate(timeout=10)
                except subprocess.TimeoutExpired:
                    fcc.kill()
                    _, err = fcc.communicate()
    return result, fcc.returncode, err.decode(errors="replace").strip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil_bridge.demo", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000, help="lockstep steps to exchange (default 10000)")
    parser.add_argument("--baud", type=int, default=921600)
    parser.add_argument("--paced", action="store_true", help="pace the line at baud/10 bytes per second (8N1)")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--answer-timeout-s", type=float, default=1.0,
                        help="wait this long for each answer before the step counts as late (default 1)")
    args = parser.parse_args(argv)
    try:
        result, fcc_rc, fcc_err = run_demo(args.steps, baud=args.baud, paced=args.paced,
                                           answer_timeout_s=args.answer_timeout_s)
    except (TimeoutError, LinkClosed) as exc:
        print(f"link demo: {exc}", file=sys.stderr)
        return 1
    ok = (
        result.answered == result.steps
        and result.mismatched == 0
        and result.time_strictly_increasing
        and result.stats.seq_gaps == 0
        and result.stats.crc_errors == 0
        and fcc_rc == 0
    )
    if args.json:
        print(
            json.dumps(
                {
                    "ok": ok,
                    "steps": result.steps,
                    "answered": result.answered,
                    "mismatched": result.mismatched,
                    "late_steps": result.late_steps,
                    "time_strictly_increasing": result.time_strictly_increasing,
                    "wall_s": result.wall_s,
                    "round_trips_per_s": result.round_trips_per_s,
                    "stats": result.stats.as_dict(),
                    "fcc_exit_code": fcc_rc,
                    "fcc_stderr": fcc_err,
                }
            )
        )
    else:
        line = "paced" if args.paced else "unpaced"
        print(f"link demo: {result.steps} lockstep steps over a {line} pty at {args.baud} baud")
        print(f"  answered {result.answered}, mismatched {result.mismatched}, late {result.late_steps}, "
              f"time strictly increasing: {result.time_strictly_increasing}")
        print(f"  {result.round_trips_per_s:,.0f} round trips/s ({result.wall_s:.2f} s wall)")
        print(f"  plant end: {result.stats.summary()}")
        print(f"  FCC stand-in: exit {fcc_rc}; {fcc_err}")
        print("OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
