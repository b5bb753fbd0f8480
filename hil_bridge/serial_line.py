"""Serial lines: a real tty, or a virtual null-modem cable made of ptys.

A ``SerialEnd`` is one open end of a line, used non-blocking at the file-descriptor level (the hot path of a
lockstep loop cannot afford more than one read and one write syscall per message). It is what both a real port
(``/dev/ttyUSB0``) and a pty end become, so the FCC and the plant run the same code against either.

A ``VirtualSerialLine`` stands in for an RS232 null-modem cable between two processes:

* unpaced and fault-free, it is one pty pair: the owner keeps the master end, the peer opens the slave path;
* paced (8N1: B/10 bytes per second) or with faults, it is two pty pairs bridged by a relay thread that paces each
  direction like a UART and injects the faults; both ends are then tty paths.

Faults are fixed for the line's life (``LineFaults``, per direction) or follow a schedule of ``FaultPhase``s (both
directions, on a clock the owner gives: the plant's simulated time), docs/reliability.md.

Both pty ends are raw (no echo, no CR/LF translation), so pyserial and pymavlink's ``mavlink_connection`` open
them exactly as they open a real port.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import select
import termios
import threading
import time
import tty
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import serial

BITS_PER_BYTE_8N1 = 10  # start bit, 8 data bits, stop bit
_READ_CHUNK = 65536
_TX_BACKLOG_MAX_BYTES = 16384  # user-space transmit buffer behind a full kernel buffer, like a UART driver's


class LinkClosed(Exception):
    """The line was hung up (the other end closed, the device vanished, or a hang-up was injected)."""


class DeviceError(Exception):
    """A device path that cannot serve as a serial line; the message is one line that names it."""


def bytes_per_second(baud: int) -> float:
    """The payload rate of an 8N1 line: 57600 baud carries 5,760 B/s."""
    return baud / BITS_PER_BYTE_8N1


def _set_raw(fd: int) -> None:
    """cfmakeraw plus CLOCAL/CREAD: no echo, no line editing, no CR/LF translation, 8 data bits."""
    tty.setraw(fd, termios.TCSANOW)
    attrs = termios.tcgetattr(fd)
    attrs[2] |= termios.CLOCAL | termios.CREAD
    termios.tcsetattr(fd, termios.TCSANOW, attrs)


class SerialEnd:
    """One end of a serial line as a non-blocking file descriptor.

    ``write`` never blocks: what the kernel cannot take at once waits in a bounded backlog that later writes and
    ``flush`` drain; when the backlog is full, whole frames are dropped and counted (never half frames, which would
    only corrupt the stream).
    """

    def __init__(self, fd: int, name: str, *, keepalive: object | None = None) -> None:
        self._fd = fd
        self.name = name
        self._keepalive = keepalive  # e.g. the pyserial object that owns the fd
        self._backlog = bytearray()
        self.closed = False
        self.tx_dropped_frames = 0
        self.tx_dropped_bytes = 0
        os.set_blocking(fd, False)

    def fileno(self) -> int:
        return self._fd

    def _hang_up(self, why: str) -> LinkClosed:
        self.close()
        return LinkClosed(f"{self.name}: {why}")

    def read_available(self) -> bytes:
        """Every byte the line holds now (b'' when none); raises LinkClosed once the line is hung up."""
        if self.closed:
            raise LinkClosed(f"{self.name}: closed")
        try:
            data = os.read(self._fd, _READ_CHUNK)
        except BlockingIOError:
            return b""
        except OSError as exc:
            if exc.errno in (errno.EIO, errno.EBADF, errno.ENXIO, errno.ENODEV):
                raise self._hang_up("hang-up") from None
            raise
        if not data:  # readable yet empty: end of file, the device is gone
            raise self._hang_up("hang-up")
        return data

    def wait_readable(self, timeout_s: float) -> bool:
        if self.closed:
            raise LinkClosed(f"{self.name}: closed")
        ready, _, _ = select.select([self._fd], [], [], max(timeout_s, 0.0))
        return bool(ready)

    def write(self, frame: bytes) -> bool:
        """Queue one frame for transmission; False when it was dropped because the line is backed up."""
        if self.closed:
            raise LinkClosed(f"{self.name}: closed")
        self.flush()
        if self._backlog:
            if len(self._backlog) + len(frame) > _TX_BACKLOG_MAX_BYTES:
                self.tx_dropped_frames += 1
                self.tx_dropped_bytes += len(frame)
                return False
            self._backlog += frame
            return True
        written = self._write_some(frame)
        if written < len(frame):
            self._backlog += frame[written:]
        return True

    def flush(self) -> None:
        """Hand as much of the backlog to the kernel as it takes now."""
        if self._backlog:
            written = self._write_some(self._backlog)
            del self._backlog[:written]

    @property
    def backlog_bytes(self) -> int:
        return len(self._backlog)

    def drain(self, timeout_s: float) -> bool:
        """Wait until the backlog is in the kernel; True when it is (for senders that may block)."""
        deadline = time.monotonic() + timeout_s
        while self._backlog:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            select.select([], [self._fd], [], min(remaining, 0.05))
            self.flush()
        return True

    def _write_some(self, data: bytes | bytearray) -> int:
        try:
            return os.write(self._fd, data)
        except BlockingIOError:
            return 0
        except OSError as exc:
            if exc.errno in (errno.EIO, errno.EBADF, errno.ENXIO, errno.ENODEV, errno.EPIPE):
                raise self._hang_up("hang-up") from None
            raise

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self._keepalive is not None and hasattr(self._keepalive, "close"):
            self._keepalive.close()  # pyserial closes the fd
        else:
            _close_quietly(self._fd)

    def __enter__(self) -> SerialEnd:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_serial_device(path: str | os.PathLike[str], baud: int = 921600) -> SerialEnd:
    """Open a tty (a real port or a pty end) raw, at ``baud``, through pyserial; DeviceError names a bad path."""
    path = str(path)
    if not os.path.exists(path):
        raise DeviceError(f"{path}: no such device")
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError as exc:
        raise DeviceError(f"{path}: cannot open: {exc.strerror}") from None
    try:
        if not os.isatty(fd):
            raise DeviceError(f"{path}: not a tty (a serial port or a pty end is needed)")
    finally:
        os.close(fd)
    try:
        port = serial.Serial(path, baudrate=baud, timeout=0, write_timeout=0, exclusive=False)
    except (serial.SerialException, ValueError, OSError) as exc:
        raise DeviceError(f"{path}: {exc}") from None
    # pyserial sets VMIN=0 for timeout=0, where a read with nothing to read returns b"" as at end of file;
    # VMIN=1 on a non-blocking fd makes "nothing yet" EAGAIN, so b"" only ever means a hang-up.
    attrs = termios.tcgetattr(port.fileno())
    attrs[6][termios.VMIN] = 1
    attrs[6][termios.VTIME] = 0
    termios.tcsetattr(port.fileno(), termios.TCSANOW, attrs)
    port.reset_input_buffer()  # what a previous user left in the buffer is stale
    return SerialEnd(port.fileno(), path, keepalive=port)


# --- the virtual cable ----------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class LineFaults:
    """Faults injected on one direction of a virtual line, each drawn from a generator seeded with ``seed``.

    ``bit_flip_rate`` is the probability that a byte has one of its 8 bits flipped (a bit error rate of about
    rate/8); ``drop_rate`` the probability that a byte is lost; ``latency_s`` a delay added to every byte;
    ``hang_up_after_s`` hangs the whole line up that many wall-clock seconds after it is made.
    """

    drop_rate: float = 0.0
    bit_flip_rate: float = 0.0
    latency_s: float = 0.0
    hang_up_after_s: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("drop_rate", "bit_flip_rate"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"LineFaults.{name} must be in [0, 1], got {value}")
        if self.latency_s < 0.0:
            raise ValueError(f"LineFaults.latency_s must be >= 0, got {self.latency_s}")

    @property
    def alters_bytes(self) -> bool:
        return self.drop_rate > 0.0 or self.bit_flip_rate > 0.0 or self.latency_s > 0.0


NO_FAULTS = LineFaults()


@dataclass(frozen=True, slots=True)
class FaultPhase:
    """From ``start_s`` for ``duration_s`` on the line's fault clock, each byte in either direction is lost with
    probability ``drop_rate`` and has one of its 8 bits flipped with probability ``bit_flip_rate``.

    The law (``phase_fates``): a byte's fate depends on the line's seed, its direction, the clock's instant when
    the relay took it from its sender (to the microsecond) and its index among the bytes taken at that instant;
    not on how the bytes were chunked, nor on wall-clock time when the clock is a simulation's.
    """

    start_s: float
    duration_s: float
    drop_rate: float = 0.0
    bit_flip_rate: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_s) and self.start_s >= 0.0):
            raise ValueError(f"start must be a time >= 0 s, got {self.start_s}")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"duration must be > 0 s, got {self.duration_s}")
        for name in ("drop_rate", "bit_flip_rate"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def covers(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s


def checked_schedule(phases: Sequence[FaultPhase]) -> tuple[FaultPhase, ...]:
    """The phases in time order; ValueError (one line) when two overlap."""
    ordered = tuple(sorted(phases, key=lambda p: p.start_s))
    for a, b in zip(ordered, ordered[1:], strict=False):
        if b.start_s < a.end_s:
            raise ValueError(f"fault phases overlap: {a.start_s:g}+{a.duration_s:g} s and {b.start_s:g} s")
    return ordered


_PHASE_KEYS = {"drop": "drop_rate", "bitflip": "bit_flip_rate"}


def parse_fault_phase(text: str) -> FaultPhase:
    """``START_S:DURATION_S:KEY=RATE[,KEY=RATE]``, keys ``drop`` and ``bitflip``: ``10:1:drop=1``,
    ``11:60:bitflip=0.05``. ValueError with a one-line reason otherwise."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError("expected START_S:DURATION_S:drop=RATE|bitflip=RATE[,...]")
    try:
        start_s, duration_s = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"START_S and DURATION_S must be numbers, got {parts[0]!r} and {parts[1]!r}") from None
    rates: dict[str, float] = {}
    for item in parts[2].split(","):
        key, eq, value = item.partition("=")
        if not eq or key.strip() not in _PHASE_KEYS:
            raise ValueError(f"{item!r}: expected drop=RATE or bitflip=RATE")
        try:
            rates[_PHASE_KEYS[key.strip()]] = float(value)
        except ValueError:
            raise ValueError(f"{item!r}: the rate must be a number in [0, 1]") from None
    return FaultPhase(start_s, duration_s, **rates)


def phase_fates(rng: np.random.Generator, n: int, phase: FaultPhase) -> tuple[np.ndarray, np.ndarray]:
    """For ``n`` bytes in ``phase``: (the bit mask to XOR into each byte, 0 for none; which bytes are kept).

    Two uniform draws per byte, in byte order, so n bytes drawn in one call or in several get the same fates; a
    flip's bit is the conditional uniform u/rate scaled to 0..7 (one draw decides whether and which bit).
    """
    u = rng.random((n, 2))
    mask = np.zeros(n, dtype=np.uint8)
    rate = phase.bit_flip_rate
    if rate > 0.0:
        flip = u[:, 0] < rate
        bits = np.minimum((u[flip, 0] / rate * 8).astype(np.int64), 7)
        mask[flip] = np.left_shift(1, bits)
    keep = u[:, 1] >= phase.drop_rate
    return mask, keep


@dataclass
class FaultCounters:
    bytes_in: int = 0
    bytes_dropped: int = 0
    bits_flipped: int = 0
    bytes_in_phases: int = 0  # bytes that crossed while a FaultPhase was active


class _Direction:
    """One direction of the relay: a UART transmit queue with pacing, latency and faults."""

    def __init__(self, src: int, dst: int, rate_b_s: float | None, faults: LineFaults, seed_offset: int,
                 schedule: tuple[FaultPhase, ...] = (), schedule_seed: Sequence[int] = (0,)) -> None:  # fmt: skip
        self.src = src
        self.dst = dst
        self.rate = rate_b_s
        self.faults = faults
        self.rng = np.random.default_rng([faults.seed, seed_offset])
        self.schedule = schedule
        self._schedule_entropy = [*schedule_seed, seed_offset]
        self._instant_us: int | None = None  # the fault clock's instant the phase generator is keyed on
        self._phase_rng: np.random.Generator | None = None
        self.queue: deque[tuple[float, bytes]] = deque()  # (time the bytes may start to leave, bytes)
        self.queued_bytes = 0
        self.busy_until = 0.0  # when the UART finishes the bytes it has already sent
        self.counters = FaultCounters()
        # Wake for at least ~1 ms of bytes at a time: per-byte wake-ups would cost more than the line.
        self.min_burst = 1 if rate_b_s is None else max(1, int(rate_b_s * 0.001))

    def accept(self, data: bytes, now: float, fault_t_s: float = -math.inf) -> None:
        """Take bytes from the sender at ``now`` (wall clock, for pacing and latency); ``fault_t_s`` is the fault
        clock's time, which picks the schedule's phase."""
        c = self.counters
        c.bytes_in += len(data)
        data = self._apply_schedule(data, fault_t_s)
        f = self.faults
        if f.drop_rate > 0.0 or f.bit_flip_rate > 0.0:
            buf = np.frombuffer(data, dtype=np.uint8).copy()
            if f.bit_flip_rate > 0.0:
                hit = self.rng.random(buf.size) < f.bit_flip_rate
                n_hit = int(hit.sum())
                if n_hit:
                    bits = self.rng.integers(0, 8, n_hit, dtype=np.uint8)
                    buf[hit] ^= (np.uint8(1) << bits).astype(np.uint8)
                    c.bits_flipped += n_hit
            if f.drop_rate > 0.0:
                keep = self.rng.random(buf.size) >= f.drop_rate
                c.bytes_dropped += int(buf.size - keep.sum())
                buf = buf[keep]
            data = buf.tobytes()
        if data:
            self.queue.append((now + f.latency_s, data))
            self.queued_bytes += len(data)

    def _apply_schedule(self, data: bytes, t_s: float) -> bytes:
        phase = next((p for p in self.schedule if p.covers(t_s)), None)
        if phase is None or not data:
            return data
        c = self.counters
        c.bytes_in_phases += len(data)
        t_us = round(t_s * 1e6)
        if t_us != self._instant_us or self._phase_rng is None:  # a new instant: its own generator (phase_fates)
            self._instant_us = t_us
            self._phase_rng = np.random.default_rng([*self._schedule_entropy, t_us])
        mask, keep = phase_fates(self._phase_rng, len(data), phase)
        buf = np.frombuffer(data, dtype=np.uint8) ^ mask
        c.bits_flipped += int(np.count_nonzero(mask))
        c.bytes_dropped += int(keep.size - np.count_nonzero(keep))
        return buf[keep].tobytes()

    def pump(self, now: float) -> float | None:
        """Deliver what has arrived at the far end by ``now``; return when to call again (None: idle)."""
        while self.queue:
            ready_t, data = self.queue[0]
            if ready_t > now:
                return ready_t
            if self.rate is None:
                sent = self._write(data)
                if sent < len(data):
                    self._requeue(ready_t, data[sent:])
                    return now + 0.001  # the peer's buffer is full: look again shortly
                self._pop()
                continue
            start = max(ready_t, self.busy_until)  # an idle UART earns no credit
            arrived = min(len(data), int((now - start) * self.rate))
            if arrived < min(len(data), self.min_burst):
                return start + min(len(data), self.min_burst) / self.rate
            sent = self._write(data[:arrived])
            self.busy_until = start + sent / self.rate
            if sent < len(data):
                self._requeue(ready_t, data[sent:])
                if sent < arrived:
                    return now + 0.001
                continue
            self._pop()
        return None

    def _pop(self) -> None:
        _, data = self.queue.popleft()
        self.queued_bytes -= len(data)

    def _requeue(self, ready_t: float, rest: bytes) -> None:
        _, data = self.queue.popleft()
        self.queued_bytes -= len(data) - len(rest)
        self.queue.appendleft((ready_t, rest))

    def _write(self, data: bytes) -> int:
        try:
            return os.write(self.dst, data)
        except BlockingIOError:
            return 0


def _open_pty() -> tuple[int, int, str]:
    master, slave = os.openpty()
    _set_raw(slave)
    os.set_blocking(master, False)
    return master, slave, os.ttyname(slave)


class VirtualSerialLine:
    """A null-modem cable between the owner (end A) and a peer (end B) that opens ``peer_path``.

    ``baud`` with ``paced=True`` limits each direction to baud/10 bytes per second; ``faults_a_to_b`` and
    ``faults_b_to_a`` inject faults per direction. ``fault_schedule`` adds time-varying faults on both directions,
    timed by ``fault_clock_s`` (default: wall-clock seconds since the line was made) and seeded with
    ``fault_seed``. ``link_path`` makes a symlink to the peer's end (e.g. ``DIR/veh1``), removed again on close.
    """

    # A transmit queue of this many bytes per direction before the relay stops reading and the writer's own
    # kernel buffer fills: a UART's buffer, so an over-eager sender is held back instead of queueing forever.
    UART_BUFFER_BYTES = 4096

    def __init__(
        self,
        *,
        baud: int = 921600,
        paced: bool = False,
        faults_a_to_b: LineFaults = NO_FAULTS,
        faults_b_to_a: LineFaults = NO_FAULTS,
        link_path: str | os.PathLike[str] | None = None,
        fault_schedule: Sequence[FaultPhase] = (),
        fault_clock_s: Callable[[], float] | None = None,
        fault_seed: Sequence[int] = (0,),
    ) -> None:
        self.baud = baud
        self.fault_schedule = checked_schedule(fault_schedule)
        made_at = time.monotonic()
        self._fault_clock_s = fault_clock_s or (lambda: time.monotonic() - made_at)
        self.paced = paced
        self._fds: list[int] = []
        self._stop = threading.Event()
        self._hang_up_lock = threading.Lock()
        self._relay: threading.Thread | None = None
        self._directions: list[_Direction] = []
        self.hung_up = False
        self._owner_end: SerialEnd | None = None
        self.link_path = Path(link_path) if link_path is not None else None

        m_b, s_b, self.peer_path = _open_pty()
        self._fds += [m_b, s_b]  # the slave stays open here, so the cable survives the peer closing and reopening
        hang_ups = [f.hang_up_after_s for f in (faults_a_to_b, faults_b_to_a) if f.hang_up_after_s is not None]
        hang_up_after = min(hang_ups) if hang_ups else None
        self._hang_up_at = None if hang_up_after is None else time.monotonic() + hang_up_after

        needs_relay = (paced or faults_a_to_b.alters_bytes or faults_b_to_a.alters_bytes or hang_up_after is not None
                       or bool(self.fault_schedule))  # fmt: skip
        if needs_relay:
            m_a, s_a, self.owner_path = _open_pty()
            self._fds += [m_a, s_a]
            rate = bytes_per_second(baud) if paced else None
            self._directions = [
                _Direction(m_a, m_b, rate, faults_a_to_b, 0, self.fault_schedule, fault_seed),
                _Direction(m_b, m_a, rate, faults_b_to_a, 1, self.fault_schedule, fault_seed),
            ]
            self._masters = [m_a, m_b]
            self._relay = threading.Thread(target=self._run_relay, name=f"relay {self.peer_path}", daemon=True)
            self._relay.start()
        else:
            self.owner_path = None
            self._masters = [m_b]
        if self.link_path is not None:
            if self.link_path.is_symlink() or self.link_path.exists():
                self.link_path.unlink()
            self.link_path.parent.mkdir(parents=True, exist_ok=True)
            self.link_path.symlink_to(self.peer_path)

    @property
    def fault_counters(self) -> tuple[FaultCounters, FaultCounters]:
        """Counters of the A->B and B->A directions (zeros on a direct pair)."""
        if not self._directions:
            return FaultCounters(), FaultCounters()
        return self._directions[0].counters, self._directions[1].counters

    def open_owner_end(self) -> SerialEnd:
        """The owner's end: the master fd of a direct pair, or the A tty of a relayed one."""
        if self.owner_path is not None:
            return open_serial_device(self.owner_path, self.baud)
        if self._owner_end is not None:
            raise RuntimeError(f"{self.peer_path}: the owner end of a direct pty pair is already open")
        # The end takes the master fd itself: closing it is what hangs the line up for the peer.
        fd = self._masters.pop()
        self._fds.remove(fd)
        self._owner_end = SerialEnd(fd, f"{self.peer_path} (master)")
        return self._owner_end

    def hang_up(self) -> None:
        """Pull the cable: both ends see a hang-up."""
        self.hung_up = True
        self._stop.set()
        if self._relay is not None and self._relay is not threading.current_thread():
            self._relay.join(timeout=2.0)
        with self._hang_up_lock:  # the relay's own injected hang-up may race a close() from the owner
            for fd in self._masters:
                _close_quietly(fd)
                self._fds.remove(fd)
            self._masters = []
        if self._owner_end is not None:
            self._owner_end.close()

    def close(self) -> None:
        self.hang_up()
        for fd in self._fds:
            _close_quietly(fd)
        self._fds = []
        if self.link_path is not None and self.link_path.is_symlink():
            self.link_path.unlink()

    def __enter__(self) -> VirtualSerialLine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _run_relay(self) -> None:
        dirs = self._directions
        while not self._stop.is_set():
            now = time.monotonic()
            if self._hang_up_at is not None and now >= self._hang_up_at:
                threading.Thread(target=self.hang_up, daemon=True).start()
                return
            wake: float | None = None
            for d in dirs:
                t = d.pump(now)
                if t is not None and (wake is None or t < wake):
                    wake = t
            readers = [d.src for d in dirs if d.queued_bytes < self.UART_BUFFER_BYTES]
            timeout = 0.1 if wake is None else max(0.0, wake - time.monotonic())
            if self._hang_up_at is not None:
                timeout = min(timeout, max(0.0, self._hang_up_at - time.monotonic()))
            try:
                ready, _, _ = select.select(readers, [], [], timeout)
            except (OSError, ValueError):
                return  # the fds were closed under us: the line is being hung up
            now = time.monotonic()
            fault_t_s = self._fault_clock_s() if self.fault_schedule and ready else -math.inf
            for d in dirs:
                if d.src in ready:
                    try:
                        data = os.read(d.src, _READ_CHUNK)
                    except BlockingIOError:
                        continue
                    except OSError:
                        return
                    d.accept(data, now, fault_t_s)


def _close_quietly(fd: int) -> None:
    with contextlib.suppress(OSError):
        os.close(fd)
