"""Inputs the fuzz found dangerous (tools/mavfuzz.py): refused and counted, the FCC flying on."""

from __future__ import annotations

import math
from dataclasses import replace

from fcc.core import CLOCK_RESYNC_SAMPLES, FlightComputer, _scan_ok, _traffic_ok
from hil_bridge.contract import ObstacleScan, SensorSample, TrafficReport
from plant.scenario import default_scenario
from plant.simulation import Simulation


def _samples(n: int, seed: int = 1) -> list[SensorSample]:
    sim = Simulation(default_scenario(1), seed=seed)
    out = []
    while len(out) < n:
        out += [v for v in sim.outputs()[1] if isinstance(v, SensorSample)]
        sim.run_step({})
    return out[:n]


def test_a_far_future_sample_time_is_refused_and_the_clock_kept() -> None:
    fc = FlightComputer()
    good = _samples(300)
    for s in good[:50]:
        fc.on_sensor(s)
    before = fc.clock.time_usec
    fc.on_sensor(replace(good[50], time_usec=2**64 - 1))
    assert fc.clock.time_usec == before and fc.counters.sensor_rejected == 1
    for s in good[51:]:
        fc.on_sensor(s)
    assert fc.clock.time_usec == good[-1].time_usec and fc.counters.clock_resyncs == 0


def test_a_clock_pushed_ahead_is_resynchronised_from_the_stream() -> None:
    fc = FlightComputer()
    good = _samples(50 + CLOCK_RESYNC_SAMPLES + 50)
    for s in good[:50]:
        fc.on_sensor(s)
    fc.on_sensor(replace(good[50], time_usec=good[50].time_usec + 10**12))  # plausible, but far ahead
    for s in good[51:]:
        fc.on_sensor(s)
    assert fc.counters.clock_resyncs == 1
    assert fc.clock.time_usec == good[-1].time_usec, "the stream's time again"
    assert fc.estimator.last_time_usec == good[-1].time_usec, "the estimator restarted on it"


def test_impossible_scans_and_traffic_are_refused() -> None:
    scan = ObstacleScan(time_usec=1, distances_m=(5.0,) * 72)
    assert not _scan_ok(replace(scan, increment_deg=math.inf))
    assert _scan_ok(scan) and _scan_ok(replace(scan, distances_m=(math.nan,) * 72)), "NaN is 'unknown'"
    assert _scan_ok(replace(scan, distances_m=(math.inf,) * 72)), "inf is 'nothing within range'"
    for bad in (replace(scan, increment_deg=math.nan), replace(scan, angle_offset_deg=math.inf),
                replace(scan, max_distance_m=-1.0), replace(scan, distances_m=(-1.0,) * 72)):  # fmt: skip
        assert not _scan_ok(bad)
    t = TrafficReport(icao_address=1, lat_deg=47.0, lon_deg=8.0, altitude_msl_m=500.0, course_rad=0.0,
                      ground_speed_m_s=5.0)  # fmt: skip
    assert _traffic_ok(t)
    for bad in (replace(t, lat_deg=math.nan), replace(t, lon_deg=400.0), replace(t, ground_speed_m_s=math.inf),
                replace(t, course_rad=math.nan)):  # fmt: skip
        assert not _traffic_ok(bad)
