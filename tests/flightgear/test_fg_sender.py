"""The FlightGear sender over real UDP on loopback: what arrives is the state it was handed, per vehicle port
(native) or per callsign (multiplayer); bad destinations give one warning line and the sender keeps going."""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pytest
from flightgear_python.fdm_v24 import fdm_struct
from scipy.spatial.transform import Rotation

from hil_bridge.geo import GeoPoint, LocalFrame
from plant.dynamics.state import RotorControls, RotorcraftState
from plant.dynamics.trim import quat_from_euler
from plant.flightgear.sender import Endpoint, FlightGearConfig, FlightGearSender, parse_endpoint
from plant.simulation import TruthSample

HOME = GeoPoint(47.397742, 8.545594, 488.0)
FRAME = LocalFrame(HOME)
WAIT_S = 10.0  # generous bound on waiting for a datagram (never a pass/fail on speed)


def _snapshot(t_us: int, shift_m: float) -> list[TruthSample]:
    out = []
    for i, sysid in enumerate((1, 2)):
        state = RotorcraftState(position_ned_m=(5.0 * i + shift_m, -3.0 * i, -10.0 - shift_m),
                                velocity_ned_m_s=(1.0, 0.5, -0.2),
                                attitude_q=quat_from_euler(0.1 * i, -0.05, 1.0 + shift_m * 0.1), on_ground=False)
        out.append(TruthSample(t_us, sysid, state, RotorControls(), True))
    return out


def _expected(sample: TruthSample) -> tuple[float, ...]:
    """lat, lon (rad), alt (m), roll, pitch, yaw (rad), computed independently of the packer."""
    st = sample.state
    geo = FRAME.to_geodetic(*st.position_ned_m)
    w, x, y, z = st.attitude_q
    yaw, pitch, roll = Rotation.from_quat([x, y, z, w]).as_euler("ZYX")
    return (math.radians(geo.lat_deg), math.radians(geo.lon_deg), geo.alt_msl_m, roll, pitch, yaw)


def _decoded(packet: bytes) -> tuple[float, ...]:
    f = fdm_struct.parse(packet)
    return (f.lat_rad, f.lon_rad, f.alt_m, f.phi_rad, f.theta_rad, f.psi_rad)


def _matches(got: tuple[float, ...], want: tuple[float, ...]) -> bool:
    return got[:3] == pytest.approx(want[:3], abs=1e-9) and got[3:] == pytest.approx(want[3:], abs=1e-6)


def _wait(cond, timeout_s: float = WAIT_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.01)
    return False


def test_native_fdm_carries_the_offered_state_to_each_vehicles_port(listeners):
    fg = listeners(2)
    warnings: list[str] = []
    sender = FlightGearSender(FlightGearConfig(native=Endpoint("127.0.0.1", fg.base), rate_hz=50.0), FRAME, (1, 2),
                              warn=warnings.append)  # fmt: skip
    try:
        assert _wait(lambda: sender.wants_snapshot)
        a, b = _snapshot(1_000_000, 0.0), _snapshot(1_020_000, 2.0)
        sender.offer(a)
        got: list[list[tuple[float, ...]]] = [[], []]

        def drain_until(snapshot) -> bool:
            for i in range(2):
                got[i] += [_decoded(p) for p in fg.receive(i)]
            return all(any(_matches(g, _expected(snapshot[i])) for g in got[i]) for i in range(2))

        assert _wait(lambda: drain_until(a)), "vehicle i's state at port base + i - 1"
        sender.offer(b)
        assert _wait(lambda: drain_until(b))
        for i in range(2):  # nothing else ever arrived: only A, then B, each at its own vehicle's port
            assert all(_matches(g, _expected(a[i])) or _matches(g, _expected(b[i])) for g in got[i])
            last_a = max(k for k, g in enumerate(got[i]) if _matches(g, _expected(a[i])))
            first_b = min(k for k, g in enumerate(got[i]) if _matches(g, _expected(b[i])))
            assert last_a < first_b
    finally:
        sender.close()
    assert not sender._thread.is_alive()
    assert warnings == []


def _ecef(lat: float, lon: float, h: float) -> np.ndarray:
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    return np.array([(n + h) * math.cos(lat) * math.cos(lon), (n + h) * math.cos(lat) * math.sin(lon),
                     (n * (1 - e2) + h) * math.sin(lat)])  # fmt: skip


def test_multiplayer_sends_every_vehicle_to_one_port_under_its_callsign(listeners):
    fg = listeners(1)
    sender = FlightGearSender(FlightGearConfig(multiplayer=Endpoint("127.0.0.1", fg.base), rate_hz=50.0,
                                               model_path="Aircraft/ufo/Models/ufo.xml"), FRAME, (1, 2))  # fmt: skip
    snap = _snapshot(3_000_000, 1.0)
    by_callsign: dict[str, list[bytes]] = {}
    try:
        assert _wait(lambda: sender.wants_snapshot)
        sender.offer(snap)

        def both() -> bool:
            for p in fg.receive(0):
                by_callsign.setdefault(p[24:32].rstrip(b"\0").decode(), []).append(p)
            return {"RUAV1", "RUAV2"} <= set(by_callsign)

        assert _wait(both)
    finally:
        sender.close()
    assert set(by_callsign) == {"RUAV1", "RUAV2"}
    for sample in snap:
        msg = by_callsign[f"RUAV{sample.sysid}"][-1]
        assert msg[:4] == b"FGFS" and struct.unpack_from(">I", msg, 8)[0] == 7
        assert msg[32:60] == b"Aircraft/ufo/Models/ufo.xml\0"
        lat, lon, alt, roll, pitch, yaw = _expected(sample)
        assert np.array(struct.unpack_from(">3d", msg, 144)) == pytest.approx(_ecef(lat, lon, alt), abs=1e-6)
        # the body's nose direction in ECEF, from the angle-axis, against north/east at the vehicle
        r = Rotation.from_rotvec(np.array(struct.unpack_from(">3f", msg, 168), dtype=float))
        nose_ned = Rotation.from_euler("ZYX", [yaw, pitch, roll]).apply([1.0, 0.0, 0.0])
        north = np.array([-math.sin(lat) * math.cos(lon), -math.sin(lat) * math.sin(lon), math.cos(lat)])
        east = np.array([-math.sin(lon), math.cos(lon), 0.0])
        down = -np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
        want = nose_ned[0] * north + nose_ned[1] * east + nose_ned[2] * down
        assert r.apply([1.0, 0.0, 0.0]) == pytest.approx(want, abs=1e-5)


def test_an_unresolvable_host_warns_once_and_sends_nothing():
    warnings: list[str] = []
    sender = FlightGearSender(FlightGearConfig(native=Endpoint("no-such-host.invalid", 5500)), FRAME, (1, 2, 3),
                              warn=warnings.append)  # fmt: skip
    try:
        assert _wait(lambda: not sender._thread.is_alive())
        sender.offer(_snapshot(1000, 0.0))  # the plant may still hand over states: harmless
    finally:
        sender.close()
    assert len(warnings) == 1 and "cannot resolve 'no-such-host.invalid'" in warnings[0]
    assert "\n" not in warnings[0] and warnings[0].startswith("ruav-plant: --flightgear")
    assert sender.packets_sent == 0 and not sender.wants_snapshot


def test_nothing_listening_warns_once_and_keeps_sending(listeners):
    fg = listeners(1)
    port = fg.base
    fg.close()  # now nothing listens there: the kernel answers "port unreachable"
    warnings: list[str] = []
    sender = FlightGearSender(FlightGearConfig(native=Endpoint("127.0.0.1", port), rate_hz=100.0), FRAME, (1,),
                              warn=warnings.append)  # fmt: skip
    try:
        assert _wait(lambda: sender.wants_snapshot)
        sender.offer(_snapshot(1000, 0.0)[:1])
        assert _wait(lambda: len(warnings) == 1)
        ticks = sender.ticks
        assert _wait(lambda: sender.ticks >= ticks + 5)  # still ticking and sending
    finally:
        sender.close()
    assert len(warnings) == 1 and "connection refused" in warnings[0]


def test_a_port_past_65535_skips_that_vehicle_only():
    warnings: list[str] = []
    sender = FlightGearSender(FlightGearConfig(native=Endpoint("127.0.0.1", 65535)), FRAME, (1, 2),
                              warn=warnings.append)  # fmt: skip
    try:
        assert _wait(lambda: any("65536" in w for w in warnings))
    finally:
        sender.close()
    assert [w for w in warnings if "65536" in w] == [
        "ruav-plant: --flightgear 127.0.0.1:65536 (veh2): port out of range; no FlightGear output for it, "
        "the run goes on"]


@pytest.mark.parametrize("text", ["localhost", "host:", ":5500", "host:port", "host:0", "host:70000"])
def test_bad_endpoints_are_one_line_errors(text):
    with pytest.raises(ValueError) as err:
        parse_endpoint(text)
    assert "\n" not in str(err.value) and text in str(err.value)


def test_endpoints():
    assert parse_endpoint("127.0.0.1:5500") == Endpoint("127.0.0.1", 5500)
    assert parse_endpoint("[::1]:5000") == Endpoint("::1", 5000)
    assert parse_endpoint("fg.example.org:5501") == Endpoint("fg.example.org", 5501)


def test_ipv6_destination():
    try:
        rx = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
        rx.bind(("::1", 0))
    except OSError:
        pytest.skip("no IPv6 loopback here")
    rx.settimeout(WAIT_S)
    sender = FlightGearSender(FlightGearConfig(native=parse_endpoint(f"[::1]:{rx.getsockname()[1]}")), FRAME, (1,))
    try:
        assert _wait(lambda: sender.wants_snapshot)
        sample = _snapshot(1000, 0.0)[0]
        sender.offer([sample])
        assert _matches(_decoded(rx.recv(2048)), _expected(sample))
    finally:
        sender.close()
        rx.close()
