"""FlightGear output bench: the achieved packet rate, and what the hook costs the plant's step loop.

    python tools/bench_flightgear.py [--seconds 5] [--rate-hz 30]

(a) The sender over real UDP on loopback to N = 1, 4, 16 listening ports (native FDM) and to one port
    (multiplayer, N callsigns), handed a new snapshot whenever it asks (as an unpaced lockstep plant would):
    packets per second per vehicle received, against the rate asked for.
(b) The plant's world (`Simulation`, 4 vehicles, no FCCs) stepped flat out for the same time without and with the
    hook ruav-plant runs per step (`if sender.wants_snapshot: sender.offer(sim.truth())`): steps per second both
    ways. Timing figures: run it on a quiet machine, and compare the two numbers of one run.
"""

from __future__ import annotations

import argparse
import socket
import sys
import threading
import time
from pathlib import Path

try:
    import plant  # noqa: F401
except ModuleNotFoundError:  # run from a clone without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from plant.flightgear.sender import Endpoint, FlightGearConfig, FlightGearSender  # noqa: E402
from plant.scenario import default_scenario  # noqa: E402
from plant.simulation import Simulation  # noqa: E402


def _listen(n: int) -> list[socket.socket]:
    for base in range(41000, 60000, 97):
        socks = []
        try:
            for i in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", base + i))
                s.settimeout(0.05)
            return socks
        except OSError:
            for s in socks:
                s.close()
    raise RuntimeError("no free ports")


def _count(socks: list[socket.socket], arrivals: list[list[float]], stop: threading.Event) -> None:
    for s in socks:
        s.setblocking(False)
    while not stop.is_set():
        for i, s in enumerate(socks):
            try:
                while True:
                    s.recv(2048)
                    arrivals[i].append(time.monotonic())
            except BlockingIOError:
                pass
        time.sleep(0.002)


def packet_rate(n: int, multiplayer: bool, rate_hz: float, seconds: float) -> tuple[float, float, float]:
    """(min, mean, max) packets/s per vehicle received, between the first and the last arrival."""
    socks = _listen(1 if multiplayer else n)
    sim = Simulation(default_scenario(n))
    ep = Endpoint("127.0.0.1", socks[0].getsockname()[1])
    config = FlightGearConfig(multiplayer=ep, rate_hz=rate_hz) if multiplayer else FlightGearConfig(native=ep,
                                                                                                  rate_hz=rate_hz)
    arrivals: list[list[float]] = [[] for _ in socks]
    stop = threading.Event()
    reader = threading.Thread(target=_count, args=(socks, arrivals, stop), daemon=True)
    reader.start()
    sender = FlightGearSender(config, sim.frame, [v.sysid for v in sim.vehicles], prog="bench")
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        if sender.wants_snapshot:
            sender.offer(sim.truth())
        sim.run_step({})
    sender.close()
    time.sleep(0.1)
    stop.set()
    reader.join()
    for s in socks:
        s.close()
    rates = [(len(a) - 1) / (a[-1] - a[0]) if len(a) > 1 else 0.0 for a in arrivals]
    per_vehicle = rates if not multiplayer else [rates[0] / n]
    return min(per_vehicle), sum(per_vehicle) / len(per_vehicle), max(per_vehicle)


def step_rate(with_hook: bool, rate_hz: float, seconds: float) -> float:
    sim = Simulation(default_scenario(4))
    sender = None
    socks: list[socket.socket] = []
    if with_hook:
        socks = _listen(4)
        sender = FlightGearSender(FlightGearConfig(native=Endpoint("127.0.0.1", socks[0].getsockname()[1]),
                                                   rate_hz=rate_hz), sim.frame, [1, 2, 3, 4], prog="bench")
    steps = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        if sender is not None and sender.wants_snapshot:
            sender.offer(sim.truth())
        sim.run_step({})
        steps += 1
    wall = time.monotonic() - t0
    if sender is not None:
        sender.close()
    for s in socks:
        s.close()
    return steps / wall


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--rate-hz", type=float, default=30.0)
    args = p.parse_args(argv)
    print(f"(a) packets/s per vehicle received on loopback, asked for {args.rate_hz:g} Hz, {args.seconds:g} s each")
    for multiplayer in (False, True):
        for n in (1, 4, 16):
            lo, mean, hi = packet_rate(n, multiplayer, args.rate_hz, args.seconds)
            mode = "multiplayer" if multiplayer else "native FDM "
            print(f"    {mode} {n:2d} vehicle(s): min {lo:6.2f}  mean {mean:6.2f}  max {hi:6.2f}"
                  f"  ({mean / args.rate_hz:.3f} of the asked rate)")  # fmt: skip
    without = step_rate(False, args.rate_hz, args.seconds)
    with_hook = step_rate(True, args.rate_hz, args.seconds)
    print(f"(b) world steps/s, 4 vehicles, no FCC: without the hook {without:,.0f}, with it {with_hook:,.0f} "
          f"({with_hook / without:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
