"""A MAVLink 2 connection to one or more vehicles: ``connect(url)`` gives a ``Link``.

A link owns one pymavlink ``mavutil`` connection (``udpin:HOST:PORT`` where vehicles send to us, as an FCC's
``--gcs udpout:...`` does; ``udpout:HOST:PORT`` to a vehicle that listens; ``tcp:HOST:PORT``; a serial device
``/dev/ttyUSB0:57600``) and one background thread that reads it, keeps the telemetry of every vehicle heard
(``gcs.telemetry``), hands messages to the subscriptions the protocol clients open, and sends a GCS HEARTBEAT once a
second (a vehicle that has seen a GCS heartbeat takes its absence as a lost link). Sending is serialized by a
lock, so several threads (one per vehicle, say) may use one link. A simulation that drives several vehicles opens
one link per vehicle (one UDP port each) or one link that several vehicles send to.

UDP datagrams are parsed one at a time (a frame cut off at a datagram's end is dropped, not joined to the next).
With a signing key (``signing_key``) everything sent is signed and what arrives unsigned or badly signed is
dropped (HEARTBEAT and RADIO_STATUS excepted) and counted in ``stats``.
"""

from __future__ import annotations

import contextlib
import queue
import select
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from pymavlink import mavutil  # the gcs package has imported the MAVLink policy (MAVLink 2) before this
from pymavlink.dialects.v20 import common as mavlink

from gcs.errors import LinkError
from gcs.signing import load_key
from gcs.telemetry import TelemetryWatcher, VehicleState
from hil_bridge import mavlink_policy

M = mavlink
DEFAULT_URL = "udpin:127.0.0.1:14550"  # where an FCC (and PX4/ArduPilot SITL) sends by default
SOURCE_SYSTEM = 255  # a GCS's usual system id
SOURCE_COMPONENT = M.MAV_COMP_ID_MISSIONPLANNER
HEARTBEAT_INTERVAL_S = 1.0
_MAX_PER_WAKE = 1000

Predicate = Callable[[mavlink.MAVLink_message], bool]


@dataclass
class LinkStats:
    received: int = 0
    sent: int = 0
    bad_data: int = 0
    signature_rejected: int = 0
    callback_errors: int = 0


class Subscription:
    """Messages that matched a predicate, queued by the receiving thread; ``get`` waits for the next one.

    With a ``callback`` the messages are not queued but handed to it in the receiving thread, which saves a thread
    switch per message (the mission protocol answers each request from there); it must be quick and not block.
    """

    def __init__(self, link: Link, predicate: Predicate,
                 callback: Callable[[mavlink.MAVLink_message], None] | None = None) -> None:  # fmt: skip
        self._link = link
        self.predicate = predicate
        self.callback = callback
        self._q: queue.SimpleQueue[mavlink.MAVLink_message] = queue.SimpleQueue()

    def put(self, m: mavlink.MAVLink_message) -> None:
        if self.callback is None:
            self._q.put(m)
            return
        try:
            self.callback(m)
        except Exception:  # a callback's bug must not stop the link's thread
            self._link.stats.callback_errors += 1

    def get(self, timeout_s: float) -> mavlink.MAVLink_message | None:
        try:
            return self._q.get(timeout=max(timeout_s, 0.0)) if timeout_s > 0 else self._q.get_nowait()
        except queue.Empty:
            return None

    def close(self) -> None:
        self._link._unsubscribe(self)

    def __enter__(self) -> Subscription:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _split_serial(url: str) -> tuple[str, int | None]:
    """``/dev/ttyUSB0:57600`` -> (device, baud); other URLs pass unchanged."""
    if url.startswith(("udp", "tcp", "mcast", "ws", "uds", "unix")):
        return url, None
    head, sep, tail = url.rpartition(":")
    if sep and tail.isdigit() and "/" in head:
        return head, int(tail)
    return url, None


class Link:
    def __init__(self, url: str, *, source_system: int = SOURCE_SYSTEM, source_component: int = SOURCE_COMPONENT,
                 signing_key: bytes | None = None, heartbeat_interval_s: float | None = HEARTBEAT_INTERVAL_S,
                 baud: int = 57600) -> None:  # fmt: skip
        self.url = url
        self.source_system = source_system
        self.source_component = source_component
        device, url_baud = _split_serial(url)
        try:
            self.conn = mavlink_policy.mavlink_connection(device, baud=url_baud or baud, source_system=source_system,
                                                          source_component=source_component,
                                                          autoreconnect=True)  # fmt: skip
        except Exception as exc:  # pymavlink raises whatever its transport raises
            raise LinkError(f"cannot open {url}: {exc}") from exc
        self.conn.mav.robust_parsing = True
        if signing_key is not None:
            mavlink_policy.install_signing(self.conn, signing_key)
        self.stats = LinkStats()
        self.telemetry = TelemetryWatcher()
        self._subs: list[Subscription] = []
        self._asked: set[int] = set()  # system ids asked for a HEARTBEAT
        self._subs_lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._heartbeat_interval_s = heartbeat_interval_s
        self._stop = threading.Event()
        self._udp = isinstance(self.conn, mavutil.mavudp)
        self._thread = threading.Thread(target=self._run, name=f"gcs link {url}", daemon=True)
        self._thread.start()

    # --- sending ----------------------------------------------------------------------------------------------
    def send(self, msg: mavlink.MAVLink_message) -> None:
        with self._send_lock:
            try:
                self.conn.mav.send(msg)
            except OSError:
                return  # nobody listening yet (UDP): the protocol's retries cover it
            self.stats.sent += 1

    def _heartbeat(self) -> None:
        self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE, 3))

    # --- receiving --------------------------------------------------------------------------------------------
    def subscribe(self, predicate: Predicate,
                  callback: Callable[[mavlink.MAVLink_message], None] | None = None) -> Subscription:  # fmt: skip
        sub = Subscription(self, predicate, callback)
        with self._subs_lock:
            self._subs.append(sub)
        return sub

    def subscribe_types(self, types: Iterable[str], sysid: int | None = None) -> Subscription:
        wanted = frozenset(types)
        return self.subscribe(lambda m: m.get_type() in wanted and (sysid is None or m.get_srcSystem() == sysid))

    def _unsubscribe(self, sub: Subscription) -> None:
        with self._subs_lock, contextlib.suppress(ValueError):
            self._subs.remove(sub)

    def _run(self) -> None:
        next_hb = 0.0
        fd = self.conn.fd
        while not self._stop.is_set():
            now = time.monotonic()
            if self._heartbeat_interval_s is not None and now >= next_hb:
                self._heartbeat()
                next_hb = now + self._heartbeat_interval_s
            wait = 0.05 if self._heartbeat_interval_s is None else min(0.05, max(next_hb - now, 0.0))
            try:
                if fd is not None:
                    ready, _, _ = select.select([fd], [], [], wait)
                    if not ready:
                        continue
                else:
                    time.sleep(wait)
                with self._send_lock:  # the parser and the sender share the signing state (timestamps)
                    msgs = self._receive()
                for m in msgs:
                    self._dispatch(m)
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                time.sleep(0.05)  # a serial device gone away: pymavlink reconnects

    def _receive(self) -> list[mavlink.MAVLink_message]:
        if not self._udp:
            out = []
            for _ in range(_MAX_PER_WAKE):
                m = self.conn.recv_msg()
                if m is None:
                    break
                out.append(m)
            return out
        conn = self.conn
        out = []
        for _ in range(_MAX_PER_WAKE):
            try:
                data, addr = conn.port.recvfrom(mavutil.UDP_MAX_PACKET_LEN)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue  # an ICMP "port unreachable" for an earlier send: the vehicle is not listening yet
            msgs = _parse_datagram(conn.mav, data)
            if conn.udp_server and any(_good(m) for m in msgs):
                conn.clients.add(addr)  # answer this peer from now on
                conn.clients_last_alive[addr] = time.time()
            for m in msgs:
                if _good(m):
                    conn.post_message(m)  # mavutil's bookkeeping (conn.messages, target system)
            out += msgs
        return out

    def _dispatch(self, m: mavlink.MAVLink_message) -> None:
        kind = m.get_type()
        if kind == "BAD_DATA" or kind.startswith("UNKNOWN"):
            if getattr(m, "reason", "") == "Invalid signature":
                self.stats.signature_rejected += 1
            else:
                self.stats.bad_data += 1
            return
        self.stats.received += 1
        self.telemetry.update(m)
        if kind != "HEARTBEAT":
            self._maybe_ask_heartbeat(m)
        with self._subs_lock:
            subs = list(self._subs)
        for s in subs:
            if s.predicate(m):
                s.put(m)

    def _maybe_ask_heartbeat(self, m: mavlink.MAVLink_message) -> None:
        """An autopilot heard before its HEARTBEAT (sent once a second): ask for one, to know it sooner."""
        sysid, compid = m.get_srcSystem(), m.get_srcComponent()
        if sysid in self._asked or compid != M.MAV_COMP_ID_AUTOPILOT1:
            return
        self._asked.add(sysid)
        if self.telemetry.knows(sysid):
            return
        self.send(M.MAVLink_command_long_message(sysid, compid, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                                 M.MAVLINK_MSG_ID_HEARTBEAT, 0, 0, 0, 0, 0, 0))  # fmt: skip

    # --- vehicles ---------------------------------------------------------------------------------------------
    def vehicles(self) -> dict[int, VehicleState]:
        """Every vehicle heard so far (HEARTBEAT of a non-GCS type), by system id."""
        out = {}
        for sysid in self.telemetry.sysids():
            state = self.telemetry.snapshot(sysid)
            if state is not None:
                out[sysid] = state
        return out

    # --- life -------------------------------------------------------------------------------------------------
    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        with contextlib.suppress(OSError):
            self.conn.close()

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _good(m: mavlink.MAVLink_message) -> bool:
    kind = m.get_type()
    return not (kind == "BAD_DATA" or kind.startswith("UNKNOWN"))


def _parse_datagram(mav: mavlink.MAVLink, data: bytes) -> list[mavlink.MAVLink_message]:
    out = []
    m = mav.parse_char(data)
    while m is not None:
        out.append(m)
        m = mav.parse_char(b"")
    if mav.buf_len() > 0:
        out.append(M.MAVLink_bad_data(bytes(mav.buf[mav.buf_index:]), "Truncated frame"))
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = M.HEADER_LEN_V1 + 2
    return out


def connect(url: str = DEFAULT_URL, *, source_system: int = SOURCE_SYSTEM, source_component: int = SOURCE_COMPONENT,
            signing_key: bytes | str | Path | None = None, heartbeat_interval_s: float | None = HEARTBEAT_INTERVAL_S,
            baud: int = 57600) -> Link:  # fmt: skip
    """Open a link. ``signing_key``: the 32-byte key, or the path of a key file (see gcs.signing)."""
    key = load_key(Path(signing_key)) if isinstance(signing_key, str | Path) else signing_key
    return Link(url, source_system=source_system, source_component=source_component, signing_key=key,
                heartbeat_interval_s=heartbeat_interval_s, baud=baud)  # fmt: skip
