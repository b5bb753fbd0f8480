"""Link bench: lockstep round trips between two processes, and the HIL_SENSOR rate of paced lines.

    python tools/bench_link.py [--steps 20000] [--seconds 3]

(a) round trips per second of HIL_SENSOR -> HIL_ACTUATOR_CONTROLS in lockstep between this process and a stand-in
    FCC process over an unpaced pty pair;
(b) for paced lines at 57600, 115200 and 921600 baud, HIL_SENSOR frames per second received when the sender keeps
    the line full, against the bound (B/10) / frame bytes, as a ratio (goal >= 0.95).
"""

from __future__ import annotations

import argparse
import time

from hil_bridge.demo import run_demo
from hil_bridge.endpoint import MavEndpoint
from hil_bridge.loopback import synthetic_sample
from hil_bridge.serial_line import VirtualSerialLine, bytes_per_second, open_serial_device


def paced_sensor_rate(baud: int, seconds: float) -> tuple[float, float]:
    """(HIL_SENSOR frames/s received, bound frames/s) on a paced line kept full by the sender."""
    with VirtualSerialLine(baud=baud, paced=True) as line, line.open_owner_end() as owner:
        with open_serial_device(line.peer_path, baud) as peer:
            tx = MavEndpoint(owner, 1, 1)
            rx = MavEndpoint(peer, 2, 1)
            k = 0
            first_t: float | None = None
            received = 0
            while first_t is None or time.monotonic() - first_t < seconds:
                while owner.backlog_bytes < 1024:  # keep the line busy; the backlog holds up to 16 KB, never drops
                    tx.send_value(synthetic_sample(k))
                    k += 1
                owner.flush()
                n = sum(1 for m in rx.poll(0.002) if m.get_type() == "HIL_SENSOR")
                if n and first_t is None:
                    first_t = time.monotonic()  # from the first arrival: the line's rate alone
                elif first_t is not None:
                    received += n
            elapsed = time.monotonic() - first_t
            frame_bytes = tx.stats.bytes_tx / tx.stats.frames_tx
    return received / elapsed, bytes_per_second(baud) / frame_bytes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()

    result, rc, _ = run_demo(args.steps)
    ok = result.answered == result.steps and result.mismatched == 0 and rc == 0
    print(f"(a) lockstep over an unpaced pty, two processes: {result.round_trips_per_s:,.0f} round trips/s "
          f"({result.steps} steps in {result.wall_s:.2f} s, {'no loss' if ok else 'LOSS OR MISMATCH'}, "
          f"{result.late_steps} late past the 1 s answer timeout); "
          f"at 250 Hz that is {result.round_trips_per_s / 250:.1f}x real time before physics and control")
    print("(b) paced lines, HIL_SENSOR back to back:")
    print(f"    {'baud':>7} {'B/s':>7} {'bound/s':>8} {'got/s':>8} {'ratio':>6}")
    for baud in (57600, 115200, 921600):
        got, bound = paced_sensor_rate(baud, args.seconds)
        print(f"    {baud:>7} {bytes_per_second(baud):>7.0f} {bound:>8.1f} {got:>8.1f} {got / bound:>6.3f}")


if __name__ == "__main__":
    main()
