"""Mission upload and download times against the bound of one request/item round trip per item.

Starts ruav-plant (one vehicle) and ruav-fcc with two GCS links: UDP loopback, and a paced 57600-baud serial line
(``hil_bridge.serial_line.VirtualSerialLine``: a pty pair per end with a relay that lets bytes through at baud/10
per second, like a UART). Over each, for 10, 100 and 500 items, it times ``gcs`` uploads and downloads, and
measures the round trip of one MISSION_REQUEST_INT -> MISSION_ITEM_INT exchange with no transfer under way (as
many back to back as the transfer has items, up to 200, in turn with the transfers). The bound is items x that
round trip: a transfer that waits for each answer before the next request, as the protocol has it, cannot do
better. The ratio time / bound is printed (the goal is
1.2 or less). The serial line also carries the FCC's telemetry (about 1.1 kB/s of its 5.76 kB/s); the round trip
is measured with it, so the bound includes the same sharing.

    python tools/bench_mission.py [--counts 10 100 500] [--repeats 3] [--baud 57600]
"""

from __future__ import annotations

import argparse
import math
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

import gcs
from gcs import items as gi
from hil_bridge.serial_line import VirtualSerialLine

M = mavlink
LAT, LON = 47.397742, 8.545594
MIN_MEASURE_S = 2.0  # per link and item count: sub-millisecond figures need many repeats for a steady median


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def items(n: int) -> list[gcs.MissionItem]:
    """Waypoints with every field set (no trailing zeros for MAVLink 2 to trim: full-size frames)."""
    return [gi.waypoint(LAT + 1e-5 * (i + 1), LON + 1e-5 * ((i * 7) % 13 + 1), 10.0 + 0.5 * (i % 9), hold_s=1.0,
                        acceptance_radius_m=1.5, yaw_deg=float(i % 360)) for i in range(n)]  # fmt: skip


def round_trip_s(v: gcs.Vehicle, exchanges: int) -> float:
    """The time of one MISSION_REQUEST_INT(0) -> MISSION_ITEM_INT(0) exchange, from ``exchanges`` of them back to
    back with no transfer under way, each request sent from the link's thread as the answer to the last one comes
    in (as the mission client does): the bare ping-pong a transfer is made of, without the protocol's bookkeeping."""
    link = v.link
    done = threading.Event()
    count = [0]

    def ask() -> None:
        link.send(M.MAVLink_mission_request_int_message(v.sysid, v.compid, 0, M.MAV_MISSION_TYPE_MISSION))

    def answer(_m: mavlink.MAVLink_message) -> None:
        count[0] += 1
        if count[0] >= exchanges:
            done.set()
        else:
            ask()

    def is_item(m: mavlink.MAVLink_message) -> bool:
        return m.get_type() == "MISSION_ITEM_INT" and m.get_srcSystem() == v.sysid

    with link.subscribe(is_item, callback=answer):
        t0 = time.perf_counter()
        ask()
        if not done.wait(30 + exchanges * 0.1):
            raise RuntimeError(f"only {count[0]} of {exchanges} requests answered")
        return (time.perf_counter() - t0) / exchanges


def bench(v: gcs.Vehicle, counts: list[int], repeats: int) -> list[tuple[int, float, float, float]]:
    """Per count: the medians of upload time, download time and round trip, measured in turns."""
    out = []
    for n in counts:
        plan = items(n)
        ups, downs, rtts = [], [], []
        t_start = time.perf_counter()
        while len(ups) < repeats or time.perf_counter() - t_start < MIN_MEASURE_S:  # small ones: many times over
            v.upload(plan)  # so that item 0 exists for the ping-pong
            rtts.append(round_trip_s(v, min(n, 200)))
            t0 = time.perf_counter()
            v.upload(plan)
            ups.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            got = v.download()
            downs.append(time.perf_counter() - t0)
            if got != tuple(plan):
                raise RuntimeError(f"the download of {n} items differs from the upload")
        out.append((n, statistics.median(ups), statistics.median(downs), statistics.median(rtts)))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--counts", type=int, nargs="+", default=[10, 100, 500])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--baud", type=int, default=57600)
    args = p.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="bench-mission-") as d, \
            VirtualSerialLine(baud=args.baud, paced=True) as line:  # fmt: skip
        port = free_udp_port()
        plant = subprocess.Popen([sys.executable, "-m", "plant", "--pty-dir", d, "--vehicles", "1"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
        fcc = None
        links: list[gcs.Link] = []
        try:
            deadline = time.monotonic() + 30
            while not (Path(d) / "veh1").exists():
                if plant.poll() is not None or time.monotonic() > deadline:
                    print(f"bench_mission: the plant did not start: {plant.stderr.read() if plant.stderr else ''}")
                    return 1
                time.sleep(0.05)
            fcc = subprocess.Popen([sys.executable, "-m", "fcc", "--hil", f"{d}/veh1", "--gcs",
                                    f"udpout:127.0.0.1:{port}", "--gcs", f"{line.peer_path}:{args.baud}"],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
            transports = [("UDP loopback", f"udpin:127.0.0.1:{port}"),
                          (f"serial {args.baud} paced", f"{line.owner_path}:{args.baud}")]  # fmt: skip
            rows = []
            for name, url in transports:
                link = gcs.connect(url)
                links.append(link)
                v = gcs.wait_vehicle(link, 1, timeout_s=30)
                for n, up, down, rtt in bench(v, args.counts, args.repeats):
                    rows.append((name, n, up, down, rtt))
                v.clear()
        finally:
            for link in links:
                link.close()
            for proc in (fcc, plant):
                if proc is not None and proc.poll() is None:
                    proc.send_signal(signal.SIGINT)
                    try:
                        proc.wait(timeout=10)
                    except subprocess.TimeoutExpired:
                        proc.kill()

    print(f"mission transfer vs the bound of one request/item round trip per item (medians of {args.repeats} runs "
          f"or more, at least {MIN_MEASURE_S:g} s of them)")  # fmt: skip
    print(f"{'link':<20} {'items':>5} {'rtt ms':>7} {'bound s':>8} {'upload s':>9} {'ratio':>6} "
          f"{'download s':>10} {'ratio':>6}")  # fmt: skip
    worst = 0.0
    for name, n, up, down, rtt in rows:
        bound = n * rtt
        worst = max(worst, up / bound, down / bound)
        print(f"{name:<20} {n:>5} {rtt * 1e3:>7.2f} {bound:>8.3f} {up:>9.3f} {up / bound:>6.2f} {down:>10.3f} "
              f"{down / bound:>6.2f}")  # fmt: skip
    print(f"worst ratio {worst:.2f} (goal <= 1.2){'' if worst <= 1.2 or math.isnan(worst) else ': NOT MET'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
