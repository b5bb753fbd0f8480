"""The library against ruav-fcc's GCS endpoint (GcsServer in-process, no plant) over real UDP on loopback."""

from __future__ import annotations

import math
import random
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

import gcs
from fcc.gcs_link import mission_protocol
from gcs import items as it
from tests.gcs.helpers import LOOPBACK, InProcessVehicle, Relay, free_udp_port, msg_id_of

M = mavlink
MISSION, FENCE, RALLY = gcs.MissionType.MISSION, gcs.MissionType.FENCE, gcs.MissionType.RALLY
LAT, LON = 47.397742, 8.545594


def mission(n: int, alt_m: float = 10.0) -> tuple[gcs.MissionItem, ...]:
    return tuple(it.waypoint(LAT + i * 1e-5, LON + (i % 7) * 1e-5, alt_m + i * 0.1, hold_s=i % 3) for i in range(n))


def stored(veh: InProcessVehicle, mtype: int) -> tuple[gcs.MissionItem, ...]:
    """The vehicle's plan, in the library's terms."""
    return tuple(gcs.MissionItem(i.command, i.frame, i.param1, i.param2, i.param3, i.param4, i.x, i.y, i.z,
                                 bool(i.autocontinue), bool(i.current)) for i in veh.plans[mtype].items)  # fmt: skip


@pytest.fixture
def pair() -> Iterator[tuple[InProcessVehicle, gcs.Link, gcs.Vehicle]]:
    port = free_udp_port()
    with InProcessVehicle([f"udpout:{LOOPBACK}:{port}"]) as veh, gcs.connect(f"udpin:{LOOPBACK}:{port}") as link:
        yield veh, link, gcs.wait_vehicle(link, 1, timeout_s=5)


def test_upload_download_and_clear_each_plan_type(pair) -> None:
    veh, link, v = pair
    assert v.state.mode_name == "STANDBY" and not v.state.armed
    hb = v.latest("HEARTBEAT")
    assert hb is not None and hb.type == M.MAV_TYPE_HELICOPTER and hb.custom_mode == 1
    fence = (*it.fence_polygon([(LAT, LON), (LAT + 1e-3, LON), (LAT, LON + 1e-3)], inclusion=True),
             it.fence_circle(LAT + 2e-4, LON, 3.0, inclusion=False))  # fmt: skip
    rally = (it.rally_point(LAT - 1e-4, LON, 15.0),)
    done: list[tuple[int, int]] = []
    v.upload(mission(20), progress=lambda d, n: done.append((d, n)))
    v.upload_fence(fence)
    v.upload_rally(rally)
    assert done[-1] == (20, 20) and len(done) == 21
    assert stored(veh, MISSION) == mission(20) and stored(veh, FENCE) == fence and stored(veh, RALLY) == rally
    assert v.download() == mission(20) and v.download(FENCE) == fence and v.download(RALLY) == rally
    assert v.download_plan() == gcs.Plan(mission(20), fence, rally)
    v.clear(FENCE)
    assert v.download(FENCE) == () and v.download() == mission(20), "clearing one plan leaves the others"
    v.upload(())
    assert v.download() == (), "an upload of no items clears"
    v.clear()
    assert all(not p.items for p in veh.plans.values())


@pytest.mark.parametrize(
    ("bad", "result"),
    [
        (it.waypoint(LAT, LON, math.nan), M.MAV_MISSION_INVALID_PARAM7),
        (gcs.MissionItem(M.MAV_CMD_DO_SET_SERVO, M.MAV_FRAME_MISSION, 1, 1500), M.MAV_MISSION_UNSUPPORTED),
        (it.waypoint(LAT, LON, 10.0, frame=M.MAV_FRAME_BODY_FRD), M.MAV_MISSION_UNSUPPORTED_FRAME),
        (gcs.MissionItem(M.MAV_CMD_NAV_WAYPOINT, it.REL_ALT_INT, x=950_000_000, z=10), M.MAV_MISSION_INVALID_PARAM5_X),
        (it.waypoint(LAT, LON, 10.0, hold_s=math.inf), M.MAV_MISSION_INVALID_PARAM1),
    ],
)  # fmt: skip
def test_a_refused_item_is_a_typed_error_and_the_old_plan_stays_whole(pair, bad, result) -> None:
    veh, link, v = pair
    v.upload(mission(5))
    with pytest.raises(gcs.MissionUploadError) as exc:
        v.upload((*mission(3, 20.0), bad, *mission(3, 30.0)))
    assert exc.value.result == result and exc.value.seq == 3 and exc.value.mission_type == MISSION
    assert exc.value.result_name == M.enums["MAV_MISSION_RESULT"][result].name in str(exc.value)
    assert stored(veh, MISSION) == mission(5) and v.download() == mission(5), "no half-replaced plan"


def test_too_many_items_and_an_unknown_plan_type(pair) -> None:
    veh, link, v = pair
    v.upload(mission(2))
    with pytest.raises(gcs.MissionUploadError) as exc:
        v.upload(mission(mission_protocol.MAX_ITEMS + 1))
    assert exc.value.result == M.MAV_MISSION_NO_SPACE and exc.value.seq is None
    with pytest.raises(gcs.MissionDownloadError) as exc2:
        v.download(7)
    assert exc2.value.result == M.MAV_MISSION_UNSUPPORTED
    assert v.download() == mission(2)


def test_a_second_gcs_is_denied_while_the_first_uploads() -> None:
    pa, pb = free_udp_port(), free_udp_port()
    with InProcessVehicle([f"udpout:{LOOPBACK}:{pa}", f"udpout:{LOOPBACK}:{pb}"]) as veh, \
            gcs.connect(f"udpin:{LOOPBACK}:{pa}") as a, gcs.connect(f"udpin:{LOOPBACK}:{pb}", source_system=250) as b:
        va, vb = gcs.wait_vehicle(a, 1, timeout_s=5), gcs.wait_vehicle(b, 1, timeout_s=5)
        va.upload(mission(3))
        a.send(M.MAVLink_mission_count_message(1, 1, 4, MISSION))  # A opens an upload, then stalls
        deadline = time.monotonic() + 2
        while veh.server.missions.state != mission_protocol.State.RECEIVING and time.monotonic() < deadline:
            time.sleep(0.01)
        with pytest.raises(gcs.MissionUploadError) as exc:
            vb.upload(mission(2, 50.0))
        assert exc.value.result == M.MAV_MISSION_DENIED and "MAV_MISSION_DENIED" in str(exc.value)
        with pytest.raises(gcs.MissionDownloadError) as exc2:
            vb.download()
        assert exc2.value.result == M.MAV_MISSION_DENIED
        assert stored(veh, MISSION) == mission(3), "the denied GCS changed nothing"
        va.upload(mission(4, 40.0))  # A starts again (the same partner restarts its upload) and finishes
        assert vb.download() == mission(4, 40.0), "B may download once A is done, and sees A's plan"


def test_duplicated_and_out_of_order_items_still_store_the_plan_in_order(pair) -> None:
    veh, link, v = pair
    items = mission(3, 60.0)

    def item(seq: int) -> M.MAVLink_message:
        return items[seq].to_message(seq, 1, 1, MISSION)

    kinds = {"MISSION_REQUEST_INT", "MISSION_ACK"}
    with link.subscribe_types(kinds, 1) as sub:

        def reply(expect: str | None) -> M.MAVLink_message | None:
            m = sub.get(0.5 if expect else 0.1)
            if expect is None:
                assert m is None, f"no answer expected, got {m}"
                return None
            assert m is not None and m.get_type() == expect, m
            return m

        link.send(M.MAVLink_mission_count_message(1, 1, 3, MISSION))
        assert reply("MISSION_REQUEST_INT").seq == 0
        link.send(item(0))
        assert reply("MISSION_REQUEST_INT").seq == 1
        link.send(item(0))
        reply(None)  # a duplicate right after our request crossed it: no second request
        link.send(item(2))
        assert reply("MISSION_REQUEST_INT").seq == 1, "ahead of the sequence: dropped, 1 asked for again"
        time.sleep(mission_protocol.DUPLICATE_REREQUEST_S)
        link.send(item(0))
        assert reply("MISSION_REQUEST_INT").seq == 1, "a late duplicate: our request was lost, ask again"
        link.send(item(1))
        assert reply("MISSION_REQUEST_INT").seq == 2
        link.send(item(2))
        assert reply("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
        link.send(item(2))
        assert reply("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED, "the last item again: our ACK was lost"
    assert stored(veh, MISSION) == items and v.download() == items


def test_20_percent_loss_each_way_100_items_up_and_down() -> None:
    port = free_udp_port()
    with Relay(port, loss=0.2, seed=20240505) as relay, \
            InProcessVehicle([f"udpout:{LOOPBACK}:{relay.vehicle_port}"]) as veh, \
            gcs.connect(f"udpin:{LOOPBACK}:{port}") as link:  # fmt: skip
        # At 20 % each way one exchange in three fails (1 - 0.8^2). The devguide's 5 retries give each item a
        # 0.36^6 = 0.2 % chance of running out (a fifth of 100-item transfers would fail); 12 retries make it 2e-6.
        # The short timeouts only keep the test quick (loopback answers in a millisecond).
        v = gcs.wait_vehicle(link, 1, timeout_s=10)
        v.timeouts = gcs.Timeouts(timeout_s=0.5, item_timeout_s=0.05, retries=12)
        items = mission(100)
        v.upload(items)
        assert stored(veh, MISSION) == items
        assert v.download() == items
        assert min(relay.dropped) > 10, f"the relay dropped {relay.dropped}: the link really was lossy"


def test_unknown_and_refused_commands_are_answered_with_their_result(pair) -> None:
    veh, link, v = pair
    ack = v.command_long(31999, 1, 2, 3)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED and not ack.accepted and ack.attempts == 1
    with pytest.raises(gcs.CommandError) as exc:
        v.command(31999)
    assert exc.value.result == M.MAV_RESULT_UNSUPPORTED and "MAV_RESULT_UNSUPPORTED" in str(exc.value)
    with pytest.raises(gcs.CommandError) as exc2:
        v.arm()  # no sensors, no estimate: the FCC refuses
    assert exc2.value.result == M.MAV_RESULT_DENIED and exc2.value.command_name == "MAV_CMD_COMPONENT_ARM_DISARM"


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan])
def test_a_command_with_non_finite_params_is_denied_and_the_vehicle_answers_on(pair, bad: float) -> None:
    """Commands with inf or NaN where integers are meant (tools/mavfuzz.py found DO_SET_MODE param1 = inf raising
    in int()): each is answered with a result, never an exception; the mode stays."""
    veh, link, v = pair
    mode = veh.fc.commander.mode
    for command in (M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_MISSION_START, M.MAV_CMD_DO_SET_MISSION_CURRENT,
                    M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAV_CMD_COMPONENT_ARM_DISARM,
                    M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_CMD_NAV_TAKEOFF):  # fmt: skip
        for params in ((bad, 4.0), (1.0, bad), (bad,) * 7):
            ack = v.command_long(command, *params)  # some take a non-finite spare param: any result, answered
            assert ack.result is not None, (command, params)
            if command == M.MAV_CMD_DO_SET_MODE:
                assert ack.result == M.MAV_RESULT_DENIED
    assert veh.fc.commander.mode == mode
    assert v.command_long(31999).result == M.MAV_RESULT_UNSUPPORTED, "still answering"


def test_a_retried_command_long_is_answered_again_but_not_executed_twice() -> None:
    """Counts and order only: how many retries a loaded machine needs does not matter, each is answered and none
    is executed again (the replies the vehicle sent are counted at the relay)."""
    port = free_udp_port()
    acks_dropped = []
    versions_sent = [0]
    acks_sent = [0]

    def drop_first_ack(data: bytes, up: bool) -> bool:
        if up and msg_id_of(data) == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            versions_sent[0] += 1
        if up and msg_id_of(data) == M.MAVLINK_MSG_ID_COMMAND_ACK:
            acks_sent[0] += 1  # the vehicle sends a command's reply message before its ACK: counted before it
            if not acks_dropped:
                acks_dropped.append(data)
                return True
        return False

    def requests_sent(relay: Relay) -> list[int]:
        """The confirmation field of each AUTOPILOT_VERSION request that went to the vehicle, in order."""
        out = []
        for d in list(relay.to_vehicle):
            m = M.MAVLink(None).parse_char(bytearray(d))
            if m is not None and m.get_type() == "COMMAND_LONG" and m.param1 == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
                out.append(m.confirmation)
        return out

    def settled(acks: int) -> None:
        """Until the vehicle has answered ``acks`` requests (a bound on waiting, not a pass/fail on speed)."""
        deadline = time.monotonic() + 10
        while acks_sent[0] < acks and time.monotonic() < deadline:
            time.sleep(0.01)

    with Relay(port, drop=drop_first_ack) as relay, \
            InProcessVehicle([f"udpout:{LOOPBACK}:{relay.vehicle_port}"]) as veh, \
            gcs.connect(f"udpin:{LOOPBACK}:{port}") as link:  # fmt: skip
        v = gcs.wait_vehicle(link, 1, timeout_s=5)
        ack = v.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout_s=0.3,
                             retries=10)  # fmt: skip
        assert ack.accepted and ack.attempts >= 2 and acks_dropped, "the first ACK was lost, a retry answered"
        sent = requests_sent(relay)
        assert sent == list(range(ack.attempts)), "each retry carries the confirmation one higher"
        settled(len(sent))
        assert veh.server.counters.commands_repeated == len(sent) - 1, "every retry answered from the record"
        assert versions_sent[0] == 1, "executed once: one AUTOPILOT_VERSION"
        v.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout_s=5.0)
        assert requests_sent(relay)[len(sent)] == 0
        settled(len(sent) + 1)
        assert versions_sent[0] == 2, "a new request (confirmation 0) is executed again"


def test_random_datagrams_are_counted_and_ignored_and_the_sender_gets_nothing() -> None:
    pg, pin = free_udp_port(), free_udp_port()
    with InProcessVehicle([f"udpout:{LOOPBACK}:{pg}", f"udpin:{LOOPBACK}:{pin}"]) as veh, \
            gcs.connect(f"udpin:{LOOPBACK}:{pg}") as link, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as junk:  # fmt: skip
        v = gcs.wait_vehicle(link, 1, timeout_s=5)
        v.upload(mission(10))
        junk.bind((LOOPBACK, 0))
        rng = random.Random(7)
        good = mission(1)[0].to_message(0, 1, 1, MISSION).pack(M.MAVLink(None, 250, 190))
        for i in range(300):
            kind = i % 4
            if kind == 0:  # noise
                data = rng.randbytes(rng.randint(1, 300))
            elif kind == 1:  # a MAVLink 2 start and a random rest
                data = b"\xfd" + rng.randbytes(rng.randint(0, 280))
            elif kind == 2:  # a real frame with one flipped byte (bad CRC)
                b = bytearray(good)
                b[rng.randrange(10, len(b))] ^= 0xFF
                data = bytes(b)
            else:  # a real frame cut short
                data = good[: rng.randrange(1, len(good))]
            junk.sendto(data, (LOOPBACK, pin))
        junk.settimeout(0.5)
        with pytest.raises(TimeoutError):
            junk.recvfrom(1024)  # a udpin link answers only peers that sent a valid message
        assert veh.server.counters.bad_data >= 150, veh.server.counters
        assert stored(veh, MISSION) == mission(10) and v.download() == mission(10), "no plan lost or changed"
        v.upload(mission(12))
        assert v.download() == mission(12), "the endpoint still works"


def test_signing_drops_unsigned_and_wrongly_signed_messages_but_not_heartbeats(tmp_path: Path) -> None:
    key = tmp_path / "key"
    key.write_text("correct horse battery staple\n")
    wrong = tmp_path / "wrong"
    wrong.write_bytes(bytes(range(32)))
    ports = [free_udp_port() for _ in range(3)]
    quick = gcs.Timeouts(timeout_s=0.2, item_timeout_s=0.1, retries=1)
    with InProcessVehicle([f"udpout:{LOOPBACK}:{p}" for p in ports], signing_key=key) as veh, \
            gcs.connect(f"udpin:{LOOPBACK}:{ports[0]}", signing_key=key) as signed, \
            gcs.connect(f"udpin:{LOOPBACK}:{ports[1]}") as unsigned, \
            gcs.connect(f"udpin:{LOOPBACK}:{ports[2]}", signing_key=wrong) as forged:  # fmt: skip
        vs = gcs.wait_vehicle(signed, 1, timeout_s=5)
        vs.upload(mission(5))
        assert vs.download() == mission(5)
        assert vs.command_long(31999).result == M.MAV_RESULT_UNSUPPORTED
        commands_before = veh.server.counters.commands
        for link in (unsigned, forged):
            v = gcs.wait_vehicle(link, 1, timeout_s=5)  # its HEARTBEAT goes through unsigned, so it sees the vehicle
            v.timeouts = quick
            with pytest.raises(gcs.CommandTimeoutError):
                v.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout_s=0.2,
                               retries=1)  # fmt: skip
            with pytest.raises(gcs.MissionTimeoutError):
                v.upload(mission(2, 90.0))
        assert forged.stats.signature_rejected > 0, "the vehicle's telemetry fails the wrong key too"
        # 2 links x (a command and a mission count, each sent twice): the vehicle's loop may still be reading them
        deadline = time.monotonic() + 5.0
        while veh.server.counters.signature_rejected < 8 and time.monotonic() < deadline:
            time.sleep(0.05)
        rejected = veh.server.counters.signature_rejected
        assert rejected >= 8 and veh.server.counters.commands == commands_before, veh.server.counters
        assert stored(veh, MISSION) == mission(5), "nothing unsigned reached the plans"
        s = vs.wait(lambda s: (s.errors_comm or 0) >= rejected, 3.0, "SYS_STATUS.errors_comm counting them")
        assert s.errors_comm is not None and s.errors_comm >= rejected


def test_signed_messages_cannot_be_replayed_after_a_restart(tmp_path: Path) -> None:
    key = tmp_path / "key"
    key.write_bytes(bytes(range(100, 132)))
    port = free_udp_port()

    def command_ack_after(relay: Relay, link: gcs.Link, data: bytes) -> bool:
        with link.subscribe_types(["COMMAND_ACK"], 1) as acks:
            relay.inject_to_vehicle(data)
            return acks.get(0.5) is not None

    for keep_timestamps in (True, False):
        with Relay(port) as relay, gcs.connect(f"udpin:{LOOPBACK}:{port}", signing_key=key) as link:
            with InProcessVehicle([f"udpout:{LOOPBACK}:{relay.vehicle_port}"], signing_key=key) as veh:
                v = gcs.wait_vehicle(link, 1, timeout_s=5)
                v.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
                recorded = [d for d in relay.to_vehicle if msg_id_of(d) == M.MAVLINK_MSG_ID_COMMAND_LONG][0]
                assert not command_ack_after(relay, link, recorded), "a replay is refused while running"
                assert veh.server.counters.signature_rejected == 1
            state_file = key.with_name("key.timestamps")
            assert state_file.exists(), "timestamps are kept beside the key"
            if not keep_timestamps:
                state_file.unlink()
            relay.vehicle_addr = None
            with InProcessVehicle([f"udpout:{LOOPBACK}:{relay.vehicle_port}"], signing_key=key) as veh2:
                deadline = time.monotonic() + 5
                while relay.vehicle_addr is None and time.monotonic() < deadline:
                    time.sleep(0.02)
                replayed = command_ack_after(relay, link, recorded)
                if keep_timestamps:
                    assert not replayed and veh2.server.counters.signature_rejected == 1, "the restart kept them"
                    assert v.command_long(31999).result == M.MAV_RESULT_UNSUPPORTED, "fresh signed messages pass"
                else:
                    assert replayed, "without the kept timestamps the old message would be taken again"


def _forged(msg: mavlink.MAVLink_message, src: tuple[int, int], link_id: int, timestamp: int) -> bytes:
    """``msg`` as a frame of stream (link_id, *src), signed with a key not the link's, stamped ``timestamp``."""
    mav = M.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    mav.signing.secret_key = bytes(32)
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = timestamp
    return bytes(msg.pack(mav))


def test_a_forged_far_future_frame_locks_neither_side_out(tmp_path: Path) -> None:
    """Stock pymavlink records a stream's timestamp before it checks the signature: one forged frame stamped a year
    ahead would make every real frame of that stream look like a replay. The shared policy checks first."""
    key = tmp_path / "key"
    key.write_text("correct horse battery staple\n")
    port = free_udp_port()
    with Relay(port) as relay, gcs.connect(f"udpin:{LOOPBACK}:{port}", signing_key=key) as link, \
            InProcessVehicle([f"udpout:{LOOPBACK}:{relay.vehicle_port}"], signing_key=key) as veh:  # fmt: skip
        v = gcs.wait_vehicle(link, 1, timeout_s=5)
        assert v.command_long(31999).result == M.MAV_RESULT_UNSUPPORTED, "both streams are established"
        year = 365 * 86400 * 100_000  # signing ticks of 10 us
        gcs_stream = (link.conn.mav.signing.link_id, link.source_system, link.source_component)
        vehicle_stream = (veh.server.links[0].mav.signing.link_id, 1, 1)
        to_vehicle = M.MAVLink_command_long_message(1, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0)
        relay.inject_to_vehicle(_forged(to_vehicle, gcs_stream[1:], gcs_stream[0],
                                        link.conn.mav.signing.timestamp + year))  # fmt: skip
        to_gcs = M.MAVLink_command_ack_message(31999, M.MAV_RESULT_ACCEPTED, 0, 0, link.source_system,
                                               link.source_component)  # fmt: skip
        relay.gcs_side.sendto(_forged(to_gcs, vehicle_stream[1:], vehicle_stream[0],
                                      veh.server.links[0].mav.signing.timestamp + year), relay.gcs_addr)  # fmt: skip
        deadline = time.monotonic() + 5
        while (veh.server.counters.signature_rejected < 1 or link.stats.signature_rejected < 1) \
                and time.monotonic() < deadline:  # fmt: skip
            time.sleep(0.01)
        assert veh.server.counters.signature_rejected == 1 and link.stats.signature_rejected == 1
        assert veh.server.signing is not None
        fcc_streams = veh.server.signing.streams
        assert fcc_streams[gcs_stream] < link.conn.mav.signing.timestamp + year / 2, "the FCC's stream did not move"
        gcs_streams = link.conn.mav.signing.stream_timestamps
        assert gcs_streams[vehicle_stream] < veh.server.links[0].mav.signing.timestamp + year / 2
        commands = veh.server.counters.commands
        assert v.command_long(31999).result == M.MAV_RESULT_UNSUPPORTED, "the real GCS and vehicle still talk"
        assert veh.server.counters.commands == commands + 1 and veh.server.counters.signature_rejected == 1
