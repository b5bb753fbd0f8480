"""``ruav-fcc``: the flight control computer as a process (docs/fcc.md, docs/cli.md).

It opens the HIL device (a pty end or a real tty) and nothing else of the plant; each HIL_SENSOR is one control
cycle, answered at once with HIL_ACTUATOR_CONTROLS stamped with the sample's time; HIL_GPS feeds the estimator.
A HEARTBEAT goes to the plant every wall-clock second. GCS links (``--gcs``, repeatable) get telemetry and are
served commands, parameters and the mission protocol. SIGINT/SIGTERM stop it with a one-line summary.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import select
import signal
import sys
import tempfile
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from fcc.commander import Severity
from fcc.control.kernels import control_step
from fcc.core import FlightComputer, exercise_kernels
from fcc.estimation.kernels import imu_step
from fcc.fcc_params import make_registry
from fcc.gcs_link.server import COMPONENT_ID, GcsServer
from fcc.gcs_link.signing import LinkSigning, SigningKeyError
from fcc.params import ParamError
from hil_bridge.contract import SensorSample
from hil_bridge.endpoint import MavEndpoint
from hil_bridge.realtime_sched import apply_realtime_priority, realtime_priority_problem
from hil_bridge.runtime import prepare_hot_loop
from hil_bridge.serial_line import DeviceError, LinkClosed, open_serial_device

DEFAULT_GCS = "udpout:127.0.0.1:14550"  # where QGroundControl listens
HIL_SILENT_S = 1.0  # no HIL_SENSOR for this long (wall clock): the HIL link is reported unhealthy
HOUSEKEEPING_EVERY_S = 0.005  # telemetry, events, protocol timeouts, heartbeats: checked this often (wall clock)
HIL_REOPEN_EVERY_S = 1.0  # a hung-up HIL device is tried again this often


class FccNode:
    def __init__(self, fc: FlightComputer, hil: MavEndpoint, gcs: GcsServer,
                 reopen_hil: Callable[[], MavEndpoint] | None = None,
                 realtime_priority: int | None = None) -> None:  # fmt: skip
        self.fc = fc
        self.hil = hil
        self.gcs = gcs
        # A hung-up HIL line (the plant died) is reopened every HIL_REOPEN_EVERY_S with this, while the GCS links
        # are served on: a new plant on the same path resynchronises through its reset bit.
        self.reopen_hil = reopen_hil
        self.hil_open = True
        self.hil_hang_ups = 0
        self._next_reopen_s = 0.0
        self.stop_requested = False
        self._last_hil_s = time.monotonic()
        self._next_heartbeat_s = 0.0
        self._next_housekeeping_s = 0.0
        self.hil_silences = 0
        self.sensor_late = 0  # HIL_SENSOR samples handled when a newer one was already waiting (the FCC was behind)
        self._cpu_at_arm_s: float | None = None  # CPU time when first armed: the summary's cost of the flight
        self.cycle_times_s: deque[float] = deque(maxlen=100_000)  # control-cycle compute times, for the summary
        self.requested_priority = realtime_priority  # SCHED_FIFO for the cycle loop (hil_bridge.realtime_sched)
        self.realtime_priority: int | None = None  # what was obtained (None: normal priority)

    def request_stop(self, *_: object) -> None:
        self.stop_requested = True

    def run(self, duration_s: float | None = None) -> None:
        prepare_hot_loop()
        if self.requested_priority is not None:  # here, not at start-up: see hil_bridge.realtime_sched
            outcome = apply_realtime_priority(self.requested_priority)
            self.realtime_priority = outcome.priority
            if outcome.warning is not None:
                print(f"ruav-fcc: {outcome.warning}", file=sys.stderr, flush=True)
        end = None if duration_s is None else time.monotonic() + duration_s
        while not self.stop_requested and (end is None or time.monotonic() < end):
            hil_fd = self.hil.fileno() if self.hil_open else None
            fds = [*([hil_fd] if hil_fd is not None else []), *self.gcs.filenos()]
            ready, _, _ = select.select(fds, [], [], 0.02)
            now = time.monotonic()
            try:
                if hil_fd in ready:
                    self._hil_messages(now)
                if self.hil_open:
                    self._heartbeat_to_plant(now)
            except LinkClosed as exc:
                self._hil_closed(exc, now)
            if len(ready) > (hil_fd in ready):
                self.gcs.poll(now)
            if not self.hil_open:
                self._try_reopen(now)
            if now >= self._next_housekeeping_s:  # not on every sample: at thousands a second it would cost
                self._next_housekeeping_s = now + HOUSEKEEPING_EVERY_S
                self._housekeeping(now)

    def _hil_closed(self, exc: LinkClosed, now: float) -> None:
        if self.reopen_hil is None:
            raise exc
        self.hil_open = False
        self.hil_hang_ups += 1
        self._next_reopen_s = now + HIL_REOPEN_EVERY_S
        print(f"ruav-fcc: HIL link closed ({exc}); reopening every {HIL_REOPEN_EVERY_S:g} s", file=sys.stderr,
              flush=True)  # fmt: skip

    def _try_reopen(self, now: float) -> None:
        if self.reopen_hil is None or now < self._next_reopen_s:
            return
        self._next_reopen_s = now + HIL_REOPEN_EVERY_S
        try:
            self.hil = self.reopen_hil()
        except DeviceError:
            return
        self.hil_open = True
        print(f"ruav-fcc: HIL link reopened ({self.hil.name})", file=sys.stderr, flush=True)

    def _hil_messages(self, now: float) -> None:
        fc = self.fc
        values = self.hil.poll_values()
        pending = 0
        for value in values:  # a loop, not sum() over a generator: this runs every sample
            if isinstance(value, SensorSample):
                pending += 1
        for value in values:
            if isinstance(value, SensorSample):
                pending -= 1
                self.sensor_late += pending > 0  # a newer sample is already waiting: we are behind
                # Sensors back after a silence, in simulated time too (a lockstep plant held up by a busy machine
                # is silent in wall time only: nothing was missed, and the run must not depend on it).
                gap_s = (value.time_usec - fc.time_usec) * 1e-6
                if now - self._last_hil_s > HIL_SILENT_S and gap_s > HIL_SILENT_S and fc.nav is not None:
                    fc.commander.hil_resumed()
                self._last_hil_s = now
                t0 = time.perf_counter()
                answer = fc.on_sensor(value)
                self.cycle_times_s.append(time.perf_counter() - t0)
                if self._cpu_at_arm_s is None and fc.commander.armed:
                    self._cpu_at_arm_s = time.process_time()
                self.hil.send_value(answer)
            else:
                fc.deliver(value)  # GPS, scans, traffic; anything else (a HEARTBEAT) is no input of the FCC's

    def _housekeeping(self, now: float) -> None:
        hil_ok = now - self._last_hil_s <= HIL_SILENT_S
        if self.gcs.hil_ok and not hil_ok:
            self.hil_silences += 1
            self.fc.commander.say("HIL link silent: no sensor data", Severity.CRITICAL)
        self.gcs.hil_ok = hil_ok
        self.gcs.tick(now)

    def _heartbeat_to_plant(self, now: float) -> None:
        if now >= self._next_heartbeat_s:
            self._next_heartbeat_s = now + 1.0
            self.hil.send(mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, mavlink.MAV_STATE_ACTIVE, 3))

    def summary(self) -> str:
        fc, st = self.fc, self.hil.stats
        est = fc.estimator.counters
        cpu = time.process_time()
        flight = 0.0 if self._cpu_at_arm_s is None else cpu - self._cpu_at_arm_s
        times = sorted(self.cycle_times_s)
        cycle = ""
        if times:
            median_us, p99_us = times[len(times) // 2] * 1e6, times[int(len(times) * 0.99)] * 1e6
            cycle = f"cycle median {median_us:.0f} us p99 {p99_us:.0f} us; "
        sched = ""
        if self.requested_priority is not None:
            sched = (f"; SCHED_FIFO priority {self.realtime_priority}" if self.realtime_priority is not None
                     else "; normal priority (SCHED_FIFO refused)")  # fmt: skip
        return (
            f"ruav-fcc: {fc.counters.cycles} cycles, sim {fc.time_usec * 1e-6:.2f} s, {cycle}mode {fc.mode.name}, "
            f"armed {fc.commander.armed}; hil rx {st.frames_rx} tx {st.frames_tx} crc {st.crc_errors} "
            f"gaps {st.seq_gaps}; hang-ups {self.hil_hang_ups}; rejected imu {est.imu_rejected} gps "
            f"{est.gps_rejected} time {est.time_rejected}; divergences {fc.estimator.divergence.counters.resets}; "
            f"gcs rx {self.gcs.counters.received} bad {self.gcs.counters.bad_data}; sensor samples late "
            f"{self.sensor_late} skipped {fc.clock.skipped}; cpu {cpu:.2f} s, "
            f"since armed {flight:.2f} s{sched}"
        )


def warm_up_kernels() -> None:
    """Compile the estimator's and the controller's numba kernels, or load them from numba's cache, now: before the
    HIL line is opened, so the first call of each is not paid in a control cycle (the controller's first one comes
    at arming, in flight time; a compile takes seconds).

    With an empty cache, 16 FCCs started at once would each compile the same kernels (a few CPU seconds each; two
    minutes on a loaded two-core machine): one compiles under a file lock, and the others, waiting on the lock,
    then load what it saved (docs/fcc.md, "Compiled kernels"). A warm cache needs no lock."""
    if all(_in_cache(k) for k in (imu_step, control_step)):
        exercise_kernels()
        return
    with open(Path(tempfile.gettempdir()) / "ruav-fcc-kernels.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            exercise_kernels()
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _in_cache(kernel: object) -> bool:
    """Whether numba's cache has an index for the kernel (numba's own layout; False when that is not known)."""
    try:
        return os.path.exists(kernel._cache._cache_file._index_path)  # type: ignore[attr-defined]
    except AttributeError:
        return False


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="ruav-fcc", description=__doc__.splitlines()[0])
    p.add_argument("--hil", required=True, help="the HIL device: DIR/veh1 from ruav-plant, or a real tty")
    p.add_argument("--baud", type=int, default=921600)
    p.add_argument("--sysid", type=int, default=1, help="MAVLink system id (default 1)")
    p.add_argument("--gcs", action="append", metavar="URL",
                   help=f"a GCS link, repeatable (default {DEFAULT_GCS}); udpout:H:P, udpin:H:P, /dev/tty...:BAUD")
    p.add_argument("--params", type=Path, help="load parameters from this file, and save changes to it")
    p.add_argument("--tlog", type=Path, help="record the GCS links' traffic here (mavlogdump reads it)")
    p.add_argument("--signing-key", type=Path, metavar="FILE",
                   help="MAVLink 2 signing on every GCS link: 32 raw bytes, 64 hex digits or a passphrase; unsigned "
                        "messages bar HEARTBEAT/RADIO_STATUS are dropped; timestamps kept in FILE.timestamps")
    p.add_argument("--hil-reopen", action="store_true",
                   help="when the HIL line hangs up (the plant died), stay up and reopen --hil every second (default: "
                        "exit, which is how ruav-sim's runs end)")
    p.add_argument("--duration-s", type=float, help="stop after this many wall-clock seconds")
    p.add_argument("--realtime-priority", type=int, metavar="PRIO",
                   help="run the control cycles under SCHED_FIFO at this priority, 1..99 (needs root or "
                        "CAP_SYS_NICE; without, a warning and normal priority; docs/scale.md)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if not 1 <= args.sysid <= 250:
        print(f"ruav-fcc: --sysid {args.sysid}: must be 1..250", file=sys.stderr)
        return 2
    if args.realtime_priority is not None and (problem := realtime_priority_problem(args.realtime_priority)):
        print(f"ruav-fcc: --realtime-priority: {problem}", file=sys.stderr)
        return 2
    warm_up_kernels()  # before the HIL line is opened: a compile must not stall a control cycle
    registry = make_registry()
    if args.params is not None and args.params.exists():
        try:
            for warning in registry.load(args.params):
                print(f"ruav-fcc: {warning}", file=sys.stderr)
        except ParamError as exc:
            print(f"ruav-fcc: {exc}", file=sys.stderr)
            return 2
    try:
        line = open_serial_device(args.hil, args.baud)
    except DeviceError as exc:
        print(f"ruav-fcc: {exc}", file=sys.stderr)
        return 2
    signing = None
    if args.signing_key is not None:
        try:
            signing = LinkSigning.from_key_file(args.signing_key)
        except SigningKeyError as exc:
            print(f"ruav-fcc: {exc}", file=sys.stderr)
            line.close()
            return 2
        if signing.load_warning:
            print(f"ruav-fcc: {signing.load_warning}", file=sys.stderr)
    fc = FlightComputer(registry)
    try:
        gcs = GcsServer(fc, args.gcs or [DEFAULT_GCS], sysid=args.sysid, tlog_path=args.tlog,
                        params_path=args.params, signing=signing)  # fmt: skip
    except (OSError, ValueError) as exc:
        print(f"ruav-fcc: cannot open a GCS link: {exc}", file=sys.stderr)
        return 2
    def reopen() -> MavEndpoint:
        return MavEndpoint(open_serial_device(args.hil, args.baud), args.sysid, COMPONENT_ID)

    node = FccNode(fc, MavEndpoint(line, args.sysid, COMPONENT_ID), gcs,
                   reopen_hil=reopen if args.hil_reopen else None,
                   realtime_priority=args.realtime_priority)  # fmt: skip
    signal.signal(signal.SIGINT, node.request_stop)
    signal.signal(signal.SIGTERM, node.request_stop)
    try:
        node.run(args.duration_s)
    except LinkClosed as exc:
        print(f"ruav-fcc: HIL link closed ({exc})", file=sys.stderr)
    finally:
        gcs.close()
        node.hil.close()
    print(node.summary(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
