"""Faults in flight, as processes over ptys (docs/reliability.md): GPS lost for 10 s mid-mission, an FCC killed
(SIGKILL) mid-mission. A ruav-plant in lockstep, one ruav-fcc per vehicle, driven through the gcs library as
ruav-sim drives them (missions set up while the plant holds simulated time, then released)."""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import gcs
from gcs import items as it
from plant.truth_log import load_truth_log, part_path
from tests.gcs.helpers import free_udp_port

pytestmark = pytest.mark.hil
LAT, LON = 47.397742, 8.545594  # the plant's default home
SETUP_AT_S = 6.0
M_PER_DEG_LAT = 111_195.0


def north_of(lat: float, metres: float) -> float:
    return lat + metres / M_PER_DEG_LAT


class Bench:
    """ruav-plant (held at SETUP_AT_S until released) and one ruav-fcc per vehicle, each with a tlog."""

    def __init__(self, tmp: Path, vehicles: int, *plant_args: str, fcc_args: tuple[str, ...] = ()) -> None:
        self.tmp = tmp
        self.truth = tmp / "truth.npz"
        self.summary = tmp / "plant_summary.json"
        self.n = vehicles
        self.plant = self.start_plant("--pause-at-s", str(SETUP_AT_S), *plant_args)
        deadline = time.monotonic() + 30
        while not all((tmp / f"veh{s}").exists() for s in range(1, vehicles + 1)):
            assert self.plant.poll() is None and time.monotonic() < deadline, "the plant never made its ptys"
            time.sleep(0.05)
        self.fccs: dict[int, subprocess.Popen[str]] = {}
        self.links: dict[int, gcs.Link] = {}
        self.texts: dict[int, gcs.link.Subscription] = {}
        for s in range(1, vehicles + 1):
            port = free_udp_port()
            self.fccs[s] = subprocess.Popen(
                [sys.executable, "-m", "fcc", "--hil", str(tmp / f"veh{s}"), "--sysid", str(s), "--gcs",
                 f"udpout:127.0.0.1:{port}", "--tlog", str(tmp / f"veh{s}.tlog"), *fcc_args],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
            self.links[s] = gcs.connect(f"udpin:127.0.0.1:{port}")
            self.texts[s] = self.links[s].subscribe_types(["STATUSTEXT"], s)
        try:
            self.vehicles = {s: gcs.wait_vehicle(link, s, timeout_s=30.0) for s, link in self.links.items()}
        except BaseException:
            self.close()  # no process of a bench that failed to start outlives the test
            raise
        self.seen: dict[int, list[str]] = {s: [] for s in self.vehicles}

    def start_plant(self, *args: str) -> subprocess.Popen[str]:
        return subprocess.Popen(
            [sys.executable, "-m", "plant", "--pty-dir", str(self.tmp), "--vehicles", str(self.n), "--truth-log",
             str(self.truth), "--summary-json", str(self.summary), *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip

    def status_texts(self, sysid: int) -> list[str]:
        while (m := self.texts[sysid].get(0.0)) is not None:
            self.seen[sysid].append(m.text)
        return self.seen[sysid]

    def fly(self, missions: dict[int, tuple]) -> None:
        for s, items in missions.items():
            v = self.vehicles[s]
            v.upload_mission(items)
            deadline = time.monotonic() + 60
            while not v.command_long(400, 1).accepted:  # MAV_CMD_COMPONENT_ARM_DISARM, until pre-arm checks pass
                assert time.monotonic() < deadline, "never armed"
                time.sleep(0.5)
            assert v.start_mission().accepted
        self.plant.send_signal(signal.SIGUSR1)

    def wait(self, done, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not done():
            assert time.monotonic() < deadline, f"timed out: {what}"
            assert self.plant.poll() is None, "the plant died"
            time.sleep(0.1)

    def close(self) -> dict[str, tuple[int | None, str, str]]:
        out = {}
        for link in self.links.values():
            link.close()
        for name, p in [("plant", self.plant), *((f"fcc{s}", p) for s, p in self.fccs.items())]:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
            try:
                o, e = p.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                o, e = p.communicate()
            out[name] = (p.returncode, o, e)
        return out


def out_and_back(s: int, metres: float = 60.0, east_m: float = 0.0) -> tuple:
    lon = LON + east_m / (M_PER_DEG_LAT * math.cos(math.radians(LAT)))
    return (it.takeoff(10.0, LAT, lon), it.waypoint(north_of(LAT, metres), lon, 10.0), it.waypoint(LAT, lon, 10.0),
            it.land(LAT, lon))  # fmt: skip


GPS_LOST_AT_S, GPS_LOST_FOR_S = 25.0, 10.0
# From where GPS was lost, while it is lost and until touchdown: 1 s before the loss is declared
# (FS_GPS_TIMEOUT_S) and the braking from 5 m/s make about 10 m; the inertial velocity drifts without GPS (the
# complementary filter has no covariance to hold a bias estimate steady). Which phase of the mission the loss at
# 25 s of simulated time catches depends on when the bench's GCS started it: mid-leg, 18-27 m over 14 runs; caught
# braking at the far waypoint, the tilt held to brake is taken for level and the velocity runs away at 0.6 m/s/s
# for 6 s: 33.8 m (2 of 8 runs on 25 Dec). Bounded, not flying away.
GPS_LOSS_MAX_DRIFT_M = 40.0


def test_gps_lost_for_10_s_lands_without_flying_away(tmp_path: Path) -> None:
    """Documented failsafe (docs/fcc.md): GPS lost in flight -> LAND, holding zero horizontal velocity; when GPS
    comes back the landing goes on, at the point where it began."""
    bench = Bench(tmp_path, 1, "--gps-outage", str(GPS_LOST_AT_S), str(GPS_LOST_FOR_S))
    try:
        bench.fly({1: out_and_back(1)})
        v = bench.vehicles[1]
        bench.wait(lambda: "GPS lost: landing" in bench.status_texts(1), 180, "the GPS failsafe")
        bench.wait(lambda: not v.state.armed, 180, "the landing")
        texts = bench.status_texts(1)
    finally:
        results = bench.close()
    assert "Traceback" not in results["fcc1"][2] + results["plant"][2]
    assert "Landed: disarmed" in texts and "Mission complete" not in texts, texts
    truth = load_truth_log(bench.truth)
    t, ne = truth["time_s"], np.stack([truth["north_m"], truth["east_m"]], axis=1)
    lost = np.searchsorted(t, GPS_LOST_AT_S)
    after = (t >= GPS_LOST_AT_S) & (truth["on_ground"] == 0.0)
    drift = np.linalg.norm(ne[after] - ne[lost], axis=1)
    landed_at = ne[np.argmax((t > GPS_LOST_AT_S) & (truth["on_ground"] == 1.0))]
    print(f"\n  GPS lost at {GPS_LOST_AT_S} s for {GPS_LOST_FOR_S} s: worst drift {drift.max():.1f} m from the point "
          f"of loss, touchdown {np.linalg.norm(landed_at - ne[lost]):.1f} m from it")  # fmt: skip
    assert drift.max() < GPS_LOSS_MAX_DRIFT_M
    assert truth["down_m"][after].max() <= 0.0 + 1e-9, "never below the ground"


def test_fcc_killed_mid_mission_the_other_completes_and_the_logs_survive(tmp_path: Path) -> None:
    """One of two FCCs SIGKILLed while its vehicle cruises: the plant goes on (the dead FCC falls out of lockstep
    after 10 unanswered steps, its vehicle flies on its last actuators for a second, then its rotor stops, as an ESC
    without a signal stops it, and it falls), the other vehicle completes its mission, the plant logs the lost link
    and the dead vehicle's ground contact, and the killed FCC's tlog reads to within about a second of its death."""
    from pymavlink import mavutil

    bench = Bench(tmp_path, 2)
    try:
        east2 = 10.0  # the default scenario's spacing
        bench.fly({1: out_and_back(1, 60.0), 2: out_and_back(2, -60.0, east_m=east2)})
        v1, v2 = bench.vehicles[1], bench.vehicles[2]
        bench.wait(lambda: (v1.state.mission.last_reached or -1) >= 0, 120, "veh1's take-off")
        time.sleep(1.0)  # cruising now
        killed_at = time.time()
        bench.fccs[1].send_signal(signal.SIGKILL)
        bench.fccs[1].wait(timeout=10)
        bench.wait(lambda: v2.state.mission.last_reached == 3 and not v2.state.armed, 300, "veh2's mission")
        time.sleep(3.0)  # the dead vehicle's fall goes on meanwhile
    finally:
        results = bench.close()
    assert "Traceback" not in results["plant"][2] + results["fcc2"][2]
    summary = json.loads(bench.summary.read_text())
    by = {v["sysid"]: v for v in summary["vehicles"]}
    print(f"\n  veh1 link lost at {by[1]['link_lost_at_s']} s, ground contacts {by[1]['ground_contacts']}; veh2 "
          f"collisions {by[2]['collisions']}")  # fmt: skip
    assert by[1]["link_lost_at_s"] is not None and by[2]["link_lost_at_s"] is None, "the summary names the lost link"
    assert "veh1: link lost" in results["plant"][2]
    assert by[2]["collisions"] == 0
    lost_at = by[1]["link_lost_at_s"]
    assert [c for c in by[1]["ground_contacts"] if c["t_s"] > lost_at], "the dead vehicle's impact is logged"
    # The killed FCC's tlog: every record parses, and the last is within the flush interval (+ slack) of the kill.
    # (How many records there are is a wall-clock matter, telemetry being paced by the wall clock: what must be
    # there is the set-up and the take-off the test waited for before the kill.)
    tlog = mavutil.mavlink_connection(str(tmp_path / "veh1.tlog"))
    last_t, n, kinds, reached = 0.0, 0, set(), set()
    while (m := tlog.recv_match()) is not None:
        last_t, n = m._timestamp, n + 1
        kinds.add(m.get_type())
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.add(m.seq)
    print(f"  veh1 tlog: {n} messages, the last {killed_at - last_t:.2f} s before the kill")
    assert {"HEARTBEAT", "MISSION_ITEM_INT", "MISSION_ACK", "COMMAND_ACK"} <= kinds, kinds
    assert 0 in reached, "the take-off reached before the kill is in the log"
    assert killed_at - last_t < 2.0
    truth = load_truth_log(bench.truth)
    assert truth["time_s"][truth["sysid"] == 1].max() > lost_at, "the truth log goes on past the kill"


def test_gcs_lost_returns_home_and_a_returning_gcs_sees_it(tmp_path: Path) -> None:
    """Documented failsafe (docs/fcc.md): no GCS HEARTBEAT for FS_GCS_TIMEOUT_S (5 s, wall clock) after one was
    seen -> FS_GCS_ACT (default 2: RTL unless flying a mission). A vehicle hovering after its take-off returns;
    a GCS that connects again on the same port sees it (and its STATUSTEXT is in the tlog)."""
    from pymavlink import mavutil

    bench = Bench(tmp_path, 1)
    try:
        v = bench.vehicles[1]
        deadline = time.monotonic() + 60
        while not v.command_long(400, 1).accepted:
            assert time.monotonic() < deadline, "never armed"
            time.sleep(0.5)
        bench.plant.send_signal(signal.SIGUSR1)
        assert v.takeoff(8.0).accepted
        bench.wait(lambda: hovering_at(v, 8.0), 120, "the hover after take-off")
        port = bench.links[1].conn.port.getsockname()[1]
        bench.links[1].close()  # the GCS goes away: no more HEARTBEATs
        time.sleep(5.0 + 3.0)  # FS_GCS_TIMEOUT_S and some
        bench.links[1] = gcs.connect(f"udpin:127.0.0.1:{port}")
        back = gcs.wait_vehicle(bench.links[1], 1, timeout_s=10.0)
        seen = back.wait(lambda s: s.mode_name in ("RTL", "LAND") or not s.armed, 30.0, "the failsafe's mode")
        print(f"\n  after the GCS came back: {seen.mode_name}, armed {seen.armed}")
    finally:
        bench.close()
    tlog = mavutil.mavlink_connection(str(tmp_path / "veh1.tlog"))
    texts = []
    while (m := tlog.recv_match(type="STATUSTEXT")) is not None:
        texts.append(m.text)
    assert "GCS link lost: returning" in texts, texts


def arm_when_ready(v: gcs.Vehicle, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not v.command_long(400, 1).accepted:  # MAV_CMD_COMPONENT_ARM_DISARM, until pre-arm checks pass
        assert time.monotonic() < deadline, "never armed"
        time.sleep(0.5)


def hovering_at(v: gcs.Vehicle, alt_m: float) -> bool:
    """HOLD at the take-off's altitude: a vehicle armed on the ground is in HOLD too, before it climbs."""
    return v.state.mode_name == "HOLD" and (v.state.position.relative_alt_m or 0.0) > 0.8 * alt_m


def logged_above(truth: Path, alt_m: float) -> bool:
    """The truth log on disk ends above ``alt_m`` (False while the plant has not flushed a row yet)."""
    if not (truth.exists() or part_path(truth).exists()):
        return False
    down_m = load_truth_log(truth)["down_m"]
    return down_m.size > 0 and -down_m[-1] > alt_m


def test_plant_killed_fcc_stays_up_and_flies_again_on_a_new_plant(tmp_path: Path) -> None:
    """ruav-fcc --hil-reopen: the plant SIGKILLed under a hovering vehicle; the HIL-silent failsafe trips (its
    STATUSTEXT), the FCC stays up and keeps answering its GCS; a new plant on the same line resynchronises it
    through the reset bit (the FCC disarms: a new simulation), and it flies again after re-arming."""
    bench = Bench(tmp_path, 1, fcc_args=("--hil-reopen",))
    try:
        v = bench.vehicles[1]
        arm_when_ready(v)
        bench.plant.send_signal(signal.SIGUSR1)
        assert v.takeoff(6.0).accepted
        bench.wait(lambda: hovering_at(v, 6.0), 120, "the hover")
        alt_before_kill = v.state.position.relative_alt_m
        # The log is on disk once a second of wall clock: wait for a flush that holds the hover, then kill.
        bench.wait(lambda: logged_above(bench.truth, 0.5 * alt_before_kill), 30, "the logged hover")
        bench.plant.send_signal(signal.SIGKILL)
        bench.plant.wait(timeout=10)
        left = load_truth_log(bench.truth)  # what the killed plant left: numpy reads it, up to its last flush
        assert left["time_s"].size > 100 and -left["down_m"][-1] > 0.5 * alt_before_kill, "the hover is in it"
        deadline = time.monotonic() + 20
        while "HIL link silent: no sensor data" not in bench.status_texts(1):
            assert time.monotonic() < deadline, bench.status_texts(1)
            time.sleep(0.2)
        time.sleep(2.0)
        assert bench.fccs[1].poll() is None, "the FCC stays up"
        assert v.command_long(512, 148).result is not None, "and answers its GCS"  # REQUEST_MESSAGE AUTOPILOT_VERSION
        bench.plant = bench.start_plant()
        v.wait(lambda s: not s.armed, 60, "the disarm on the new simulation's reset")
        arm_when_ready(v)
        assert v.takeoff(6.0).accepted
        bench.wait(lambda: hovering_at(v, 6.0), 300,
                   f"the new take-off ({bench.status_texts(1)[-6:]})")  # fmt: skip
        texts = bench.status_texts(1)
    finally:
        results = bench.close()
    assert "Traceback" not in results["fcc1"][2] + results["plant"][2]
    assert "HIL link closed" in results["fcc1"][2] and "HIL link reopened" in results["fcc1"][2]
    assert texts.count("Armed") == 2, texts


# The HIL line corrupted mid-mission (docs/reliability.md, "The HIL line corrupted"): a 1 s dropout (every byte of
# both directions lost), then 60 s of bit flips, both from simulated instants, while the vehicle flies a leg.
DROPOUT_AT_S, DROPOUT_FOR_S = 12.0, 1.0  # on the way out: airborne 2-3 s after the climb
CORRUPT_FOR_S = 60.0
HIL_SENSOR_FRAME_B = 76  # a HIL_SENSOR frame on the wire (MAVLink 2, its zero `id` extension trimmed)
# 5 % of HIL_SENSOR frames corrupted: a per-byte rate r with 1 - (1 - r)^76 = 0.05 (r = 6.75e-4). At a literal 5 %
# of bytes, 98 % of sensor frames and 99 % of actuator frames would be lost: no control loop closes over that.
FRAME_CORRUPTION = 0.05
BIT_FLIP_RATE = 1.0 - (1.0 - FRAME_CORRUPTION) ** (1.0 / HIL_SENSOR_FRAME_B)
ANSWER_TIMEOUT_S = 0.02  # each lost frame holds lockstep this long (wall): 0.5 s would cost ~13 s per simulated s
LANDED_MAX_DOWN_M_S = 1.5  # a touchdown, not a fall (LND_SLOW_M_S is 0.5 m/s)
FCC_SUMMARY = re.compile(r"hil rx (\d+) tx (\d+) crc (\d+) gaps (\d+).*skipped (\d+)")


def corrupted_line_bench(tmp: Path, bit_flip_rate: float, *plant_args: str) -> Bench:
    """The dropout, then ``bit_flip_rate`` per byte for CORRUPT_FOR_S, on the HIL line of one vehicle."""
    return Bench(tmp, 1, "--answer-timeout-s", str(ANSWER_TIMEOUT_S),
                 "--hil-fault", f"{DROPOUT_AT_S}:{DROPOUT_FOR_S}:drop=1",
                 "--hil-fault", f"{DROPOUT_AT_S + DROPOUT_FOR_S}:{CORRUPT_FOR_S}:bitflip={bit_flip_rate:.6g}",
                 *plant_args)  # fmt: skip


def flipped_as_asked(counters: dict[str, int], rate: float) -> bool:
    """The bits flipped in the corruption phase (the dropout drops every byte of its own) are the binomial count
    of the rate asked, within 5 sigma."""
    expected = (counters["bytes_in_phases"] - counters["bytes_dropped"]) * rate
    return abs(counters["bits_flipped"] - expected) < 5 * math.sqrt(expected)


AFTER_THE_DROPOUT = ("HIL link back: holding", "GPS lost: landing")


def resume_after_the_dropout(bench: Bench, v: gcs.Vehicle, until_flying: bool = True) -> None:
    """The dropout starves the FCC of sensors and of GPS for 1 s: its HIL-silent failsafe trips, and on the sensors'
    return it holds, or lands if GPS was declared lost first (FS_GPS_TIMEOUT_S is 1 s too; which comes first
    depends on the wall clock). The operator resumes the mission (MISSION_START: from the current item)."""
    bench.wait(lambda: "HIL link silent: no sensor data" in bench.status_texts(1)
               and any(t in bench.status_texts(1) for t in AFTER_THE_DROPOUT), 120, "the failsafe of the dropout")
    deadline = time.monotonic() + 30
    while True:
        v.start_mission()
        if not until_flying or v.state.mode_name == "MISSION":
            return
        assert time.monotonic() < deadline, f"never resumed ({bench.status_texts(1)[-6:]})"
        time.sleep(0.5)


def test_hil_line_dropout_then_corruption_mid_mission_completes(tmp_path: Path) -> None:
    """The FCC's HIL-silent failsafe trips in the dropout (1 s of silence is its threshold) and the vehicle holds or
    lands when sensors return (docs/fcc.md, "Failsafes"); the GCS resumes the mission, which completes under
    corruption with a soft touchdown; the line's counters, the FCC's and the plant's MAVLink counters and the
    plant's late steps show what was lost."""
    bench = corrupted_line_bench(tmp_path, BIT_FLIP_RATE)
    try:
        v = bench.vehicles[1]
        bench.fly({1: out_and_back(1, 30.0)})
        resume_after_the_dropout(bench, v)
        bench.wait(lambda: v.state.mission.last_reached == 3 and not v.state.armed, 240,
                   f"the mission under corruption ({bench.status_texts(1)[-6:]})")  # fmt: skip
        texts = bench.status_texts(1)
    finally:
        results = bench.close()
    assert "Traceback" not in results["fcc1"][2] + results["plant"][2]
    assert "HIL link silent: no sensor data" in texts, texts
    summary = json.loads(bench.summary.read_text())
    veh = summary["vehicles"][0]
    assert summary["sim_time_s"] < DROPOUT_AT_S + DROPOUT_FOR_S + CORRUPT_FOR_S, "landed while still corrupted"
    assert veh["collisions"] == 0
    assert [c["down_m_s"] for c in veh["ground_contacts"]] and all(
        c["down_m_s"] < LANDED_MAX_DOWN_M_S for c in veh["ground_contacts"]), veh["ground_contacts"]  # fmt: skip
    down, up = veh["line_faults"]["to_fcc"], veh["line_faults"]["from_fcc"]
    fcc = FCC_SUMMARY.search(results["fcc1"][1])
    assert fcc is not None, results["fcc1"][1]
    fcc_rx, _, fcc_crc, fcc_gaps, fcc_skipped = map(int, fcc.groups())
    link = veh["link"]
    print(f"\n  line to the FCC: {down}; from it: {up}\n  FCC: rx {fcc_rx} crc {fcc_crc} gaps {fcc_gaps} samples "
          f"skipped {fcc_skipped}; plant: {link}, late steps {veh['late_steps']}; sim {summary['sim_time_s']} s, "
          f"wall {summary['wall_time_s']} s")  # fmt: skip
    # The dropout: every byte of 1 s of sensors (250 HIL_SENSOR a second at least) lost, and nothing else dropped.
    assert down["bytes_dropped"] >= 250 * HIL_SENSOR_FRAME_B
    assert flipped_as_asked(down, BIT_FLIP_RATE) and flipped_as_asked(up, BIT_FLIP_RATE)
    assert fcc_skipped >= 250, "the FCC's clock shows the dropout's samples missing"
    # Each flipped bit costs its frame: seen as a checksum failure (or, in a start or length byte, as a lost frame).
    assert 0 < fcc_crc <= down["bits_flipped"] and 0 < link["crc_errors"] <= up["bits_flipped"]
    assert veh["late_steps"] >= link["crc_errors"], "every corrupted answer held lockstep"


@pytest.mark.slow  # a documented outcome rather than a requirement: -m slow runs it
def test_hil_line_at_5_percent_of_bytes_is_a_lost_line(tmp_path: Path) -> None:
    """At a literal 5 % of bytes 98 % of HIL_SENSOR frames and 99 % of actuator frames are lost (docs/reliability.md):
    the FCC's failsafes trip but its commands do not reach the vehicle. Asserted: both sides see it (the FCC
    declares GPS lost, most frames fail its checksum; the plant names the link lost). Printed: what became of the
    vehicle, which is the last actuators' doing, not the FCC's."""
    bench = corrupted_line_bench(tmp_path, 0.05, "--duration-s", "45")
    try:
        v = bench.vehicles[1]
        bench.fly({1: out_and_back(1, 30.0)})
        resume_after_the_dropout(bench, v, until_flying=False)
        bench.plant.wait(timeout=240)  # it stops at --duration-s, and the FCC with it
        texts = bench.status_texts(1)
    finally:
        results = bench.close()
    assert "Traceback" not in results["fcc1"][2] + results["plant"][2]
    veh = json.loads(bench.summary.read_text())["vehicles"][0]
    down = veh["line_faults"]["to_fcc"]
    fcc = FCC_SUMMARY.search(results["fcc1"][1])
    assert fcc is not None, results["fcc1"][1]
    fcc_crc = int(fcc.group(3))
    truth = load_truth_log(bench.truth)
    after = truth["time_s"] >= DROPOUT_AT_S + DROPOUT_FOR_S
    far_m = np.hypot(truth["north_m"][after], truth["east_m"][after]).max()
    print(f"\n  5 % of bytes: FCC texts {texts[-6:]}; FCC crc {fcc_crc}; line {down}; plant link lost at "
          f"{veh['link_lost_at_s']} s, ground contacts {veh['ground_contacts']}, farthest from home {far_m:.0f} m")
    assert flipped_as_asked(down, 0.05)
    assert "GPS lost: landing" in texts, texts  # 8.5 % of fixes survive: a second without one comes within seconds
    # Nearly every frame is hit (several times): most fail their checksum, the rest are lost in their start,
    # length or id bytes (junk, bad frames, unknown ids).
    frames_corrupted = (down["bytes_in_phases"] - down["bytes_dropped"]) / HIL_SENSOR_FRAME_B
    assert fcc_crc > 0.5 * frames_corrupted, (fcc_crc, frames_corrupted)
    assert veh["link_lost_at_s"] is not None, "the plant names the lost link at the end of the run"
