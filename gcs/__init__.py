"""``gcs``: a MAVLink 2 ground-station library and the ``ruav-gcs`` command line (docs/gcs.md).

    import gcs
    with gcs.connect("udpin:127.0.0.1:14550") as link:
        v = gcs.wait_vehicle(link, 1)
        v.upload_plan(gcs.read_plan_file(Path("mission.plan")))
        v.arm(); v.takeoff(10.0); v.start_mission()

Standard protocols only (mission, command, telemetry, signing), so any MAVLink vehicle will do; pymavlink does the
framing (``mavutil`` connections, ``mavwp`` for QGC WPL files).
"""

from hil_bridge import mavlink_policy  # noqa: F401, I001 - first: it sets MAVLink 2 before pymavlink.mavutil is imported

from gcs.commands import CommandAck  # noqa: E402
from gcs.errors import (  # noqa: E402
    CommandError,
    CommandTimeoutError,
    GcsError,
    LinkError,
    MissionClearError,
    MissionDownloadError,
    MissionError,
    MissionTimeoutError,
    MissionUploadError,
    NoVehicleError,
    PlanFileError,
    WaitTimeoutError,
)
from gcs.files import (  # noqa: E402
    Plan,
    PlannedHome,
    read_plan_file,
    read_qgc_plan,
    read_wpl,
    write_plan_file,
    write_qgc_plan,
    write_wpl,
)
from gcs.items import MissionItem, MissionType  # noqa: E402
from gcs.link import Link, connect  # noqa: E402
from gcs.mission import Timeouts  # noqa: E402
from gcs.signing import SigningKeyError  # noqa: E402
from gcs.telemetry import MissionProgress, Position, StatusText, VehicleState  # noqa: E402
from gcs.vehicle import Vehicle, wait_vehicle, wait_vehicles  # noqa: E402

__all__ = [
    "CommandAck", "CommandError", "CommandTimeoutError", "GcsError", "Link", "LinkError", "MissionClearError",
    "MissionDownloadError", "MissionError", "MissionItem", "MissionProgress", "MissionTimeoutError", "MissionType",
    "MissionUploadError", "NoVehicleError", "Plan", "PlanFileError", "PlannedHome", "Position", "SigningKeyError",
    "StatusText", "Timeouts", "Vehicle", "VehicleState", "WaitTimeoutError", "connect", "read_plan_file",
    "read_qgc_plan", "read_wpl", "wait_vehicle", "wait_vehicles", "write_plan_file", "write_qgc_plan", "write_wpl",
]
