"""Closed-loop bench: one vehicle, ruav-plant and ruav-fcc as separate processes over a pty at 250 Hz.

    python tools/bench_loop.py [--seconds 40] [--realtime-seconds 20]

Prints, for lockstep: the real-time factor (simulated seconds per wall second, from the plant's summary), the FCC's
control-cycle compute time (median, p99, from its summary), and, measured in the same run, the raw pty lockstep
round-trip rate (hil_bridge's link demo) as the bound, with the ratio of the loop's step rate to it. Then the same
vehicle in --realtime: the cycles the FCC missed (its answer to a step not there when the next step was due).
The vehicle is armed and hovers at 10 m (arm and take-off over MAVLink, as a GCS would).

Then (``--file-io-only`` for this part alone) what the GCS endpoint's file writes cost the control loop, which
runs the endpoint between cycles: a PARAM_SET's parameter file and the signing timestamps (every second), each
written in the loop (as before, a ``write`` + ``os.replace``) against handed to the writer thread (now).
"""

from __future__ import annotations

import argparse
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from fcc.fcc_params import make_registry
from fcc.gcs_link.persist import BackgroundWriter
from fcc.gcs_link.signing import LinkSigning
from hil_bridge import mavlink_policy
from hil_bridge.demo import run_demo


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fly(seconds: float, realtime: bool, model: str = "heli") -> tuple[str, str]:
    """Run plant + FCC for ``seconds`` of wall time with the vehicle hovering; the two summary lines."""
    with tempfile.TemporaryDirectory(prefix="ruav-bench-") as tmp:
        port = free_udp_port()
        plant = subprocess.Popen([sys.executable, "-m", "plant", "--pty-dir", tmp, "--vehicles", "1", "--model", model,
                                  *(["--realtime"] if realtime else [])],
                                 stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)  # fmt: skip
        link = Path(tmp) / "veh1"
        while not link.exists():
            time.sleep(0.05)
        fcc = subprocess.Popen([sys.executable, "-m", "fcc", "--hil", str(link), "--gcs", f"udpout:127.0.0.1:{port}"],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)  # fmt: skip
        gcs = mavlink_policy.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                                source_component=190)  # fmt: skip
        try:
            gcs.wait_heartbeat(timeout=20)
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:  # arm once the estimator has converged
                gcs.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=1)
                if ack is not None and ack.result == 0:
                    break
                time.sleep(0.5)
            gcs.mav.command_long_send(1, 1, 22, 0, 0, 0, 0, 0, 0, 0, 10.0)
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                gcs.recv_match(blocking=True, timeout=0.5)
        finally:  # the plant first: an FCC stopped first would count as missing cycles
            plant.send_signal(signal.SIGINT)
            plant_out = plant.communicate(timeout=20)[0]
            fcc.send_signal(signal.SIGINT)
            fcc_out = fcc.communicate(timeout=20)[0]
            gcs.close()
    return plant_out.strip().splitlines()[-1], fcc_out.strip().splitlines()[-1]


def number(pattern: str, text: str) -> float:
    m = re.search(pattern, text)
    return float(m.group(1)) if m else float("nan")


def _cost_us(call: Callable[[int], None], between: Callable[[], object], n: int = 300) -> tuple[float, float]:
    """Median and p99 in microseconds of ``call(i)``, over ``n`` calls; ``between`` (untimed) after each: the
    events are seconds apart in flight, so each finds the writer idle."""
    times = []
    for i in range(n):
        t0 = time.perf_counter()
        call(i)
        times.append(time.perf_counter() - t0)
        between()
    times.sort()
    return times[n // 2] * 1e6, times[int(n * 0.99)] * 1e6


def file_io_cost() -> None:
    registry = make_registry()
    writer = BackgroundWriter()

    class _Conn:  # what LinkSigning.save reads of a link: its outgoing signing timestamp
        class mav:  # noqa: N801
            class signing:  # noqa: N801
                timestamp = 0

    with tempfile.TemporaryDirectory(prefix="ruav-bench-io-") as tmp:
        params = Path(tmp) / "fcc.parm"
        inline = LinkSigning(bytes(32), Path(tmp) / "inline.timestamps")
        queued = LinkSigning(bytes(32), Path(tmp) / "queued.timestamps", writer=writer)
        for s in (inline, queued):
            s.streams.update({(i, 255, 190): 10**12 for i in range(4)})

        def sign_save(s: LinkSigning) -> Callable[[int], None]:
            def call(i: int) -> None:
                s.streams[(0, 255, 190)] += 1  # a message arrived: the table changed, so it is written
                s.save([_Conn])
            return call

        rows = [
            ("PARAM_SET, file written in the loop (before)", lambda i: registry.save(params)),
            ("PARAM_SET, text handed to the writer (now)", lambda i: writer.submit(params, registry.file_text())),
            ("signing timestamps written in the loop (before)", sign_save(inline)),
            ("signing timestamps handed to the writer (now)", sign_save(queued)),
        ]
        print("GCS endpoint file writes, cost on the control loop's thread per event (us, median / p99):")
        for name, call in rows:
            median, p99 = _cost_us(call, writer.flush)
            print(f"  {name:<50} {median:7.1f} / {p99:7.1f}")
    writer.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=40.0, help="wall seconds of lockstep flight")
    parser.add_argument("--realtime-seconds", type=float, default=20.0, help="wall seconds of real-time flight")
    parser.add_argument("--jsbsim-seconds", type=float, default=20.0,
                        help="wall seconds of lockstep flight on the JSBSim plant (0: skip)")
    parser.add_argument("--file-io-only", action="store_true", help="only the endpoint's file-write costs")
    args = parser.parse_args()
    if args.file_io_only:
        file_io_cost()
        return

    plant_line, fcc_line = fly(args.seconds, realtime=False)
    raw, _, _ = run_demo(10_000)
    rtf = number(r"RTF ([\d.]+)", plant_line)
    steps_per_s = rtf * 250.0
    print("lockstep, 1 vehicle, 250 Hz, two processes over a pty:")
    print(f"  real-time factor {rtf:.2f} (goal >= 5, 10 better)  =  {steps_per_s:,.0f} steps/s")
    median_us, p99_us = number(r"median (\d+) us", fcc_line), number(r"p99 (\d+) us", fcc_line)
    print(f"  FCC cycle: median {median_us:.0f} us, p99 {p99_us:.0f} us")
    print(f"  raw pty lockstep round trips: {raw.round_trips_per_s:,.0f}/s  ->  loop/bound = "
          f"{steps_per_s / raw.round_trips_per_s:.2f}")
    print(f"  plant: {plant_line}")
    print(f"  fcc:   {fcc_line}")
    if args.jsbsim_seconds > 0:
        jsb_plant, jsb_fcc = fly(args.jsbsim_seconds, realtime=False, model="jsbsim")
        jsb_rtf = number(r"RTF ([\d.]+)", jsb_plant)
        print(f"the same on the JSBSim plant (--model jsbsim): real-time factor {jsb_rtf:.2f} "
              f"(custom model {rtf:.2f})")
        print(f"  plant: {jsb_plant}")
    plant_line, fcc_line = fly(args.realtime_seconds, realtime=True)
    missed = number(r"missed (\d+)", plant_line)
    steps = number(r"(\d+) steps", plant_line)
    print("real time:")
    print(f"  missed cycles {missed:.0f} of {steps:.0f} steps")
    print(f"  plant: {plant_line}")
    file_io_cost()


if __name__ == "__main__":
    main()
