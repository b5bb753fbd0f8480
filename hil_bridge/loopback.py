"""Stand-ins for each side of the HIL link, for the link demo, the tests and the link bench.

``python -m hil_bridge.loopback answer --device PATH`` is a minimal FCC: it opens a tty, answers every HIL_SENSOR
with a HIL_ACTUATOR_CONTROLS stamped with the sample's time (its channels carry a checksum of the sample, so the
plant side can tell that what came back answers what it sent) and sends a HEARTBEAT each wall-clock second.
It exits 0 on a hang-up, printing one line, and 3 if sensor time ever failed to increase.

``run_lockstep`` is the plant side: it sends synthetic samples in lockstep and checks every answer.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.contract import ActuatorCommand, SensorSample
from hil_bridge.endpoint import LinkStats, MavEndpoint
from hil_bridge.lockstep import HilClock, LockstepServer
from hil_bridge.serial_line import DeviceError, LinkClosed, SerialEnd, open_serial_device

STEP_USEC = 4000  # 250 Hz


def synthetic_sample(step: int) -> SensorSample:
    """A deterministic sample for step ``step``: each field a known function of the step."""
    t = step * 0.004
    return SensorSample(
        time_usec=(step + 1) * STEP_USEC,
        accel_frd_m_s2=(0.1 * math.sin(t), 0.1 * math.cos(t), -9.80665 + 0.01 * (step % 7)),
        gyro_frd_rad_s=(0.01 * (step % 11), -0.02 * (step % 5), 0.003 * (step % 13)),
        mag_frd_gauss=(0.21, 0.01 * (step % 3), 0.43),
        abs_pressure_hpa=1013.25 - 0.001 * (step % 1000),
        pressure_alt_m=0.01 * (step % 1000),
        temperature_degc=15.0,
    )


def answer_for(sample: SensorSample) -> ActuatorCommand:
    """The stand-in FCC's answer: the sample's time and a few of its values echoed on the channels."""
    ax, ay, _ = sample.accel_frd_m_s2
    gx, gy, gz = sample.gyro_frd_rad_s
    return ActuatorCommand(
        time_usec=sample.time_usec,
        lateral_cyclic=ax,
        longitudinal_cyclic=ay,
        tail_pitch=gz,
        collective=gx + gy,
        armed=True,
    )


def answer(device: str, baud: int, sysid: int) -> int:
    """Run the stand-in FCC until the link hangs up. Returns the process exit code."""
    try:
        line = open_serial_device(device, baud)
    except DeviceError as exc:
        print(f"loopback: {exc}", file=sys.stderr)
        return 2
    ep = MavEndpoint(line, sysid, mavlink.MAV_COMP_ID_AUTOPILOT1)
    clock = HilClock()
    answered = 0
    next_heartbeat = 0.0
    try:
        while True:
            now = time.monotonic()
            if now >= next_heartbeat:
                ep.send(_heartbeat())
                next_heartbeat = now + 1.0
            for m in ep.poll(timeout_s=0.2):
                if m.get_type() != "HIL_SENSOR":
                    continue
                sample = SensorSample.from_message(m)
                clock.update(sample.time_usec, reset=sample.reset)
                ep.send_value(answer_for(sample))
                answered += 1
    except LinkClosed as exc:
        print(f"loopback: link closed ({exc}); answered {answered}; {ep.stats.summary()}", file=sys.stderr)
    except KeyboardInterrupt:
        pass
    return 3 if clock.rejected else 0


def _heartbeat() -> mavlink.MAVLink_heartbeat_message:
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
    )


@dataclass(frozen=True, slots=True)
class LockstepResult:
    steps: int
    answered: int
    mismatched: int  # answers whose content did not match the sample they claim to answer
    late_steps: int
    time_strictly_increasing: bool
    wall_s: float
    stats: LinkStats

    @property
    def round_trips_per_s(self) -> float:
        return self.answered / self.wall_s if self.wall_s > 0 else 0.0


def run_lockstep(line: SerialEnd, steps: int, *, answer_timeout_s: float = 1.0, connect_timeout_s: float = 10.0):
    """Drive ``steps`` lockstep steps against a stand-in FCC on the far end of ``line``; check every answer."""
    ep = MavEndpoint(line, 1, mavlink.MAV_COMP_ID_USER1)
    server = LockstepServer({1: ep}, answer_timeout_s=answer_timeout_s)
    # Freewheel, time advancing, until the FCC answers (it may open its end after us and miss the first ones).
    deadline = time.monotonic() + connect_timeout_s
    k = 0
    while not server.connected:
        if time.monotonic() > deadline:
            raise TimeoutError(f"{line.name}: no answer within {connect_timeout_s} s")
        sample = synthetic_sample(k)
        server.step(sample.time_usec, {1: [sample]}, wait=False)
        k += 1
        line.wait_readable(0.02)  # the next step collects what arrives
    answered = mismatched = 0
    last_time = -1
    increasing = True
    t0 = time.perf_counter()
    for step in range(k, k + steps):
        sample = synthetic_sample(step)
        report = server.step(sample.time_usec, {1: [sample]})
        cmd = report.answers.get(1)
        if cmd is None:
            continue
        answered += 1
        if cmd.time_usec <= last_time:
            increasing = False
        last_time = cmd.time_usec
        if not _matches(cmd, answer_for(sample)):
            mismatched += 1
    wall = time.perf_counter() - t0
    return LockstepResult(
        steps, answered, mismatched, server.vehicles[1].late_steps, increasing, wall, ep.stats
    )


def _matches(got: ActuatorCommand, want: ActuatorCommand) -> bool:
    pairs = (
        (got.lateral_cyclic, want.lateral_cyclic),
        (got.longitudinal_cyclic, want.longitudinal_cyclic),
        (got.tail_pitch, want.tail_pitch),
        (got.collective, want.collective),
    )
    # float32 on the wire, twice (sample there, answer back)
    return got.time_usec == want.time_usec and all(math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-6) for a, b in pairs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil_bridge.loopback", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="role", required=True)
    a = sub.add_parser("answer", help="a stand-in FCC answering HIL_SENSOR on a tty")
    a.add_argument("--device", required=True, help="tty path, e.g. DIR/veh1 or /dev/ttyUSB0")
    a.add_argument("--baud", type=int, default=921600)
    a.add_argument("--sysid", type=int, default=1)
    args = parser.parse_args(argv)
    return answer(args.device, args.baud, args.sysid)


if __name__ == "__main__":
    sys.exit(main())
