"""A structured, seeded MAVLink 2 fuzzer: frames to throw at an FCC's GCS port (UDP) or its HIL line (a pty).

Four kinds of frame, drawn per frame with ``FuzzMix``'s weights:

* well-framed: a message of any type in the dialect the project speaks (pymavlink's ``common``; half of them of the
  port's own types, ``GCS_FOCUS`` or ``HIL_FOCUS``, when given), every field random: integers at their extremes (0,
  the type's minimum and maximum) or uniform over the type; floats NaN, +-inf, +-max, +-min normal, zero, or of
  random magnitude; char arrays random bytes; ``target_system`` the vehicle's own id half the time (so the handlers
  behind it are reached), random ids otherwise; ``command`` a MAV_CMD 70 % of the time; ``param_id`` one of the
  vehicle's names half the time (when given);
* garbage: random bytes, sometimes starting with the MAVLink 2 magic byte;
* truncated: a well-framed message cut short;
* flipped: a well-framed message with a few bits flipped (CRC errors, or worse, a length that lies).

Packing is pymavlink's own (its framing and CRCs); the frames are unsigned. ``python tools/mavfuzz.py --count 5
--seed 1`` prints a few as hex. Used by ``tests/test_fuzz_hil.py`` and ``tools/bench_fuzz.py`` (loaded by path:
tools/ is a scripts folder, not a package).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

INT_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1), "uint8_t": (0, 2**8 - 1), "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1), "int32_t": (-(2**31), 2**31 - 1), "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1), "uint64_t": (0, 2**64 - 1),
}  # fmt: skip
FLOAT_MAX = {"float": 3.4028234663852886e38, "double": sys.float_info.max}
FLOAT_MIN_NORMAL = {"float": 1.1754943508222875e-38, "double": sys.float_info.min}
# Fields that name a recipient: aimed at the vehicle half the time.
TARGET_FIELDS = ("target_system", "target_component")
MAV_CMDS = tuple(sorted(mavlink.enums["MAV_CMD"]))
MESSAGE_CLASSES = tuple(sorted(mavlink.mavlink_map.values(), key=lambda c: c.id))
# What each port's handlers read (fcc/gcs_link/server.py, fcc/node.py): drawn more often, so the handlers behind
# them see thousands of random values, not the ~1/210 of frames a uniform draw would give them.
GCS_FOCUS = tuple(c for c in MESSAGE_CLASSES if c.msgname.startswith(("COMMAND_", "PARAM_", "MISSION_"))
                  or c.msgname in ("HEARTBEAT", "REQUEST_DATA_STREAM", "SET_MODE", "SETUP_SIGNING"))  # fmt: skip
HIL_FOCUS = tuple(c for c in MESSAGE_CLASSES if c.msgname in ("HIL_SENSOR", "HIL_GPS", "OBSTACLE_DISTANCE",
                                                                  "ADSB_VEHICLE", "HEARTBEAT"))  # fmt: skip


@dataclass(frozen=True, slots=True)
class FuzzMix:
    """Weights of the four kinds of frame (normalized when drawn)."""

    well_framed: float = 0.7
    garbage: float = 0.1
    truncated: float = 0.1
    flipped: float = 0.1
    focus_share: float = 0.5  # of well-framed messages, this share from the focus types (if any are given)


class MavFuzzer:
    """Frames for a vehicle of system id ``sysid`` (component ``compid``), reproducible from ``seed``."""

    def __init__(self, seed: int, sysid: int = 1, compid: int = 1, mix: FuzzMix | None = None,
                 focus: tuple[type, ...] = (), param_names: tuple[str, ...] = ()) -> None:  # fmt: skip
        self.rng = np.random.default_rng(seed)
        self.sysid, self.compid = sysid, compid
        m = mix or FuzzMix()
        w = np.array([m.well_framed, m.garbage, m.truncated, m.flipped], float)
        self._kind_p = w / w.sum()
        self.classes = MESSAGE_CLASSES
        self.focus = focus
        self.param_names = param_names  # real names for param_id half the time (range checks reached)
        self._focus_share = m.focus_share if focus else 0.0
        self._mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.kinds = {"well_framed": 0, "garbage": 0, "truncated": 0, "flipped": 0}
        self.pack_failures = 0  # values pymavlink refused to pack (then a fresh draw is made)

    # --- frames -----------------------------------------------------------------------------------------------
    def frames(self, count: int) -> Iterator[bytes]:
        for _ in range(count):
            yield self.frame()

    def frame(self) -> bytes:
        kind = ("well_framed", "garbage", "truncated", "flipped")[int(self.rng.choice(4, p=self._kind_p))]
        self.kinds[kind] += 1
        if kind == "garbage":
            return self.garbage()
        data = self.well_framed()
        if kind == "truncated":
            return data[: int(self.rng.integers(1, len(data)))]
        if kind == "flipped":
            buf = bytearray(data)
            for _ in range(int(self.rng.integers(1, 4))):
                buf[int(self.rng.integers(len(buf)))] ^= 1 << int(self.rng.integers(8))
            return bytes(buf)
        return data

    def garbage(self) -> bytes:
        data = self.rng.bytes(int(self.rng.integers(1, 300)))
        return bytes([mavlink.PROTOCOL_MARKER_V2]) + data[1:] if self.rng.random() < 0.5 else data

    def well_framed(self, cls: type | None = None) -> bytes:
        """One message of ``cls`` (random type if None), random fields, packed by pymavlink."""
        for _ in range(20):
            pool = self.focus if self.rng.random() < self._focus_share else self.classes
            c = cls or pool[int(self.rng.integers(len(pool)))]
            try:
                msg = self.message(c)
                self._mav.srcSystem = int(self.rng.integers(256))
                self._mav.srcComponent = int(self.rng.integers(256))
                self._mav.seq = int(self.rng.integers(256))
                return bytes(msg.pack(self._mav))
            except (struct.error, OverflowError, ValueError, TypeError):
                self.pack_failures += 1
        raise RuntimeError(f"could not pack a {cls}")

    def message(self, cls: type) -> mavlink.MAVLink_message:
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        values = [self._value(name, ftype, lengths.get(name, 0)) for name, ftype in
                  zip(cls.fieldnames, cls.fieldtypes, strict=True)]  # fmt: skip
        return cls(*values)

    # --- values -----------------------------------------------------------------------------------------------
    def _value(self, name: str, ftype: str, length: int) -> object:
        if name == "param_id" and self.param_names and self.rng.random() < 0.5:
            return self.param_names[int(self.rng.integers(len(self.param_names)))].encode()
        if ftype == "char":
            return self.rng.bytes(int(self.rng.integers(0, max(length, 1) + 1)))
        if length:
            return [self._scalar(name, ftype) for _ in range(length)]
        return self._scalar(name, ftype)

    def _scalar(self, name: str, ftype: str) -> int | float:
        r = self.rng
        if name in TARGET_FIELDS and r.random() < 0.5:
            return self.sysid if name == "target_system" else (self.compid if r.random() < 0.5 else 0)
        if name == "command" and r.random() < 0.7:  # a MAV_CMD the vehicle may act on
            return MAV_CMDS[int(r.integers(len(MAV_CMDS)))]
        if ftype in FLOAT_MAX:
            choice = int(r.integers(9))
            big, tiny = FLOAT_MAX[ftype], FLOAT_MIN_NORMAL[ftype]
            return (math.nan, math.inf, -math.inf, big, -big, tiny, 0.0,
                    float(r.normal() * 10.0 ** r.integers(-3, 6)), float(r.uniform(-1.0, 1.0)))[choice]  # fmt: skip
        lo, hi = INT_RANGES[ftype]
        choice = int(r.integers(5))
        if choice == 0:
            return lo
        if choice == 1:
            return hi
        if choice == 2:
            return 0
        if choice == 3:
            return int(r.integers(0, 8))  # small values: enum entries, indices, booleans
        return int(r.integers(lo, hi, endpoint=True, dtype=np.uint64 if ftype == "uint64_t" else np.int64))


# --- targets: a live FCC process, probed through the gcs library ----------------------------------------------
LOOPBACK = "127.0.0.1"
PROBE_TIMEOUT_S = 1.0  # "answers within 1 s": a liveness timeout, not a performance figure
PROBE_TRIES = 3


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


@dataclass(frozen=True, slots=True)
class Snapshot:
    """What the FCC keeps that an attacker would want to change."""

    custom_mode: int
    armed: bool
    mission: tuple
    fence: tuple
    params: tuple[tuple[str, float], ...]


@dataclass
class FuzzReport:
    port: str
    signing: bool
    sent: int = 0
    batches: int = 0
    crashes: int = 0  # the FCC process died
    hangs: int = 0  # a batch after which the FCC did not answer within PROBE_TIMEOUT_S (PROBE_TRIES tries)
    state_changes: int = 0  # batches after which the snapshot differed from the first (signing on: goal 0)
    non_finite_estimates: int = 0
    params_out_of_range: int = 0
    steps_unanswered: int = 0  # HIL port: lockstep steps without an answer (their sample lost to a fuzz frame)
    elapsed_s: float = 0.0
    fcc_summary: str = ""  # ruav-fcc's own line at exit (its counters of what it received and refused)
    problems: list[str] = field(default_factory=list)

    def line(self) -> str:
        rate = self.sent / self.elapsed_s if self.elapsed_s > 0 else 0.0
        return (f"{self.port} signing {'on' if self.signing else 'off'}: {self.sent} frames in {self.elapsed_s:.1f} s "
                f"({rate:.0f}/s), {self.batches} batches; crashes {self.crashes}, hangs {self.hangs}, state changes "
                f"{self.state_changes}, non-finite estimates {self.non_finite_estimates}, parameters out of range "
                f"{self.params_out_of_range}")  # fmt: skip


class FccUnderFuzz:
    """An ruav-fcc process on ``hil_path``, its GCS links: one for the gcs library (signed when a key is given)
    and one UDP port the fuzz goes to (``fuzz_addr``)."""

    def __init__(self, tmp: Path, hil_path: Path, signing_key: bytes | None) -> None:
        import gcs  # the gcs library (it sets MAVLink 2 before pymavlink.mavutil loads)

        self.gcs_port, self.fuzz_port = free_udp_port(), free_udp_port()
        args = [sys.executable, "-m", "fcc", "--hil", str(hil_path), "--gcs", f"udpout:{LOOPBACK}:{self.gcs_port}",
                "--gcs", f"udpin:{LOOPBACK}:{self.fuzz_port}", "--params", str(tmp / "fcc.params")]  # fmt: skip
        if signing_key is not None:
            key_file = tmp / "signing.key"
            key_file.write_text(signing_key.hex())
            args += ["--signing-key", str(key_file)]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.link = gcs.connect(f"udpin:{LOOPBACK}:{self.gcs_port}", signing_key=signing_key)
        self.vehicle = gcs.wait_vehicle(self.link, 1, timeout_s=30.0)
        self.fuzz_addr = (LOOPBACK, self.fuzz_port)
        self.specs = {spec.name: spec for spec in _param_specs()}

    def alive(self) -> bool:
        return self.proc.poll() is None

    def probe(self) -> bool:
        """PARAM_REQUEST_READ of one parameter, answered by PARAM_VALUE within PROBE_TIMEOUT_S."""
        from pymavlink.dialects.v20 import common as m

        t = self.vehicle.target
        with self.link.subscribe_types(["PARAM_VALUE"], 1) as sub:
            for _ in range(PROBE_TRIES):
                self.link.send(m.MAVLink_param_request_read_message(t.sysid, t.compid, b"NAV_SPEED_M_S", -1))
                deadline = time.monotonic() + PROBE_TIMEOUT_S
                while (left := deadline - time.monotonic()) > 0:
                    msg = sub.get(left)
                    if msg is not None and _param_name(msg.param_id) == "NAV_SPEED_M_S":
                        return True
        return False

    def params(self, timeout_s: float = 10.0) -> dict[str, float]:
        """Every parameter, by PARAM_REQUEST_LIST (missing ones read one by one)."""
        from pymavlink.dialects.v20 import common as m

        t = self.vehicle.target
        got: dict[str, float] = {}
        with self.link.subscribe_types(["PARAM_VALUE"], 1) as sub:
            self.link.send(m.MAVLink_param_request_list_message(t.sysid, t.compid))
            deadline = time.monotonic() + timeout_s
            while len(got) < len(self.specs) and (left := deadline - time.monotonic()) > 0:
                msg = sub.get(min(left, 1.0))
                if msg is None:
                    for name in set(self.specs) - set(got):
                        self.link.send(m.MAVLink_param_request_read_message(t.sysid, t.compid, name.encode(), -1))
                    continue
                got[_param_name(msg.param_id)] = msg.param_value  # PARAM_ENCODE_C_CAST: ints cast
        return got

    def estimate_finite(self) -> bool:
        from pymavlink.dialects.v20 import common as m

        ack = self.vehicle.request_message(m.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
        pos = self.vehicle.latest("LOCAL_POSITION_NED")
        att = self.vehicle.latest("ATTITUDE")
        if ack.result != m.MAV_RESULT_ACCEPTED or pos is None:
            return True  # no estimate yet is not a non-finite one
        values = [pos.x, pos.y, pos.z, pos.vx, pos.vy, pos.vz]
        if att is not None:
            values += [att.roll, att.pitch, att.yaw]
        return all(math.isfinite(v) for v in values)

    def snapshot(self, params: dict[str, float] | None = None) -> Snapshot:
        from gcs.items import MissionType

        hb = self.vehicle.latest("HEARTBEAT")
        v = self.vehicle
        params = self.params() if params is None else params
        return Snapshot(hb.custom_mode, v.state.armed, self._download(MissionType.MISSION),
                        self._download(MissionType.FENCE), tuple(sorted(params.items())))  # fmt: skip

    def _download(self, mission_type: int) -> tuple | str:
        """The plan; or, when the vehicle refuses (busy with a transfer an unsigned fuzz frame began, which the
        mission protocol lets time out), the refusal's text, which the comparison then shows as a change."""
        from gcs.errors import GcsError

        try:
            return self.vehicle.download(mission_type)
        except GcsError as exc:
            return f"refused: {exc}"

    def out_of_range(self, params: dict[str, float]) -> list[str]:
        bad = []
        for name, value in params.items():
            spec = self.specs.get(name)
            if spec is None or not (math.isfinite(value) and spec.min <= value <= spec.max):
                bad.append(f"{name}={value}")
        return bad

    def close(self) -> tuple[str, str]:
        """Stop it; its (stdout, stderr)."""
        self.link.close()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.communicate()


def _param_specs() -> tuple:
    from fcc.fcc_params import SPECS

    return SPECS


def _param_name(raw: bytes | str) -> str:
    text = raw.decode(errors="replace") if isinstance(raw, bytes) else raw
    return text.split("\0", 1)[0]


class PlantProcess:
    """ruav-plant with one vehicle, in lockstep: the FCC has a live estimate while its GCS port is fuzzed."""

    def __init__(self, tmp: Path) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "plant", "--pty-dir", str(tmp), "--vehicles", "1"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
        self.hil_path = tmp / "veh1"
        deadline = time.monotonic() + 30.0
        while not self.hil_path.exists():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("the plant never made its pty")
            time.sleep(0.05)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


class InlinePlant:
    """The plant's side of the HIL line in this process (its Simulation, in lockstep, on a thread), so fuzz frames
    can be written into the FCC's sensor stream between steps (``feed``: up to ``per_step`` frames a step)."""

    def __init__(self, tmp: Path, seed: int = 0, per_step: int = 10) -> None:
        from hil_bridge.endpoint import MavEndpoint
        from hil_bridge.lockstep import LockstepServer
        from hil_bridge.serial_line import VirtualSerialLine
        from plant.scenario import default_scenario
        from plant.simulation import Simulation

        self.hil_path = tmp / "veh1"
        self.line = VirtualSerialLine(link_path=self.hil_path)
        self.end = self.line.open_owner_end()
        self.sim = Simulation(default_scenario(1), seed=seed)
        # A fuzz frame cut short swallows the sample after it (the parser takes its bytes for the rest): such a
        # step goes unanswered, counted, and the plant moves on after a short wait (it is not a hang).
        self.server = LockstepServer({1: MavEndpoint(self.end, 1, 1)}, answer_timeout_s=0.05)
        self.per_step = per_step
        self.unanswered = 0
        self._pending: deque[bytes] = deque()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="inline plant", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            for _ in range(min(self.per_step, len(self._pending))):
                self.end.write(self._pending.popleft())
            report = self.server.step(self.sim.time_usec, self.sim.outputs(), wait=True)
            if self.server.connected and 1 not in report.answers:
                self.unanswered += 1
            self.sim.run_step(dict(report.answers))
            if not self.server.connected:
                time.sleep(0.004)

    def feed(self, frames: Iterator[bytes]) -> None:
        """Queue frames for the stream and wait until they are written."""
        self._pending.extend(frames)
        while self._pending and self._thread.is_alive():
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.end.close()
        self.line.close()


def fuzz_campaign(port: str, count: int, seed: int, tmp: Path, *, signing: bool, batch: int = 2000,
                  log: Callable[[str], None] | None = None) -> FuzzReport:  # fmt: skip
    """``count`` fuzz frames at the FCC's ``port`` ("gcs": its UDP GCS port; "hil": its HIL line), in batches;
    after each, the FCC is asked for its state through the gcs library (docs/reliability.md)."""
    if port not in ("gcs", "hil"):
        raise ValueError(f"port must be 'gcs' or 'hil', not {port!r}")
    key = bytes(range(32)) if signing else None
    report = FuzzReport(port, signing)
    plant = PlantProcess(tmp) if port == "gcs" else InlinePlant(tmp, seed)
    fcc: FccUnderFuzz | None = None
    try:
        fcc = FccUnderFuzz(tmp, plant.hil_path, key)
        _settle(fcc)
        _load_plan(fcc)
        before = fcc.snapshot()
        fz = MavFuzzer(seed, focus=GCS_FOCUS if port == "gcs" else HIL_FOCUS, param_names=tuple(fcc.specs))
        t0 = time.monotonic()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        while report.sent < count:
            n = min(batch, count - report.sent)
            if isinstance(plant, InlinePlant):
                plant.feed(fz.frames(n))
            else:
                for i, data in enumerate(fz.frames(n)):
                    sock.sendto(data, fcc.fuzz_addr)
                    if i % 100 == 99:
                        time.sleep(0.002)  # UDP has no flow control: let the FCC read, not the kernel drop
            report.sent += n
            report.batches += 1
            report.elapsed_s = time.monotonic() - t0
            _check(fcc, report, before)
            if log is not None:
                log(report.line())
            if report.crashes:
                break
        report.elapsed_s = time.monotonic() - t0
        if isinstance(plant, InlinePlant):
            report.steps_unanswered = plant.unanswered
        sock.close()
    finally:
        out, err = fcc.close() if fcc is not None else ("", "")
        plant.close()
        report.fcc_summary = out.strip().splitlines()[-1] if out.strip() else ""
        if "Traceback" in err:
            report.problems.append(err[-2000:])
    return report


def _settle(fcc: FccUnderFuzz) -> None:
    """Until the FCC has a local position (its estimator running on the plant's sensors)."""
    deadline = time.monotonic() + 60.0
    while fcc.vehicle.latest("LOCAL_POSITION_NED") is None:
        if time.monotonic() > deadline:
            raise RuntimeError("the FCC never had an estimate")
        time.sleep(0.1)


def _load_plan(fcc: FccUnderFuzz) -> None:
    from gcs import items as it

    lat, lon = 47.397742, 8.545594  # the plant's default home
    fcc.vehicle.upload_mission((it.takeoff(6.0), it.waypoint(lat + 1e-4, lon, 6.0), it.land(lat, lon)))
    fcc.vehicle.upload_fence((it.fence_circle(lat + 1e-3, lon + 1e-3, 3.0, inclusion=False),))


def _check(fcc: FccUnderFuzz, report: FuzzReport, before: Snapshot) -> None:
    if not fcc.alive():
        report.crashes += 1
        report.problems.append(f"the FCC died (exit {fcc.proc.returncode})")
        return
    if not fcc.probe():
        report.hangs += 1
        report.problems.append(f"no answer within {PROBE_TIMEOUT_S} s after {report.sent} frames")
        return
    if not fcc.estimate_finite():
        report.non_finite_estimates += 1
    params = fcc.params()
    bad = fcc.out_of_range(params)
    report.params_out_of_range += len(bad)
    if bad:
        report.problems.append(f"parameters out of range: {bad}")
    # Unsigned GCS fuzz may change the state legitimately (it can arm, set modes and parameters): counted always,
    # a problem only where nothing may change (signing on, or the HIL line, which carries no commands).
    now = fcc.snapshot(params)
    if now != before:
        report.state_changes += 1
        if report.signing or report.port == "hil":
            report.problems.append(f"state changed after {report.sent} frames: {_diff(before, now)}")


def _diff(a: Snapshot, b: Snapshot) -> str:
    out = []
    for name in ("custom_mode", "armed", "mission", "fence"):
        if getattr(a, name) != getattr(b, name):
            out.append(f"{name} {getattr(a, name)} -> {getattr(b, name)}")
    pa, pb = dict(a.params), dict(b.params)
    out += [f"{k} {pa.get(k)} -> {pb.get(k)}" for k in sorted(set(pa) | set(pb)) if pa.get(k) != pb.get(k)]
    return "; ".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--count", type=int, default=5)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    fz = MavFuzzer(args.seed)
    for data in fz.frames(args.count):
        print(data.hex())
    print(f"kinds {fz.kinds}; {len(fz.classes)} message types in the dialect", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
