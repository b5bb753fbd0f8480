"""The HIL link layer both the FCC and the plant import: serial lines, MAVLink framing, the HIL contract,
lockstep and link statistics; and the MAVLink policy (``hil_bridge.mavlink_policy``) that the gcs library shares
with the FCC. It imports none of ``fcc``, ``plant``, ``gcs``, ``ruav_sim`` (docs/architecture.md)."""

from hil_bridge.contract import ActuatorCommand, GpsFix, ObstacleScan, SensorSample, TrafficReport, decode
from hil_bridge.endpoint import LinkStats, MavEndpoint
from hil_bridge.lockstep import HilClock, LockstepServer, StepReport
from hil_bridge.serial_line import (
    DeviceError,
    LineFaults,
    LinkClosed,
    SerialEnd,
    VirtualSerialLine,
    bytes_per_second,
    open_serial_device,
)

__all__ = [
    "ActuatorCommand",
    "DeviceError",
    "GpsFix",
    "HilClock",
    "LineFaults",
    "LinkClosed",
    "LinkStats",
    "LockstepServer",
    "MavEndpoint",
    "ObstacleScan",
    "SensorSample",
    "SerialEnd",
    "StepReport",
    "TrafficReport",
    "VirtualSerialLine",
    "bytes_per_second",
    "decode",
    "open_serial_device",
]
