"""ruav-plant and ruav-fcc as processes, with GCSs on UDP: MAVProxy, ruav-gcs's command line and the library."""

from __future__ import annotations

import math
import os
import queue
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

import gcs
from gcs import items as it
from gcs.files import read_plan_file, read_wpl, write_qgc_plan, write_wpl
from tests.gcs.helpers import LOOPBACK, Relay, free_udp_port, msg_id_of

pytestmark = pytest.mark.hil
M = mavlink
LAT, LON = 47.397742, 8.545594  # the plant's default home
BIN = Path(sys.executable).parent


def start(*args: str, cwd: Path | None = None) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=cwd, env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip


def stop(p: subprocess.Popen[str], timeout_s: float = 15.0) -> tuple[int, str, str]:
    if p.returncode is not None:
        return p.returncode, "", ""  # stopped before
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        out, err = p.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate(timeout=5)
    return p.returncode, out, err


def start_plant(d: Path) -> subprocess.Popen[str]:
    plant = start("-m", "plant", "--pty-dir", str(d), "--vehicles", "1")
    deadline = time.monotonic() + 20
    while not (d / "veh1").exists():
        assert plant.poll() is None, plant.communicate()[1]
        assert time.monotonic() < deadline, "the plant made no veh1 link"
        time.sleep(0.05)
    return plant


@dataclass
class Bench:
    d: Path
    plant: subprocess.Popen[str]
    fcc: subprocess.Popen[str]
    link: gcs.Link
    v: gcs.Vehicle
    udpin_port: int  # the FCC listens here (MAVProxy, junk)
    cli_port: int  # the FCC sends here (ruav-gcs processes)
    tlog: Path


@pytest.fixture(scope="module")
def bench(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Bench]:
    d = tmp_path_factory.mktemp("hil")
    lib, udpin, cli = free_udp_port(), free_udp_port(), free_udp_port()
    plant = start_plant(d)
    tlog = d / "fcc.tlog"
    fcc = start("-m", "fcc", "--hil", str(d / "veh1"), "--gcs", f"udpout:{LOOPBACK}:{lib}", "--gcs",
                f"udpin:{LOOPBACK}:{udpin}", "--gcs", f"udpout:{LOOPBACK}:{cli}", "--tlog", str(tlog))  # fmt: skip
    link = gcs.connect(f"udpin:{LOOPBACK}:{lib}")
    try:
        v = gcs.wait_vehicle(link, 1, timeout_s=20)
        yield Bench(d, plant, fcc, link, v, udpin, cli, tlog)
    finally:
        link.close()
        stop(fcc)
        stop(plant)


# --- MAVProxy, a GCS we did not write -------------------------------------------------------------------------------
MAVPROXY_WPL = """QGC WPL 110
0\t1\t3\t22\t0.000000\t0.000000\t0.000000\tnan\t0.000000\t0.000000\t8.000000\t1
1\t0\t3\t16\t2.000000\t1.500000\t0.000000\tnan\t47.398012\t8.545594\t8.000000\t1
2\t0\t3\t178\t1.000000\t3.500000\t-1.000000\t0.000000\t0.000000\t0.000000\t0.000000\t1
3\t0\t3\t16\t0.000000\t0.000000\t0.000000\t90.000000\t47.398012\t8.545971\t12.500000\t1
4\t0\t3\t19\t5.000000\t0.000000\t0.000000\tnan\t47.397742\t8.545971\t12.500000\t1
5\t0\t2\t177\t1.000000\t1.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t1
6\t0\t3\t21\t0.000000\t0.000000\t0.000000\tnan\t47.397742\t8.545594\t0.000000\t1
"""


def as_mavproxy_sends(items: tuple[gcs.MissionItem, ...]) -> tuple[gcs.MissionItem, ...]:
    """MAVProxy converts degrees to degE7 with int() (truncation), where ruav-gcs rounds: what it puts on the wire."""
    out = []
    for i in items:
        x, y = i.position_values()
        if it.has_location(i.command):
            x, y = int(x * 1e7), int(y * 1e7)
        out.append(gcs.MissionItem(i.command, i.frame, *i.params, int(x), int(y), i.z, i.autocontinue, i.current))
    return tuple(out)


def _lines(p: subprocess.Popen[str]) -> queue.Queue[str]:
    q: queue.Queue[str] = queue.Queue()

    def pump() -> None:
        assert p.stdout is not None
        for line in p.stdout:
            q.put(line)

    threading.Thread(target=pump, daemon=True).start()
    return q


def test_mavproxy_uploads_a_wpl_mission_and_ruav_gcs_reads_it_back_identical(bench: Bench, tmp_path: Path) -> None:
    try:
        import MAVProxy  # noqa: F401
    except ImportError:
        if os.environ.get("CI"):
            pytest.fail("MAVProxy is not installed (.ci/run installs it with pip --no-deps)")
        pytest.skip("MAVProxy is not installed: pip install --no-deps mavproxy")
    wpl = tmp_path / "mission.txt"
    wpl.write_text(MAVPROXY_WPL)
    proxy = subprocess.Popen(
        [sys.executable, "-m", "MAVProxy.mavproxy", f"--master=udpout:{LOOPBACK}:{bench.udpin_port}",
         "--target-system=1", "--target-component=1", "--non-interactive", "--cmd", f"wp load {wpl}"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path, stdin=subprocess.DEVNULL,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    seen: list[str] = []
    try:
        lines = _lines(proxy)
        deadline = time.monotonic() + 40
        while not any("Got MISSION_ACK: TYPE_MISSION: ACCEPTED" in s for s in seen):
            assert time.monotonic() < deadline, "MAVProxy never finished the upload:\n" + "".join(seen)
            try:
                seen.append(lines.get(timeout=0.5))
            except queue.Empty:
                assert proxy.poll() is None, "MAVProxy exited:\n" + "".join(seen)
    finally:
        proxy.terminate()
        try:
            proxy.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proxy.kill()
            proxy.wait(timeout=5)
    from_file = read_wpl(wpl)
    got = bench.v.download()
    assert got == as_mavproxy_sends(from_file), "the items MAVProxy sent, field for field"
    assert len(got) == 7 and math.isnan(got[1].param4) and got[3].param4 == 90.0 and got[5].param1 == 1.0
    for mine, theirs in zip(from_file, got, strict=True):
        assert abs(mine.x - theirs.x) <= 1 and abs(mine.y - theirs.y) <= 1, "at most 1e-7 deg apart"
    back = tmp_path / "back.txt"
    write_wpl(back, got)
    assert read_wpl(back) == got, "and what ruav-gcs writes reads back the same"


# --- the command line ----------------------------------------------------------------------------------------------
def ruav_gcs(bench: Bench, *args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess[str]:
    r = subprocess.run([sys.executable, "-m", "gcs", "--connect", f"udpin:{LOOPBACK}:{bench.cli_port}", *args],
                       capture_output=True, text=True, timeout=timeout_s)  # fmt: skip
    assert "Traceback" not in r.stderr, r.stderr
    return r


def small_flight_plan() -> gcs.Plan:
    north, east = 15.0 / 111_195.0, 15.0 / (111_195.0 * math.cos(math.radians(LAT)))
    mission = (it.takeoff(6.0), it.waypoint(LAT + north, LON, 6.0), it.waypoint(LAT + north, LON + east, 6.0),
               it.land(LAT, LON + east))  # fmt: skip
    fence = (it.fence_circle(LAT + 1e-3, LON + 1e-3, 3.0, inclusion=False),)
    return gcs.Plan(mission, fence, (it.rally_point(LAT, LON, 20.0),))


def test_ruav_gcs_fly_uploads_arms_flies_the_mission_and_lands(bench: Bench, tmp_path: Path) -> None:
    plan_path = tmp_path / "flight.plan"
    plan = small_flight_plan()
    write_qgc_plan(plan_path, plan)
    r = ruav_gcs(bench, "fly", str(plan_path), timeout_s=150)
    assert r.returncode == 0, r.stdout + r.stderr
    out = r.stdout
    assert "uploaded 4 mission items, 1 fence item, 1 rally point to vehicle 1" in out
    assert "mission started (4 items)" in out and "reached item 3/4 (NAV_WAYPOINT)" in out
    summary = out.strip().splitlines()[-1]
    assert summary.startswith("flight complete: 4/4 items reached") and "disarmed" in summary, out
    flown_m = float(summary.split(" m flown")[0].rsplit(" ", 1)[1])
    assert 30 <= flown_m <= 80, f"the legs are 15 + 15 + 15 m: {summary}"
    s = bench.v.wait(lambda s: not s.armed, 5, "disarmed")
    assert s.mode_name == "STANDBY" and bench.v.download_plan() == plan, "the library sees what the CLI uploaded"


def test_ruav_gcs_upload_download_clear_status_and_its_errors(bench: Bench, tmp_path: Path) -> None:
    plan = small_flight_plan()
    src = tmp_path / "p.plan"
    write_qgc_plan(src, plan)
    assert ruav_gcs(bench, "upload", str(src)).returncode == 0
    r = ruav_gcs(bench, "download", str(tmp_path / "back.plan"))
    assert r.returncode == 0 and "downloaded 4 mission items, 1 fence item, 1 rally point" in r.stdout
    back = read_plan_file(tmp_path / "back.plan")
    assert (back.mission, back.fence, back.rally) == (plan.mission, plan.fence, plan.rally)
    assert back.home is not None and abs(back.home.lat_deg - LAT) < 1e-3, "the planned home is the vehicle's home"
    assert ruav_gcs(bench, "download", str(tmp_path / "back.txt")).returncode == 0
    assert read_wpl(tmp_path / "back.txt") == plan.mission
    r = ruav_gcs(bench, "clear", "--type", "fence")
    assert r.returncode == 0 and "cleared fence on vehicle 1" in r.stdout
    assert bench.v.download(gcs.MissionType.FENCE) == () and bench.v.download() == plan.mission
    r = ruav_gcs(bench, "status")
    assert r.returncode == 0 and "vehicle 1 (component 1): HELICOPTER" in r.stdout and "mode STANDBY" in r.stdout
    assert "mission: item 1 of 4" in r.stdout, r.stdout

    bad_alt = tmp_path / "nan.txt"
    bad_alt.write_text("QGC WPL 110\n0\t1\t3\t16\t0\t0\t0\t0\t47.3978\t8.5456\tnan\t1\n")
    broken = tmp_path / "broken.plan"
    broken.write_text('{"fileType": "Plan", "mission": {"items": [{"type": "SimpleItem"}]}}')
    cases = [
        (("upload", str(tmp_path / "nope.plan")), "nope.plan: no such file"),
        (("upload", str(broken)), "broken.plan: mission item 1: 'params' must be a list of 7 numbers"),
        (("upload", str(bad_alt)), "mission upload rejected by vehicle 1 at item 0: MAV_MISSION_INVALID_PARAM7"),
        (("--sysid", "9", "--wait-s", "0.5", "status"), "no heartbeat from vehicle 9"),
    ]
    for args, says in cases:
        r = ruav_gcs(bench, *args)
        err = r.stderr.strip()
        assert r.returncode == 1 and says in err and len(err.splitlines()) == 1, (args, r.stdout, r.stderr)
    assert bench.v.download() == plan.mission, "the rejected upload changed nothing"
    r = subprocess.run([sys.executable, "-m", "gcs", "--connect", f"udpin:{LOOPBACK}:{free_udp_port()}",
                        "--wait-s", "0.5", "status"], capture_output=True, text=True, timeout=30)  # fmt: skip
    assert r.returncode == 1 and r.stderr.strip().endswith("within 0.5 s") and "no vehicle heard" in r.stderr


# --- bad input while flying ----------------------------------------------------------------------------------------
def test_the_fcc_keeps_flying_through_junk_and_bad_mission_traffic(bench: Bench) -> None:
    v = bench.v
    base = small_flight_plan().mission
    v.upload(base)
    deadline = time.monotonic() + 60
    while not v.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).accepted:
        assert time.monotonic() < deadline, "never armable"
        time.sleep(0.5)
    v.takeoff(8.0)
    v.wait(lambda s: s.mode_name == "HOLD" and s.position is not None and s.position.relative_alt_m > 7.0, 60,
           "hovering at 8 m")  # fmt: skip
    errors_before = v.wait(lambda s: s.errors_comm is not None, 5, "SYS_STATUS").errors_comm or 0

    rng = random.Random(5)
    good = base[1].to_message(0, 1, 1, M.MAV_MISSION_TYPE_MISSION).pack(M.MAVLink(None, 250, 190))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as junk:
        for i in range(400):
            if i % 3 == 0:
                data = rng.randbytes(rng.randint(1, 400))
            elif i % 3 == 1:
                data = b"\xfd" + rng.randbytes(rng.randint(0, 300))
            else:
                b = bytearray(good)
                b[rng.randrange(10, len(b))] ^= 0x5A
                data = bytes(b)
            junk.sendto(data, (LOOPBACK, bench.udpin_port))
            if i % 50 == 0:
                time.sleep(0.01)

    # Mission traffic that must be refused: NaN, an unknown command, a bad item after good and duplicated ones.
    with pytest.raises(gcs.MissionUploadError) as exc:
        v.upload((*base[:2], it.waypoint(LAT, LON, math.nan)))
    assert exc.value.result == M.MAV_MISSION_INVALID_PARAM7
    assert v.command_long(31999).result == M.MAV_RESULT_UNSUPPORTED
    link = bench.link
    with link.subscribe_types(["MISSION_ACK"], 1) as acks:
        link.send(M.MAVLink_mission_count_message(1, 1, 3, M.MAV_MISSION_TYPE_MISSION))
        for seq, item in [(0, base[0]), (0, base[0]), (2, base[2]), (1, it.waypoint(LAT, LON, math.inf))]:
            time.sleep(0.05)
            link.send(item.to_message(seq, 1, 1, M.MAV_MISSION_TYPE_MISSION))
        ack = acks.get(3.0)
    assert ack is not None and ack.type == M.MAV_MISSION_INVALID_PARAM7

    s = v.wait(lambda s: (s.errors_comm or 0) >= errors_before + 300, 5, "the junk counted in SYS_STATUS")
    assert s.armed and s.mode_name == "HOLD", s
    assert s.position is not None and abs(s.position.relative_alt_m - 8.0) < 1.5, s.position
    assert v.download() == base, "no plan lost or half-replaced"
    v.land()
    v.wait(lambda s: not s.armed, 90, "landed and disarmed")


# --- signing, with a restart ---------------------------------------------------------------------------------------
def test_a_signed_fcc_ignores_unsigned_traffic_and_keeps_replays_out_after_a_restart(tmp_path: Path) -> None:
    key = tmp_path / "fcc.key"
    key.write_text("a passphrase only the GCS and the vehicle know\n")
    gport, uport = free_udp_port(), free_udp_port()
    plant = start_plant(tmp_path)
    relay = Relay(gport)
    fcc_args = ("-m", "fcc", "--hil", str(tmp_path / "veh1"), "--gcs", f"udpout:{LOOPBACK}:{relay.vehicle_port}",
                "--gcs", f"udpout:{LOOPBACK}:{uport}", "--signing-key", str(key))  # fmt: skip
    fcc = start(*fcc_args)
    signed = gcs.connect(f"udpin:{LOOPBACK}:{gport}", signing_key=key)
    unsigned = gcs.connect(f"udpin:{LOOPBACK}:{uport}")
    try:
        v = gcs.wait_vehicle(signed, 1, timeout_s=20)
        v.upload(small_flight_plan().mission)
        v.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        recorded = [d for d in relay.to_vehicle if msg_id_of(d) == M.MAVLINK_MSG_ID_COMMAND_LONG][-1]
        vu = gcs.wait_vehicle(unsigned, 1, timeout_s=10)  # heartbeats pass unsigned
        with pytest.raises(gcs.CommandTimeoutError):
            vu.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=0.3, retries=2)
        vu.timeouts = gcs.Timeouts(timeout_s=0.3, item_timeout_s=0.1, retries=1)
        with pytest.raises(gcs.MissionTimeoutError):
            vu.clear()
        assert v.download() == small_flight_plan().mission, "the unsigned clear did nothing"
        v.wait(lambda s: (s.errors_comm or 0) >= 5, 5, "the rejected messages counted")
        rc, out, err = stop(fcc)
        assert rc == 0 and "Traceback" not in err, err
        assert key.with_name("fcc.key.timestamps").exists()

        relay.vehicle_addr = None
        beats = v.state.heartbeats
        fcc = start(*fcc_args)
        v.wait(lambda s: s.heartbeats > beats, 20, "the restarted FCC's heartbeat")
        deadline = time.monotonic() + 10
        while relay.vehicle_addr is None:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        with signed.subscribe_types(["COMMAND_ACK", "AUTOPILOT_VERSION"], 1) as answers:
            relay.inject_to_vehicle(recorded)
            assert answers.get(1.0) is None, "a signed message from before the restart is not taken again"
        assert v.command_long(31999).result == M.MAV_RESULT_UNSUPPORTED, "new signed messages are"
    finally:
        signed.close()
        unsigned.close()
        relay.close()
        stop(fcc)
        stop(plant)


# --- the telemetry log (last: it stops the bench's FCC) -----------------------------------------------------------
def test_the_tlog_records_every_link_and_mavlogdump_reads_it(bench: Bench) -> None:
    rc, out, err = stop(bench.fcc)
    assert rc == 0 and out.strip().splitlines()[-1].startswith("ruav-fcc:"), (out, err)
    dump = subprocess.run([sys.executable, str(BIN / "mavlogdump.py"), "--types", "MISSION_ITEM_INT,COMMAND_ACK",
                           str(bench.tlog)], capture_output=True, text=True, timeout=60)  # fmt: skip
    assert dump.returncode == 0, dump.stderr
    assert dump.stdout.count("MISSION_ITEM_INT {") >= 20 and "COMMAND_ACK {command : 400, result : 0" in dump.stdout
    log = mavutil.mavlink_connection(str(bench.tlog))
    kinds: dict[str, int] = {}
    links, sources = set(), set()
    while (m := log.recv_match()) is not None:
        kinds[m.get_type()] = kinds.get(m.get_type(), 0) + 1
        links.add(m._link)
        sources.add(m.get_srcSystem())
    assert links == {0, 1, 2}, f"each of the three --gcs links is marked: {links}"
    assert {1, 255} <= sources, "both directions: the vehicle's messages and the GCSs'"
    assert kinds.get("HEARTBEAT", 0) > 10 and kinds.get("MISSION_REQUEST_INT", 0) > 10 and "BAD_DATA" not in kinds
