"""The FlightGear output: a thread that sends the latest truth over UDP at a fixed wall-clock rate.

The plant's step loop only hands over a snapshot (``offer``) when ``wants_snapshot`` says the thread has used the
last one, so it never touches a socket. The thread sends whatever snapshot is newest at each tick, at the same
rate whatever the simulation's speed: slower than real time the same state repeats, faster (lockstep, unpaced) the
states in between are skipped. Native FDM mode gives vehicle i (in scenario order, from 1) the port PORT + i - 1;
multiplayer mode sends every vehicle to one port under its own callsign.

Visualization never stops a flight: an unresolvable host, a bad port or a FlightGear that is not listening gives
one warning line per destination on stderr and the run goes on.
"""

from __future__ import annotations

import math
import socket
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from hil_bridge.geo import LocalFrame
from plant.dynamics import X_CELL_60
from plant.flightgear.fdm import pack_fdm
from plant.flightgear.multiplayer import callsign_for, check_model_path, pack_position
from plant.flightgear.pose import FlightGearPose, pose_from_sample
from plant.simulation import TruthSample

DEFAULT_RATE_HZ = 30.0
DEFAULT_MODEL_PATH = "Aircraft/bo105/Models/bo105.xml"  # the Bo 105 (FGAddon); docs/flightgear.md
ROTOR_RPM = X_CELL_60.main_rotor_speed_rad_s * 60.0 / (2.0 * math.pi)  # governed: constant when armed


@dataclass(frozen=True, slots=True)
class Endpoint:
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.host}:{self.port}"


def parse_endpoint(text: str) -> Endpoint:
    """``HOST:PORT`` (IPv6 as ``[::1]:PORT``); a ValueError with a one-line message otherwise."""
    host, sep, port_text = text.rpartition(":")
    host = host.strip("[]")
    if not sep or not host:
        raise ValueError(f"{text!r}: expected HOST:PORT")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"{text!r}: the port must be a number") from None
    if not 1 <= port <= 65535:
        raise ValueError(f"{text!r}: the port must be 1-65535")
    return Endpoint(host, port)


@dataclass(frozen=True, slots=True)
class FlightGearConfig:
    """Where and how to send; at least one of `native` and `multiplayer`."""

    native: Endpoint | None = None  # FGNetFDM to host:port + i - 1 for vehicle i
    multiplayer: Endpoint | None = None  # every vehicle as a multiplayer aircraft to one FlightGear
    rate_hz: float = DEFAULT_RATE_HZ
    model_path: str = DEFAULT_MODEL_PATH
    rotor_rpm: float = ROTOR_RPM

    def __post_init__(self) -> None:
        if not self.rate_hz > 0.0:
            raise ValueError(f"the FlightGear rate must be > 0 Hz, got {self.rate_hz}")
        if self.native is None and self.multiplayer is None:
            raise ValueError("a FlightGear output needs --flightgear or --flightgear-multiplayer")
        check_model_path(self.model_path)


@dataclass(frozen=True, slots=True)
class _Destination:
    label: str  # what a warning names: "--flightgear 127.0.0.1:5501 (veh2)"
    sock: socket.socket
    sysid: int | None  # the one vehicle it carries (native), None: all (multiplayer)


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class FlightGearSender:
    """Sends each vehicle's latest pose at `config.rate_hz` from its own thread until `close`."""

    def __init__(self, config: FlightGearConfig, frame: LocalFrame, sysids: Sequence[int], *,
                 prog: str = "ruav-plant", warn: Callable[[str], None] = _stderr) -> None:  # fmt: skip
        self.config = config
        self.frame = frame
        self.sysids = tuple(sysids)
        self.prog = prog
        self._warn = warn
        self.wants_snapshot = False  # set by the thread once it is ready for (another) snapshot
        self.packets_sent = 0
        self.ticks = 0
        self._latest: Sequence[TruthSample] | None = None
        self._stop = threading.Event()
        self._warned: set[str] = set()
        self._destinations: list[_Destination] = []
        self._thread = threading.Thread(target=self._run, name="flightgear-out", daemon=True)
        self._thread.start()

    @property
    def alive(self) -> bool:
        """False once the thread has stopped (closed, or no destination could be opened)."""
        return self._thread.is_alive()

    def offer(self, samples: Sequence[TruthSample]) -> None:
        """Hand over the newest truth (every vehicle at one instant); the thread sends it at its next tick."""
        self._latest = samples
        self.wants_snapshot = False

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for d in self._destinations:
            d.sock.close()

    # --- the thread ---

    def _warn_once(self, key: str, line: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self._warn(f"{self.prog}: {line}")

    def _resolve(self, flag: str, endpoint: Endpoint) -> tuple[socket.AddressFamily, str] | None:
        """The endpoint's address family and address, or None (after one warning) when its host does not resolve."""
        try:
            family, _, _, _, address = socket.getaddrinfo(endpoint.host, endpoint.port, type=socket.SOCK_DGRAM)[0]
        except (OSError, UnicodeError) as exc:
            reason = getattr(exc, "strerror", None) or exc
            self._warn_once(f"{flag} {endpoint}", f"{flag} {endpoint}: cannot resolve {endpoint.host!r} ({reason}); "
                            "no FlightGear output, the run goes on")  # fmt: skip
            return None
        return family, str(address[0])

    def _open(self, label: str, family: socket.AddressFamily, address: str, port: int,
              sysid: int | None) -> _Destination | None:  # fmt: skip
        if not 1 <= port <= 65535:
            self._warn_once(label, f"{label}: port out of range; no FlightGear output for it, the run goes on")
            return None
        sock = socket.socket(family, socket.SOCK_DGRAM)
        sock.setblocking(False)
        try:
            sock.connect((address, port))  # a connected UDP socket hears "connection refused" back
        except OSError as exc:
            sock.close()
            self._warn_once(label, f"{label}: {exc.strerror or exc}; no FlightGear output for it, the run goes on")
            return None
        return _Destination(label, sock, sysid)

    def _open_all(self) -> None:
        cfg = self.config
        if cfg.native is not None and (resolved := self._resolve("--flightgear", cfg.native)) is not None:
            for i, sysid in enumerate(self.sysids):  # vehicle i (from 1) to PORT + i - 1
                port = cfg.native.port + i
                d = self._open(f"--flightgear {cfg.native.host}:{port} (veh{sysid})", *resolved, port, sysid)
                if d is not None:
                    self._destinations.append(d)
        mp = cfg.multiplayer
        if mp is not None and (resolved := self._resolve("--flightgear-multiplayer", mp)) is not None:
            d = self._open(f"--flightgear-multiplayer {mp}", *resolved, mp.port, None)
            if d is not None:
                self._destinations.append(d)

    def _send(self, d: _Destination, packet: bytes) -> None:
        try:
            d.sock.send(packet)
            self.packets_sent += 1
        except ConnectionRefusedError:
            self._warn_once(d.label, f"{d.label}: nothing listening there (connection refused; is FlightGear "
                            "running?); still sending, the run goes on")  # fmt: skip
        except BlockingIOError:
            pass  # the socket buffer is full: this tick's packet is dropped, the next one is newer anyway
        except OSError as exc:
            self._warn_once(d.label, f"{d.label}: {exc.strerror or exc}; still trying, the run goes on")

    def _run(self) -> None:
        self._open_all()
        if not self._destinations:
            return
        cfg = self.config
        period = 1.0 / cfg.rate_hz
        wall0 = time.monotonic()
        previous: dict[int, TruthSample] = {}  # each vehicle's sample of the last new snapshot (for accelerations)
        poses: list[FlightGearPose] = []
        posed = None
        next_tick = wall0
        self.wants_snapshot = True
        while not self._stop.is_set():
            snapshot = self._latest
            if snapshot is not None and snapshot is not posed:
                poses = [pose_from_sample(s, self.frame, cfg.rotor_rpm, previous.get(s.sysid)) for s in snapshot]
                previous = {s.sysid: s for s in snapshot}
                posed = snapshot
            self.wants_snapshot = True
            now = time.monotonic()
            self._send_poses(poses, now - wall0, period)
            self.ticks += 1
            next_tick += period
            if next_tick < now - period:  # fell behind by more than a tick (a busy machine): carry on from now,
                next_tick = now + period  # no burst to catch up; a late wake-up within one tick keeps the schedule
            self._stop.wait(max(0.0, next_tick - time.monotonic()))

    def _send_poses(self, poses: Sequence[FlightGearPose], wall_s: float, period_s: float) -> None:
        if not poses:
            return
        unix_s = int(time.time())
        by_sysid = {p.sysid: p for p in poses}
        for d in self._destinations:
            if d.sysid is not None:
                pose = by_sysid.get(d.sysid)
                if pose is not None:
                    self._send(d, pack_fdm(pose, unix_s))
            else:
                for pose in poses:
                    self._send(d, pack_position(pose, callsign_for(pose.sysid), self.config.model_path,
                                                wall_s, period_s))  # fmt: skip
