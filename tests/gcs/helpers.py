"""Stand-ins for the far end: an FCC's GCS endpoint in-process (no plant), a lossy UDP relay, free ports."""

from __future__ import annotations

import random
import select
import socket
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import gcs  # noqa: F401 - MAVLink 2 before pymavlink.mavutil is imported
from fcc.core import FlightComputer
from fcc.gcs_link.server import GcsServer
from fcc.gcs_link.signing import LinkSigning

LOOPBACK = "127.0.0.1"


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


class InProcessVehicle:
    """ruav-fcc's GcsServer and a FlightComputer that never gets a sensor sample, served by a thread."""

    def __init__(self, urls: Sequence[str], sysid: int = 1, signing_key: Path | None = None,
                 tlog: Path | None = None) -> None:  # fmt: skip
        self.fc = FlightComputer()
        signing = LinkSigning.from_key_file(signing_key) if signing_key is not None else None
        self.server = GcsServer(self.fc, list(urls), sysid=sysid, signing=signing, tlog_path=tlog)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="in-process FCC", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        fds = self.server.filenos()
        while not self._stop.is_set():
            select.select(fds, [], [], 0.01)
            now = time.monotonic()
            self.server.poll(now)
            self.server.tick(now)

    @property
    def plans(self) -> dict:
        return self.server.missions.plans

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.server.close()

    def __enter__(self) -> InProcessVehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Relay:
    """Forwards datagrams between a vehicle (sending to ``vehicle_port``) and a GCS (listening on ``gcs_port``).

    ``loss``: each datagram is dropped with this probability, each way, drawn from a generator seeded with ``seed``;
    ``drop(data, up)`` (up: vehicle -> GCS) drops the ones it returns True for. GCS -> vehicle datagrams are kept
    in ``to_vehicle`` (for replays); ``inject_to_vehicle`` sends one as if from the GCS side.
    """

    def __init__(self, gcs_port: int, loss: float = 0.0, seed: int = 0,
                 drop: Callable[[bytes, bool], bool] | None = None) -> None:  # fmt: skip
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind((LOOPBACK, 0))
        self.vehicle_port = self.vehicle_side.getsockname()[1]
        self.gcs_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gcs_side.bind((LOOPBACK, 0))
        self.gcs_addr = (LOOPBACK, gcs_port)
        self.loss = loss
        self.rng = random.Random(seed)
        self.drop = drop
        self.vehicle_addr: tuple[str, int] | None = None
        self.forwarded = [0, 0]  # vehicle->gcs, gcs->vehicle
        self.dropped = [0, 0]
        self.to_vehicle: list[bytes] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="relay", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        socks = [self.vehicle_side, self.gcs_side]
        while not self._stop.is_set():
            ready, _, _ = select.select(socks, [], [], 0.05)
            for s in ready:
                try:
                    data, addr = s.recvfrom(65535)
                except OSError:
                    continue
                up = s is self.vehicle_side
                d = 0 if up else 1
                if up:
                    self.vehicle_addr = addr
                else:
                    self.to_vehicle.append(data)
                if (self.loss > 0 and self.rng.random() < self.loss) or (self.drop is not None and self.drop(data, up)):
                    self.dropped[d] += 1
                    continue
                self.forwarded[d] += 1
                if up:
                    self.gcs_side.sendto(data, self.gcs_addr)
                elif self.vehicle_addr is not None:
                    self.vehicle_side.sendto(data, self.vehicle_addr)

    def inject_to_vehicle(self, data: bytes) -> None:
        assert self.vehicle_addr is not None, "the vehicle has not sent anything yet"
        self.vehicle_side.sendto(data, self.vehicle_addr)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.vehicle_side.close()
        self.gcs_side.close()

    def __enter__(self) -> Relay:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def msg_id_of(datagram: bytes) -> int | None:
    """The message id of a datagram's first MAVLink 2 frame (None for anything else)."""
    if len(datagram) >= 10 and datagram[0] == 0xFD:
        return datagram[7] | (datagram[8] << 8) | (datagram[9] << 16)
    return None
