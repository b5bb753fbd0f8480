"""``ruav-gcs``: upload, download and clear plans, fly a mission, show a vehicle's status (docs/cli.md, docs/gcs.md).

    ruav-gcs --connect udpin:127.0.0.1:14550 upload mission.plan
    ruav-gcs --connect udpin:127.0.0.1:14550 download back.plan
    ruav-gcs --connect udpin:127.0.0.1:14550 clear --type fence
    ruav-gcs --connect udpin:127.0.0.1:14550 fly mission.waypoints
    ruav-gcs --connect udpin:127.0.0.1:14550 status

Files: QGroundControl ``.plan`` (mission, geofence, rally points) or QGC WPL 110 (a mission), told apart by their
content when read and by the name (``.plan`` or not) when written. Errors are one line on stderr and exit
status 1 (2 for a bad command line), never a traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from gcs.errors import GcsError, NoVehicleError, WaitTimeoutError, enum_name, mission_type_name
from gcs.files import Plan, PlannedHome, read_plan_file, write_plan_file
from gcs.items import MissionItem, MissionType
from gcs.link import DEFAULT_URL, Link, connect
from gcs.telemetry import VehicleState
from gcs.vehicle import Vehicle, wait_vehicle
from hil_bridge.mavlink_policy import RELATIVE_ALT_FRAMES

M = mavlink
PROG = "ruav-gcs"
TYPES = {"mission": MissionType.MISSION, "fence": MissionType.FENCE, "rally": MissionType.RALLY,
         "all": MissionType.ALL}  # fmt: skip
ARM_TIMEOUT_S = 60.0
TAKEOFF_TIMEOUT_S = 120.0
DEFAULT_TAKEOFF_ALT_M = 10.0
COMPLETE_HOLD_S = 2.0  # mission complete and still flying this long: return to launch
EARTH_RADIUS_M = 6_371_000.0


def _out(text: str) -> None:
    print(text, flush=True)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument("--connect", default=DEFAULT_URL, metavar="URL",
                   help=f"where the vehicle is (default {DEFAULT_URL}): udpin:H:P, udpout:H:P, tcp:H:P, "
                        "/dev/ttyUSB0:57600")  # fmt: skip
    p.add_argument("--sysid", type=int, help="the vehicle's system id (default: the only vehicle heard)")
    p.add_argument("--signing-key", type=Path, metavar="FILE",
                   help="MAVLink 2 signing key: 32 raw bytes, 64 hex digits or a passphrase")
    p.add_argument("--source-system", type=int, default=255, help="our system id (default 255)")
    p.add_argument("--wait-s", type=float, default=10.0, help="how long to wait for the vehicle (default 10)")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    up = sub.add_parser("upload", help="upload a .plan (mission, fence, rally) or a QGC WPL mission")
    up.add_argument("file", type=Path)
    down = sub.add_parser("download", help="download into a .plan (all plans) or a QGC WPL file (one plan)")
    down.add_argument("file", type=Path)
    down.add_argument("--type", choices=["mission", "fence", "rally"], default=None,
                      help="for a WPL file: which plan (default mission)")
    clear = sub.add_parser("clear", help="remove plans from the vehicle")
    clear.add_argument("--type", choices=list(TYPES), default="all", help="which plan (default all)")
    fly = sub.add_parser("fly", help="upload, arm, take off, fly the mission, wait until landed and disarmed")
    fly.add_argument("file", type=Path)
    fly.add_argument("--takeoff-alt-m", type=float, default=None,
                     help="take-off height above home (default: the mission's first take-off item, else 10)")
    fly.add_argument("--timeout-s", type=float, default=3600.0, help="give up after this long (default 3600)")
    sub.add_parser("status", help="the vehicle's mode, arming, position, GPS and mission state")
    return p.parse_args(argv)


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def _plan_summary(plan: Plan) -> str:
    parts = [_count(len(plan.mission), "mission item")]
    if plan.fence is not None:
        parts.append(_count(len(plan.fence), "fence item"))
    if plan.rally is not None:
        parts.append(_count(len(plan.rally), "rally point"))
    return ", ".join(parts)


def _progress_printer(label: str):
    shown = {"pct": -1}

    def progress(done: int, total: int) -> None:
        if total >= 20 and sys.stdout.isatty():
            pct = 100 * done // total
            if pct // 10 != shown["pct"] // 10:
                shown["pct"] = pct
                print(f"\r{label}: {done}/{total}", end="" if done < total else "\n", flush=True)

    return progress


def cmd_upload(v: Vehicle, args: argparse.Namespace) -> int:
    plan = read_plan_file(args.file)
    v.upload_plan(plan, progress=_progress_printer("upload"))
    _out(f"uploaded {_plan_summary(plan)} to vehicle {v.sysid}")
    return 0


def cmd_download(v: Vehicle, args: argparse.Namespace) -> int:
    path: Path = args.file
    if path.suffix.lower() == ".plan":
        if args.type is not None:
            raise GcsError("a .plan holds all three plans: --type is for QGC WPL files")
        plan = v.download_plan()
        home = v.state.home  # the vehicle's home (HOME_POSITION), when it has sent it, is the planned home
        if home is not None:
            plan = Plan(plan.mission, plan.fence, plan.rally, PlannedHome(home.lat_deg, home.lon_deg, home.alt_msl_m))
    else:
        mtype = TYPES[args.type or "mission"]
        plan = Plan(v.download(mtype, progress=_progress_printer("download")))
    write_plan_file(path, plan)
    _out(f"downloaded {_plan_summary(plan)} from vehicle {v.sysid} into {path}")
    return 0


def cmd_clear(v: Vehicle, args: argparse.Namespace) -> int:
    v.clear(TYPES[args.type])
    _out(f"cleared {mission_type_name(TYPES[args.type])} on vehicle {v.sysid}")
    return 0


def _takeoff_alt(mission: Sequence[MissionItem], given: float | None) -> float:
    if given is not None:
        return given
    rel = RELATIVE_ALT_FRAMES
    for it in mission:
        if it.command == M.MAV_CMD_NAV_TAKEOFF and it.frame in rel and it.z > 0:
            return it.z
        if it.is_global and it.frame in rel and it.z > 0:
            return it.z
    return DEFAULT_TAKEOFF_ALT_M


def _distance_m(a_lat: float, a_lon: float, b_lat: float, b_lon: float) -> float:
    dn = math.radians(b_lat - a_lat) * EARTH_RADIUS_M
    de = math.radians(b_lon - a_lon) * EARTH_RADIUS_M * math.cos(math.radians(a_lat))
    return math.hypot(dn, de)


class _Flight:
    """What `fly` prints and sums up, from the vehicle's messages (times from the vehicle's clock)."""

    def __init__(self, v: Vehicle, mission: Sequence[MissionItem]) -> None:
        self.v = v
        self.mission = mission
        self.reached: list[int] = []
        self.path_m = 0.0
        self.max_alt_m = -math.inf
        self.flying = False  # from the take-off command on
        self.first_ms: int | None = None
        self.last_ms: int | None = None
        self._last_pos: tuple[float, float] | None = None
        self._last_mode = ""
        self._last_current: int | None = None

    def on_message(self, m: mavlink.MAVLink_message) -> None:
        kind = m.get_type()
        if kind == "STATUSTEXT":
            text = m.text.decode("utf-8", "replace") if isinstance(m.text, bytes) else m.text
            _out(f"  vehicle: {text}")
        elif kind == "MISSION_ITEM_REACHED":
            if m.seq not in self.reached:
                self.reached.append(m.seq)
            name = self.mission[m.seq].command_name if 0 <= m.seq < len(self.mission) else "?"
            _out(f"  reached item {m.seq + 1}/{len(self.mission)} ({name})")
        elif kind == "MISSION_CURRENT":
            if m.seq != self._last_current and self._last_current is not None:
                _out(f"  current item {m.seq + 1}/{len(self.mission)}")
            self._last_current = m.seq
        elif kind == "GLOBAL_POSITION_INT" and self.flying:
            lat, lon = m.lat * 1e-7, m.lon * 1e-7
            if self._last_pos is not None:
                self.path_m += _distance_m(*self._last_pos, lat, lon)
            self._last_pos = (lat, lon)
            self.max_alt_m = max(self.max_alt_m, m.relative_alt * 1e-3)
            self.first_ms = m.time_boot_ms if self.first_ms is None else self.first_ms
            self.last_ms = m.time_boot_ms
        elif kind == "HEARTBEAT":
            state = self.v.state
            if state.mode_name != self._last_mode:
                self._last_mode = state.mode_name
                _out(f"  mode {state.mode_name}{'' if state.armed else ' (disarmed)'}")

    @property
    def duration_s(self) -> float:
        if self.first_ms is None or self.last_ms is None:
            return 0.0
        return ((self.last_ms - self.first_ms) % 2**32) * 1e-3


FAST_STREAMS = (M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, M.MAVLINK_MSG_ID_MISSION_CURRENT)


def cmd_fly(v: Vehicle, args: argparse.Namespace) -> int:
    plan = read_plan_file(args.file)
    if not plan.mission:
        raise GcsError(f"{args.file}: the mission is empty: nothing to fly")
    v.upload_plan(plan, progress=_progress_printer("upload"))
    _out(f"uploaded {_plan_summary(plan)} to vehicle {v.sysid}")
    for msg_id in FAST_STREAMS:  # state changes sooner than once a second (a vehicle may refuse: no matter)
        v.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 200_000, retries=1)
    deadline = time.monotonic() + args.timeout_s
    flight = _Flight(v, plan.mission)
    types = ["STATUSTEXT", "MISSION_ITEM_REACHED", "MISSION_CURRENT", "GLOBAL_POSITION_INT", "HEARTBEAT"]
    with v.messages(types) as sub:

        def pump(until: float) -> None:
            while (left := until - time.monotonic()) > 0:
                m = sub.get(min(left, 0.2))
                if m is not None:
                    flight.on_message(m)

        _arm(v, pump)
        alt = _takeoff_alt(plan.mission, args.takeoff_alt_m)
        _out(f"armed; taking off to {alt:.1f} m")
        v.takeoff(alt)
        flight.flying = True
        beats = v.state.heartbeats  # heartbeats after an ACK tell the state after the command
        t_end = time.monotonic() + TAKEOFF_TIMEOUT_S
        while not _at_height(v.state, alt):
            if time.monotonic() > t_end:
                raise WaitTimeoutError(f"vehicle {v.sysid} did not reach {alt:.1f} m within {TAKEOFF_TIMEOUT_S:g} s")
            s = v.state
            if s.heartbeats > beats and not s.armed:
                raise GcsError(f"vehicle {v.sysid} disarmed during take-off")
            pump(time.monotonic() + 0.1)
        v.start_mission()
        beats = v.state.heartbeats
        _out(f"mission started ({_count(len(plan.mission), 'item')})")
        complete_since: float | None = None
        rtl_sent = False
        while True:
            pump(time.monotonic() + 0.1)
            s = v.state
            if s.heartbeats > beats and not s.armed and s.in_air is not True:
                break  # a vehicle disarms once landed: this heartbeat is from after the mission started
            if time.monotonic() > deadline:
                raise WaitTimeoutError(f"vehicle {v.sysid} still flying after {args.timeout_s:g} s")
            landing = s.mode_name in ("RTL", "LAND") or s.landed_state == M.MAV_LANDED_STATE_LANDING
            if s.mission.complete and s.armed and s.heartbeats > beats and not landing and not rtl_sent:
                complete_since = complete_since or time.monotonic()
                if time.monotonic() - complete_since >= COMPLETE_HOLD_S:
                    _out("mission complete with the vehicle in the air: returning to launch")
                    v.return_to_launch()
                    rtl_sent = True
            else:
                complete_since = None
        pump(time.monotonic() + 0.3)  # the last messages (the landing's STATUSTEXT)
        _summary(v, flight)
    for msg_id in FAST_STREAMS:
        v.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 0, retries=1)  # back to the vehicle's default
    return 0


def _arm(v: Vehicle, pump) -> None:
    end = time.monotonic() + ARM_TIMEOUT_S
    told = False
    while True:
        ack = v.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if ack.accepted:
            return  # take off at once: a vehicle left armed and idle disarms by itself
        if ack.result not in (M.MAV_RESULT_DENIED, M.MAV_RESULT_TEMPORARILY_REJECTED) or time.monotonic() > end:
            raise GcsError(f"vehicle {v.sysid} refused to arm: {ack.result_name}")
        if not told:
            _out("waiting until the vehicle can be armed")
            told = True
        pump(time.monotonic() + 1.0)


def _at_height(s: VehicleState, alt_m: float) -> bool:
    return s.position is not None and s.position.relative_alt_m >= alt_m - max(1.0, 0.1 * alt_m)


def _summary(v: Vehicle, flight: _Flight) -> None:
    s = v.state
    n = len(flight.mission)
    home_d = ""
    if s.position is not None and s.home is not None:
        home_d = f", {_distance_m(s.home.lat_deg, s.home.lon_deg, s.position.lat_deg, s.position.lon_deg):.1f} m " \
                 "from home"  # fmt: skip
    max_alt = f", max {flight.max_alt_m:.1f} m above home" if math.isfinite(flight.max_alt_m) else ""
    _out(f"flight complete: {len(flight.reached)}/{n} items reached, {flight.duration_s:.1f} s flying, "
         f"{flight.path_m:.0f} m flown{max_alt}; landed{home_d} and disarmed")  # fmt: skip


STATUS_MESSAGES = (M.MAVLINK_MSG_ID_SYS_STATUS, M.MAVLINK_MSG_ID_GPS_RAW_INT, M.MAVLINK_MSG_ID_HOME_POSITION,
                   M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, M.MAVLINK_MSG_ID_MISSION_CURRENT,
                   M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)  # fmt: skip
STATUS_WAIT_S = 0.5


def cmd_status(link: Link, args: argparse.Namespace) -> int:
    if args.sysid is not None:
        vehicles = [wait_vehicle(link, args.sysid, args.wait_s)]
    else:
        end = time.monotonic() + args.wait_s
        while not link.vehicles():
            if time.monotonic() > end:
                raise NoVehicleError(f"no vehicle heard on {link.url} within {args.wait_s:g} s")
            time.sleep(0.05)
        vehicles = [Vehicle(link, s) for s in sorted(link.vehicles())]
    for v in vehicles:  # what is sent slowly, asked for now (a vehicle that does not answer is fine)
        for msg_id in STATUS_MESSAGES:
            v.link.send(M.MAVLink_command_long_message(v.sysid, v.compid, M.MAV_CMD_REQUEST_MESSAGE, 0, msg_id,
                                                       0, 0, 0, 0, 0, 0))  # fmt: skip
    time.sleep(STATUS_WAIT_S)
    for v in vehicles:
        for line in status_lines(v.state):
            _out(line)
    return 0


def status_lines(s: VehicleState) -> list[str]:
    vtype = enum_name("MAV_TYPE", s.vehicle_type).removeprefix("MAV_TYPE_")
    ap = enum_name("MAV_AUTOPILOT", s.autopilot).removeprefix("MAV_AUTOPILOT_")
    sysstat = enum_name("MAV_STATE", s.system_status).removeprefix("MAV_STATE_")
    armed = "armed" if s.armed else "disarmed"
    lines = [f"vehicle {s.sysid} (component {s.compid}): {vtype}, autopilot {ap}, "
             f"heartbeat {s.heartbeat_age_s:.1f} s ago",
             f"  mode {s.mode_name}, {armed}, {sysstat}, {s.landed_state_name}"]  # fmt: skip
    p = s.position
    if p is not None:
        hdg = f", heading {p.heading_deg:.0f} deg" if p.heading_deg is not None else ""
        lines.append(f"  position {p.lat_deg:.7f}, {p.lon_deg:.7f}, {p.alt_msl_m:.1f} m AMSL, "
                     f"{p.relative_alt_m:.1f} m above home, {p.ground_speed_m_s:.1f} m/s{hdg}")  # fmt: skip
    else:
        lines.append("  position unknown")
    if s.gps is not None:
        fix = enum_name("GPS_FIX_TYPE", s.gps.fix_type).removeprefix("GPS_FIX_TYPE_")
        lines.append(f"  GPS {fix}, {s.gps.satellites_visible} satellites")
    if s.home is not None:
        lines.append(f"  home {s.home.lat_deg:.7f}, {s.home.lon_deg:.7f}, {s.home.alt_msl_m:.1f} m AMSL")
    mp = s.mission
    if mp.total is not None:
        state = enum_name("MISSION_STATE", mp.state).removeprefix("MISSION_STATE_").lower() \
            if mp.state is not None else "?"  # fmt: skip
        at = f"item {(mp.current_seq or 0) + 1} of {mp.total}" if mp.total else "no mission"
        lines.append(f"  mission: {at}, {state}")
    for t in s.status_texts[-3:]:
        lines.append(f"  said: {t.text}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        link = connect(args.connect, source_system=args.source_system, signing_key=args.signing_key)
    except GcsError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 1
    try:
        if args.command == "status":
            return cmd_status(link, args)
        v = wait_vehicle(link, args.sysid, args.wait_s)
        handler = {"upload": cmd_upload, "download": cmd_download, "clear": cmd_clear, "fly": cmd_fly}
        return handler[args.command](v, args)
    except GcsError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    finally:
        link.close()


if __name__ == "__main__":
    sys.exit(main())
