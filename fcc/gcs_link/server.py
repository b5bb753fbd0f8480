"""The FCC's MAVLink endpoint for ground stations: links, telemetry, commands, parameters, the mission protocol.

Every link (``udpout:HOST:PORT``, ``udpin:HOST:PORT``, a serial device ``/dev/ttyUSB0:57600``) sees the same
vehicle: telemetry goes to all of them, a reply to the link its request came on. Messages addressed to another
system are ignored. Everything here runs on the wall clock (stream rates, protocol timeouts, GCS loss), as a GCS
does; the time fields sent are simulated time.

A UDP datagram is parsed on its own: the start of a frame cut off at its end is dropped rather than joined to the
next datagram (which would swallow a good message after a bad one), and a ``udpin`` link answers only peers that
sent it at least one valid message, so a stray sender gets no telemetry. With signing on (``signing``), what is
rejected for its signature is counted apart from other bad data; both sums go out in SYS_STATUS.errors_comm.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from fcc.commander import CommandResult, FlightMode
from fcc.core import FlightComputer
from fcc.gcs_link import telemetry
from fcc.gcs_link.mission_protocol import MissionProtocol, Partner, Plan
from fcc.gcs_link.persist import BackgroundWriter
from fcc.gcs_link.signing import LinkSigning
from fcc.mission.items import FENCE, MISSION, RALLY
from fcc.params import ParamError
from fcc.severity import Severity
from hil_bridge import mavlink_policy  # MAVLink 2, the dialect
from hil_bridge.geo import GeoPoint

M = mavlink
COMPONENT_ID = M.MAV_COMP_ID_AUTOPILOT1
FORCE_DISARM_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2: disarm even in flight
CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)  # fmt: skip
RETRANSMISSION_WINDOW_S = 3.0  # a COMMAND_LONG with confirmation > 0 this soon after the same one is a repeat
MAX_DATAGRAMS_PER_POLL = 1000  # bounded: a flood must not starve the control loop
TLOG_FLUSH_EVERY_S = 1.0
MAV_RESULT_OF = {
    CommandResult.ACCEPTED: M.MAV_RESULT_ACCEPTED,
    CommandResult.DENIED: M.MAV_RESULT_DENIED,
    CommandResult.TEMPORARILY_REJECTED: M.MAV_RESULT_TEMPORARILY_REJECTED,
}
MAV_SEVERITY_OF = {
    Severity.EMERGENCY: M.MAV_SEVERITY_EMERGENCY, Severity.ALERT: M.MAV_SEVERITY_ALERT,
    Severity.CRITICAL: M.MAV_SEVERITY_CRITICAL, Severity.ERROR: M.MAV_SEVERITY_ERROR,
    Severity.WARNING: M.MAV_SEVERITY_WARNING, Severity.NOTICE: M.MAV_SEVERITY_NOTICE,
    Severity.INFO: M.MAV_SEVERITY_INFO, Severity.DEBUG: M.MAV_SEVERITY_DEBUG,
}  # fmt: skip


class TlogWriter:
    """A telemetry log as MAVProxy writes it: each frame preceded by its big-endian 64-bit time in microseconds.

    The two low bits of the time carry the link's index (mod 4), as MAVProxy marks its links; pymavlink's tlog
    reader hands them back as ``msg._link``.
    """

    def __init__(self, path: Path) -> None:
        self._f = open(path, "ab")  # noqa: SIM115 - kept open for the process's life
        self._last_flush_s = 0.0

    def write(self, msgbuf: bytes, now_s: float, link: int = 0) -> None:
        usec = (int(now_s * 1e6) & ~3) | (link & 3)
        self._f.write(struct.pack(">Q", usec) + msgbuf)

    def maybe_flush(self, now_s: float) -> None:
        if now_s - self._last_flush_s >= TLOG_FLUSH_EVERY_S:
            self._last_flush_s = now_s
            self._f.flush()

    def close(self) -> None:
        self._f.close()


@dataclass
class GcsCounters:
    received: int = 0
    ignored_other_system: int = 0
    bad_data: int = 0
    signature_rejected: int = 0  # unsigned or badly signed while signing is on (HEARTBEAT, RADIO_STATUS excepted)
    commands: int = 0
    commands_repeated: int = 0


@dataclass
class _CommandRecord:
    key: tuple
    result: int
    at_s: float


@dataclass
class GcsServer:
    fc: FlightComputer
    urls: Sequence[str]
    sysid: int = 1
    tlog_path: Path | None = None
    params_path: Path | None = None
    signing: LinkSigning | None = None
    counters: GcsCounters = field(default_factory=GcsCounters)

    def __post_init__(self) -> None:
        self.links = [self._open(url) for url in self.urls]
        self.writer = BackgroundWriter()  # the parameter file and the signing timestamps: off the control loop
        self._write_errors_told = 0
        if self.signing is not None:
            self.signing.writer = self.writer
            for i, link in enumerate(self.links):
                self.signing.attach(link, link_id=i)
        self.rates = [telemetry.StreamRates() for _ in self.links]
        self.missions = MissionProtocol(on_plan_changed=self._plan_changed)
        self.tlog = TlogWriter(self.tlog_path) if self.tlog_path is not None else None
        self.fence: Plan = Plan()
        self.rally: Plan = Plan()
        self.hil_ok = True
        self._last_gcs_heartbeat_s: float | None = None
        self._gcs_lost = False
        self._recent_commands: dict[tuple[int, int, int], _CommandRecord] = {}

    def _open(self, url: str) -> mavutil.mavfile:
        device, baud = url, 57600
        if not url.startswith(("udp", "tcp")) and ":" in url.rsplit("/", 1)[-1]:
            device, _, b = url.rpartition(":")
            baud = int(b)
        conn = mavlink_policy.mavlink_connection(device, baud=baud, source_system=self.sysid,
                                                 source_component=COMPONENT_ID, autoreconnect=True)
        conn.mav.robust_parsing = True
        return conn

    def filenos(self) -> list[int]:
        return [link.fd for link in self.links if link.fd is not None]

    # --- receiving ------------------------------------------------------------------------------------------
    def poll(self, now_s: float | None = None) -> None:
        """Handle everything the links hold now."""
        now = time.monotonic() if now_s is None else now_s
        for i, link in enumerate(self.links):
            if isinstance(link, mavutil.mavudp):
                self._poll_udp(i, link, now)
                continue
            for _ in range(1000):  # bounded: a flood must not starve the control loop
                try:
                    m = link.recv_msg()
                except (OSError, mavutil.mavlink.MAVError):
                    self.counters.bad_data += 1
                    break
                if m is None:
                    break
                self._handle(i, m, now)

    def _poll_udp(self, i: int, link: mavutil.mavudp, now: float) -> None:
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            try:
                data, addr = link.port.recvfrom(mavutil.UDP_MAX_PACKET_LEN)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionRefusedError:
                continue  # an ICMP "port unreachable" for an earlier send: the GCS is not listening yet
            except OSError:
                self.counters.bad_data += 1
                return
            good = False
            for m in _parse_datagram(link.mav, data):
                kind = m.get_type()
                good = good or not (kind == "BAD_DATA" or kind.startswith("UNKNOWN"))
                self._handle(i, m, now)
            if good and link.udp_server:  # answer this peer from now on (mavudp.write sends to its clients)
                link.clients.add(addr)
                link.clients_last_alive[addr] = time.time()

    def _handle(self, link: int, m: mavlink.MAVLink_message, now: float) -> None:
        kind = m.get_type()
        if kind == "BAD_DATA":
            if self.signing is not None and getattr(m, "reason", "") == "Invalid signature":
                self.counters.signature_rejected += 1
            else:
                self.counters.bad_data += 1
            return
        if kind.startswith("UNKNOWN"):
            self.counters.bad_data += 1
            return
        self.counters.received += 1
        if self.tlog is not None:
            self.tlog.write(m.get_msgbuf(), time.time(), link)
        target = getattr(m, "target_system", 0)
        if target not in (0, self.sysid):
            self.counters.ignored_other_system += 1
            return
        sender = Partner(link, m.get_srcSystem(), m.get_srcComponent())
        if kind == "HEARTBEAT":
            if m.type == M.MAV_TYPE_GCS:
                self._last_gcs_heartbeat_s = now
                if self._gcs_lost:
                    self._gcs_lost = False
                    self.fc.commander.say("GCS link regained")
            return
        if kind.startswith("MISSION_") and kind not in ("MISSION_SET_CURRENT",):
            for reply in self.missions.handle(m, sender, now):
                self._send_to(reply.to.link, reply.message)
            return
        if kind == "MISSION_SET_CURRENT":
            if self.fc.commander.set_current(m.seq) is CommandResult.ACCEPTED:
                self._send_to(link, telemetry.mission_current(self.fc))
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(link, sender, m, now)
        elif kind == "PARAM_REQUEST_LIST":
            for index in range(len(self.fc.params)):
                self._send_to(link, self._param_value(self.fc.params.name_at(index)))
        elif kind == "PARAM_REQUEST_READ":
            self._param_read(link, m)
        elif kind == "PARAM_SET":
            self._param_set(link, m)
        elif kind == "REQUEST_DATA_STREAM":
            ids = telemetry.DATA_STREAMS.get(m.req_stream_id, ())
            for msg_id in ids:
                rate = m.req_message_rate
                self.rates[link].set_interval(msg_id, (1.0 / rate) if (m.start_stop and rate > 0) else 0.0)

    # --- commands -------------------------------------------------------------------------------------------
    def _command(self, link: int, sender: Partner, m: mavlink.MAVLink_message, now: float) -> None:
        self.counters.commands += 1
        is_int = m.get_type() == "COMMAND_INT"
        params = (m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z) if is_int else (
            m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)  # fmt: skip
        key = (sender.sysid, sender.compid, m.command)
        confirmation = 0 if is_int else m.confirmation
        rec = self._recent_commands.get(key)
        if (confirmation > 0 and rec is not None and now - rec.at_s < RETRANSMISSION_WINDOW_S
                and rec.key == _param_key(params)):  # fmt: skip
            self.counters.commands_repeated += 1  # our ACK was lost: answer again, do not act twice
            result = rec.result
        else:
            result = self._execute(link, m.command, params, is_int, getattr(m, "frame", 0))
            self._recent_commands[key] = _CommandRecord(_param_key(params), result, now)
        ack = M.MAVLink_command_ack_message(m.command, result, 0, 0, sender.sysid, sender.compid)
        self._send_to(link, ack)

    def _execute(self, link: int, command: int, p: tuple, is_int: bool, frame: int) -> int:
        """The MAV_RESULT of one command: the endpoint's own, or the commander's result mapped."""
        result = self._dispatch(link, command, p, is_int, frame)
        return MAV_RESULT_OF[result] if isinstance(result, CommandResult) else result

    def _dispatch(self, link: int, command: int, p: tuple, is_int: bool, frame: int) -> CommandResult | int:
        fc, cmd = self.fc, self.fc.commander
        if command == M.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] == 1.0:
                return fc.arm()
            if p[0] == 0.0:
                return cmd.disarm(force=p[1] == FORCE_DISARM_MAGIC)
            return M.MAV_RESULT_DENIED
        if command == M.MAV_CMD_NAV_TAKEOFF:
            return cmd.takeoff(p[6])
        if command == M.MAV_CMD_NAV_LAND:
            return cmd.set_mode(FlightMode.LAND)
        if command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return cmd.set_mode(FlightMode.RTL)
        if command == M.MAV_CMD_MISSION_START:
            first = int(p[0]) if math.isfinite(p[0]) and p[0] > 0 else None
            return cmd.start_mission(first)
        if command == M.MAV_CMD_DO_SET_MODE:
            if not (math.isfinite(p[0]) and math.isfinite(p[1])):  # int(inf) raises (tools/mavfuzz.py found it)
                return M.MAV_RESULT_DENIED
            if not (int(p[0]) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
                return M.MAV_RESULT_DENIED
            try:
                mode = FlightMode(int(p[1]))
            except ValueError:
                return M.MAV_RESULT_DENIED
            return cmd.set_mode(mode)
        if command == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            return cmd.set_current(int(p[0])) if math.isfinite(p[0]) else M.MAV_RESULT_DENIED
        if command == M.MAV_CMD_DO_CHANGE_SPEED:
            return cmd.change_speed(p[1])
        if command == M.MAV_CMD_DO_REPOSITION:
            return self._reposition(p, is_int)
        if command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_interval(link, p)
        if command == M.MAV_CMD_REQUEST_MESSAGE:
            return self._request_message(link, p[0])
        if command == M.MAV_CMD_GET_HOME_POSITION:
            return self._request_message(link, M.MAVLINK_MSG_ID_HOME_POSITION)
        if command == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            return self._request_message(link, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        return M.MAV_RESULT_UNSUPPORTED

    def _reposition(self, p: tuple, is_int: bool) -> CommandResult | int:
        frame = self.fc.estimator.frame
        if frame is None:
            return M.MAV_RESULT_TEMPORARILY_REJECTED
        lat = p[4] * 1e-7 if is_int else p[4]
        lon = p[5] * 1e-7 if is_int else p[5]
        if not (math.isfinite(lat) and math.isfinite(lon) and -90 <= lat <= 90 and -180 <= lon <= 180):
            return M.MAV_RESULT_DENIED
        n, e, _ = frame.to_ned(GeoPoint(lat, lon, frame.home.alt_msl_m))
        down = None
        if math.isfinite(p[6]):
            home_d = self.fc.commander.home_ned_m[2] if self.fc.commander.home_ned_m else 0.0
            down = home_d - p[6]  # altitude relative to home, as MAVProxy and QGC's "go to" send it
        return self.fc.commander.reposition(n, e, down)

    def _set_interval(self, link: int, p: tuple) -> int:
        msg_id, interval_us = p[0], p[1]
        if not (math.isfinite(msg_id) and math.isfinite(interval_us)) or int(msg_id) not in M.mavlink_map:
            return M.MAV_RESULT_DENIED
        if interval_us < -1:
            return M.MAV_RESULT_DENIED
        if telemetry.build(int(msg_id), self.fc) is None and int(msg_id) not in telemetry.DEFAULT_INTERVALS_S:
            return M.MAV_RESULT_UNSUPPORTED
        self.rates[link].set_interval(int(msg_id), None if interval_us == 0 else (
            -1.0 if interval_us == -1 else interval_us * 1e-6))  # fmt: skip
        return M.MAV_RESULT_ACCEPTED

    def _request_message(self, link: int, msg_id: float) -> int:
        if not math.isfinite(msg_id):
            return M.MAV_RESULT_DENIED
        mid = int(msg_id)
        if mid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            msg = self._autopilot_version()
        elif mid == M.MAVLINK_MSG_ID_MESSAGE_INTERVAL:
            return M.MAV_RESULT_DENIED
        else:
            msg = telemetry.build(mid, self.fc, self.hil_ok,
                                  errors_comm=self.counters.bad_data + self.counters.signature_rejected)
        if msg is None:
            return M.MAV_RESULT_UNSUPPORTED if mid not in telemetry.DEFAULT_INTERVALS_S else \
                M.MAV_RESULT_TEMPORARILY_REJECTED
        self._send_to(link, msg)
        return M.MAV_RESULT_ACCEPTED

    def _autopilot_version(self) -> mavlink.MAVLink_autopilot_version_message:
        uid = self.sysid
        return M.MAVLink_autopilot_version_message(CAPABILITIES, 0x00010000, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0,
                                                   0, uid)  # fmt: skip

    # --- parameters -----------------------------------------------------------------------------------------
    def _param_value(self, name: str) -> mavlink.MAVLink_param_value_message:
        r = self.fc.params
        spec = r.spec(name)
        ptype = M.MAV_PARAM_TYPE_INT32 if spec.integer else M.MAV_PARAM_TYPE_REAL32
        return M.MAVLink_param_value_message(name.encode(), r.get(name), ptype, len(r), r.index_of(name))

    def _param_read(self, link: int, m: mavlink.MAVLink_message) -> None:
        r = self.fc.params
        try:
            name = r.name_at(m.param_index) if m.param_index >= 0 else _param_name(m.param_id)
            self._send_to(link, self._param_value(name))
        except ParamError as exc:
            self._statustext(str(exc), M.MAV_SEVERITY_WARNING, link)

    def _param_set(self, link: int, m: mavlink.MAVLink_message) -> None:
        name = _param_name(m.param_id)
        r = self.fc.params
        if name not in r:
            self._statustext(f"{name}: no such parameter", M.MAV_SEVERITY_WARNING, link)
            return
        try:
            r.set(name, float(m.param_value))
        except ParamError as exc:
            self._statustext(f"Parameter refused: {exc}", M.MAV_SEVERITY_WARNING, link)
        else:
            self.fc.apply_params()
            if self.params_path is not None:
                self.writer.submit(self.params_path, r.file_text())
        self._broadcast(self._param_value(name))  # the stored value, new or old: every GCS stays in step

    # --- sending --------------------------------------------------------------------------------------------
    def _send_to(self, link: int, msg: mavlink.MAVLink_message) -> None:
        conn = self.links[link]
        try:
            conn.mav.send(msg)
        except OSError:
            return  # a GCS that went away: UDP has nobody to tell
        if self.tlog is not None:
            self.tlog.write(msg.get_msgbuf(), time.time(), link)

    def _broadcast(self, msg: mavlink.MAVLink_message) -> None:
        for i in range(len(self.links)):
            self._send_to(i, msg)

    def _statustext(self, text: str, severity: int, link: int | None = None) -> None:
        msg = M.MAVLink_statustext_message(severity, text.encode()[:50])
        if link is None:
            self._broadcast(msg)
        else:
            self._send_to(link, msg)

    def tick(self, now_s: float | None = None) -> None:
        """Telemetry that is due, events, protocol timeouts and the GCS-loss check."""
        now = time.monotonic() if now_s is None else now_s
        fc = self.fc
        errors = self.counters.bad_data + self.counters.signature_rejected
        for i, rates in enumerate(self.rates):
            for msg_id in rates.due(now):
                msg = telemetry.build(msg_id, fc, self.hil_ok, errors_comm=errors)
                if msg is not None:
                    self._send_to(i, msg)
        while fc.commander.events:
            ev = fc.commander.events.popleft()
            self._statustext(ev.text, MAV_SEVERITY_OF[ev.severity])
        while fc.commander.reached:
            self._broadcast(M.MAVLink_mission_item_reached_message(fc.commander.reached.popleft()))
        for reply in self.missions.tick(now):
            self._send_to(reply.to.link, reply.message)
        while self.missions.status_texts:
            self._statustext(self.missions.status_texts.pop(0), M.MAV_SEVERITY_WARNING)
        timeout = fc.params.get("FS_GCS_TIMEOUT_S")
        if (self._last_gcs_heartbeat_s is not None and not self._gcs_lost
                and now - self._last_gcs_heartbeat_s > timeout):  # fmt: skip
            self._gcs_lost = True
            fc.commander.gcs_lost()
        if self.signing is not None:
            self.signing.maybe_save(self.links, now)
        if self.writer.errors != self._write_errors_told:
            self._write_errors_told = self.writer.errors
            self._statustext(f"Not saved: {self.writer.last_error}", M.MAV_SEVERITY_WARNING)
        if self.tlog is not None:
            self.tlog.maybe_flush(now)

    def _plan_changed(self, mission_type: int, plan: Plan) -> None:
        if mission_type == MISSION:
            self.fc.commander.set_mission(plan.items)
        elif mission_type == FENCE:
            self.fence = plan
            self.fc.set_fence(plan.items)
        elif mission_type == RALLY:
            self.rally = plan

    def close(self) -> None:
        if self.signing is not None:
            self.signing.save(self.links)
        self.writer.close()  # what is submitted reaches the disk before the process ends
        for link in self.links:
            link.close()
        if self.tlog is not None:
            self.tlog.close()



def _parse_datagram(mav: mavlink.MAVLink, data: bytes) -> list[mavlink.MAVLink_message]:
    """The messages of one datagram; what is left of a frame cut off at its end comes back as BAD_DATA."""
    out = []
    m = mav.parse_char(data)
    while m is not None:
        out.append(m)
        m = mav.parse_char(b"")
    rest = mav.buf_len()
    if rest > 0:
        out.append(mavlink.MAVLink_bad_data(bytes(mav.buf[mav.buf_index:]), "Truncated frame"))
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = mavlink.HEADER_LEN_V1 + 2
    return out


def _param_name(param_id: bytes | str) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode("ascii", "replace")
    return param_id.rstrip("\x00")


def _param_key(params: tuple) -> tuple:
    # NaN != NaN: compare NaN parameters as equal, so a repeat with NaN params is still a repeat
    return tuple("nan" if isinstance(x, float) and math.isnan(x) else x for x in params)
