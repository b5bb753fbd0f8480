"""The avoidance seam (fcc.avoidance.base) and the algorithms beside the steering behaviours: Khatib's potential
field and ORCA through RVO2, flown by a point mass (5 m/s, 3 m/s^2, 50 Hz) on the FCC's own leg guidance, as the
commander calls them; OA_ALGO selects them through the parameter registry, and a PARAM_SET keeps what they hold.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fcc.avoidance import (
    ALGORITHMS,
    SAFETY_MARGIN_M,
    SENSED,
    TRAFFIC,
    ApfParams,
    AvoidanceCommand,
    AvoidanceParams,
    AvoiderProtocol,
    NoAvoider,
    ObstacleSet,
    OrcaAvoider,
    OrcaParams,
    PotentialFieldAvoider,
    SteeringAvoider,
    algorithm_code,
    make_avoider,
)
from fcc.avoidance.orca import circle_polygon
from fcc.core import FlightComputer
from fcc.guidance import GuidanceParams, leg_guidance

R_VEH = AvoidanceParams().vehicle_radius_m
DT_S, V_MAX, A_MAX = 0.02, 5.0, 3.0


class PointMass:
    def __init__(self, start: tuple[float, float], end: tuple[float, float], avoider: AvoiderProtocol) -> None:
        self.start, self.end, self.avoider = start, end, avoider
        self.p, self.v = start, (0.0, 0.0)
        self.yaw = math.atan2(end[1] - start[1], end[0] - start[0])
        self.max_lateral_m = 0.0

    def step(self, obstacles: ObstacleSet, now_usec: int) -> None:
        g = leg_guidance(self.start, self.end, self.p, self.v, self.yaw, V_MAX, V_MAX, GuidanceParams())
        self.yaw = g.yaw_rad
        cmd = self.avoider.update(self.p, self.v, g.velocity_ne_m_s, obstacles, now_usec, V_MAX, self.end)
        vn, ve = cmd.velocity_ne_m_s
        dvn, dve = vn - self.v[0], ve - self.v[1]
        k = min(1.0, A_MAX * DT_S / max(math.hypot(dvn, dve), 1e-12))
        vn, ve = self.v[0] + k * dvn, self.v[1] + k * dve
        s = math.hypot(vn, ve)
        if s > V_MAX:
            vn, ve = vn * V_MAX / s, ve * V_MAX / s
        self.v = (vn, ve)
        self.p = (self.p[0] + vn * DT_S, self.p[1] + ve * DT_S)
        ax, ay = self.end[0] - self.start[0], self.end[1] - self.start[1]
        off = abs((self.p[0] - self.start[0]) * ay - (self.p[1] - self.start[1]) * ax) / math.hypot(ax, ay)
        self.max_lateral_m = max(self.max_lateral_m, off)

    @property
    def arrived(self) -> bool:
        return math.hypot(self.p[0] - self.end[0], self.p[1] - self.end[1]) < 1.5


def fly_past_cylinder(avoider: AvoiderProtocol, offset_m: float, seconds: float = 40.0) -> tuple[float, PointMass]:
    """North 80 m past a 2.5 m cylinder 40 m ahead, ``offset_m`` east of the leg; the minimum clearance."""
    c, r = (40.0, offset_m), 2.5
    obs = ObstacleSet.build([c], [r])
    veh = PointMass((0.0, 0.0), (80.0, 0.0), avoider)
    clearance = math.inf
    for i in range(int(seconds / DT_S)):
        veh.step(obs, i * 20_000)
        clearance = min(clearance, math.hypot(veh.p[0] - c[0], veh.p[1] - c[1]) - r - R_VEH)
        if veh.arrived:
            break
    return clearance, veh


def fly_head_on(make, offset_m: float, seconds: float = 40.0) -> tuple[float, PointMass, PointMass]:
    """Two vehicles on reciprocal legs, each seeing the other as ADS-B traffic; the minimum clearance."""
    a = PointMass((0.0, 0.0), (60.0, 0.0), make())
    b = PointMass((60.0, offset_m), (0.0, offset_m), make())
    clearance = math.inf
    for i in range(int(seconds / DT_S)):
        us = i * 20_000
        seen_by_a = ObstacleSet.build([b.p], [R_VEH], [b.v], TRAFFIC, us, [2], us)
        seen_by_b = ObstacleSet.build([a.p], [R_VEH], [a.v], TRAFFIC, us, [1], us)
        a.step(seen_by_a, us)
        b.step(seen_by_b, us)
        clearance = min(clearance, math.hypot(a.p[0] - b.p[0], a.p[1] - b.p[1]) - 2 * R_VEH)
        if a.arrived and b.arrived:
            break
    return clearance, a, b


# ORCA keeps the full margin (its agent radius is vehicle + margin); the field trades some of it against the
# attraction (rho is measured from the expanded circle, and the push balances the pull about half a metre out).
ALGOS = {
    "apf": (lambda: PotentialFieldAvoider(ApfParams()), 1.0),
    "orca": (lambda: OrcaAvoider(OrcaParams()), 1.0),
}


@pytest.mark.parametrize("name", sorted(ALGOS))
@pytest.mark.parametrize("offset_m", [0.5, -1.0])
def test_static_cylinder_ahead_deviates_and_clears(name: str, offset_m: float) -> None:
    make, min_clear = ALGOS[name]
    clearance, veh = fly_past_cylinder(make(), offset_m)
    assert veh.arrived, f"{name} did not reach the leg's end: at {veh.p}"
    assert clearance >= min_clear, f"{name}: clearance {clearance:.2f} m"
    assert veh.max_lateral_m > 2.0, "it deviated from the leg"
    blind, _ = fly_past_cylinder(NoAvoider(), offset_m)
    assert blind < 0.0, "without avoidance the same flight hits the cylinder: the test is not vacuous"


# Khatib's field has no velocity term: at a 10 m/s closing speed it acts too late for a nearly head-on pair (0.3 m
# offset: contact), so its pair is offset 2 and 3 m; ORCA's velocity obstacles handle the near head-on one.
ORCA_HEAD_ON_OFFSETS_M = (0.3, 1.0, 2.0)


@pytest.mark.parametrize(("name", "offset_m"), [("apf", 2.0), ("apf", 3.0)] +
                         [("orca", x) for x in ORCA_HEAD_ON_OFFSETS_M])  # fmt: skip
def test_head_on_pair_deviates_and_clears(name: str, offset_m: float) -> None:
    make, min_clear = ALGOS[name]
    clearance, a, b = fly_head_on(make, offset_m)
    assert a.arrived and b.arrived, f"{name}: {a.p} {b.p}"
    assert clearance >= min_clear, f"{name}: clearance {clearance:.2f} m"
    assert a.max_lateral_m > 0.5 and b.max_lateral_m > 0.5
    blind, _, _ = fly_head_on(NoAvoider, 0.3)
    assert blind < 0.0


def orca_head_on_outcomes() -> list[list]:
    """Every ORCA head-on pair's outcome, exactly: clearance, arrivals, final positions."""
    out = []
    for offset_m in ORCA_HEAD_ON_OFFSETS_M:
        clearance, a, b = fly_head_on(ALGOS["orca"][0], offset_m)
        out.append([offset_m, clearance, a.arrived, b.arrived, *a.p, *b.p])
    return out


# Two heaps with another history: scipy.signal imported first (what flipped the pair while pyrvo's clear_agents
# left freed agents in RVO2's k-d tree), and glibc's malloc without its per-thread cache (freed memory reused in
# another order).
OTHER_PROCESSES = {
    "after-scipy-signal": ("import scipy.signal", {}),
    "no-malloc-tcache": ("", {"GLIBC_TUNABLES": "glibc.malloc.tcache_count=0"}),
}


@pytest.mark.parametrize("process", sorted(OTHER_PROCESSES))
def test_orca_head_on_pair_does_not_depend_on_the_process(process: str) -> None:
    """The same pairs flown in a fresh interpreter whose heap has another history give the same figures, bit for
    bit: RVO2 reads no freed memory (docs/avoidance.md, "ORCA's head-on pair and pyrvo's clear_agents")."""
    imports, env = OTHER_PROCESSES[process]
    code = (f"{imports}\nimport json, sys\nsys.path.insert(0, {str(Path(__file__).parent)!r})\n"
            "from test_avoiders import orca_head_on_outcomes\nprint(json.dumps(orca_head_on_outcomes()))")  # fmt: skip
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**os.environ, **env}, check=False)  # fmt: skip
    assert run.returncode == 0, run.stderr
    there = json.loads(run.stdout.splitlines()[-1])
    here = orca_head_on_outcomes()
    assert there == here
    assert all(arrived_a and arrived_b and clearance >= 1.0 for _, clearance, arrived_a, arrived_b, *_ in here)


def test_orca_reuses_its_agents_as_traffic_comes_and_goes() -> None:
    """Traffic appearing and vanishing (3, 1, 2, 0, 3 targets) over the same static cluster: one simulator, and each
    cycle's command the one a simulator built afresh for that picture gives (pyrvo's clear_agents, which left the
    deleted agents in RVO2's k-d tree, would have put phantom targets in it)."""
    reused = OrcaAvoider()
    targets = [(8.0, 1.0, 0.0, -3.0), (12.0, -2.0, -1.0, 0.5), (20.0, 4.0, -4.0, -1.0)]  # n, e, vn, ve

    def picture(count: int) -> ObstacleSet:
        t = targets[:count]
        return ObstacleSet.build([(15.0, 6.0)] + [(n, e) for n, e, _, _ in t], [2.0] + [R_VEH] * count,
                                 [(0.0, 0.0)] + [(vn, ve) for _, _, vn, ve in t], [SENSED] + [TRAFFIC] * count,
                                 0, [5] + list(range(10, 10 + count)), 0)  # fmt: skip

    commands = []
    for k, count in enumerate([3, 1, 2, 0, 3, 1]):
        obs = picture(count)
        for step in range(3):
            args = ((0.1 * k, 0.0), (4.0, 0.5), (5.0, 0.0), obs, 20_000 * step, 5.0, (80.0, 0.0))
            got = reused.update(*args)
            assert got == OrcaAvoider().update(*args), f"{count} targets, step {step}"
            commands.append(got)
    assert reused.builds == 1, "the static cluster did not change: the agents were reused"
    assert any(c.active for c in commands) and len({c.velocity_ne_m_s for c in commands}) > 3


def test_apf_dead_ahead_is_its_local_minimum() -> None:
    """The classic weakness, kept: exactly dead ahead the repulsion balances the attraction and the vehicle stops
    short of the cylinder (safe, but it never arrives)."""
    clearance, veh = fly_past_cylinder(PotentialFieldAvoider(), 0.0)
    assert not veh.arrived and clearance > 0.0 and math.hypot(*veh.v) < 0.1
    assert veh.max_lateral_m < 0.01


def test_apf_and_orca_pass_the_command_through_with_nothing_near() -> None:
    far = ObstacleSet.build([(200.0, 200.0)], [1.0])
    for avoider in (PotentialFieldAvoider(), OrcaAvoider()):
        out = avoider.update((0.0, 0.0), (5.0, 0.0), (5.0, 0.0), far, 0, 5.0, (80.0, 0.0))
        assert not out.active and out.velocity_ne_m_s == (5.0, 0.0)


def test_orca_polygon_covers_the_circle_counter_clockwise() -> None:
    pts = np.array(circle_polygon((10.0, -4.0), 2.0, 12))  # (east, north)
    edge_mid = 0.5 * (pts + np.roll(pts, -1, axis=0))
    assert np.hypot(edge_mid[:, 0] + 4.0, edge_mid[:, 1] - 10.0).min() == pytest.approx(2.0)
    area2 = np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
    assert area2 > 0.0, "counter-clockwise, as RVO2 wants"


# --- selection by OA_ALGO, and PARAM_SET -------------------------------------------------------------------


def test_oa_algo_selects_the_implementation_and_names_are_checked() -> None:
    fc = FlightComputer()
    assert isinstance(fc.commander.avoider, SteeringAvoider), "steering is the default"
    for name, kind in (("apf", PotentialFieldAvoider), ("orca", OrcaAvoider), ("none", NoAvoider),
                       ("steering", SteeringAvoider)):  # fmt: skip
        fc.params.set("OA_ALGO", ALGORITHMS[name])
        fc.apply_params()
        assert type(fc.commander.avoider) is kind
    fc.params.set("OA_ENABLE", 0)
    fc.apply_params()
    assert isinstance(fc.commander.avoider, NoAvoider)
    with pytest.raises(ValueError, match="unknown avoider 'rrt'"):
        algorithm_code("rrt")
    assert isinstance(make_avoider(None), NoAvoider)


def test_one_margin_in_code_and_in_the_parameter() -> None:
    fc = FlightComputer()
    assert fc.params.get("OA_MARGIN_M") == SAFETY_MARGIN_M == AvoidanceParams().safety_margin_m
    assert ApfParams().safety_margin_m == OrcaParams().safety_margin_m == SAFETY_MARGIN_M


def test_param_set_mid_pass_keeps_the_obstacle_held() -> None:
    fc = FlightComputer()
    avoider = fc.commander.avoider
    assert isinstance(avoider, SteeringAvoider)
    obs = ObstacleSet.build([(15.0, 0.5)], [2.0])
    out = avoider.update((0.0, 0.0), (5.0, 0.0), (5.0, 0.0), obs, 0)
    assert out.active and avoider.holding is not None
    held = avoider.holding
    fc.params.set("NAV_TUBE_M", 3.0)  # any parameter
    fc.apply_params()
    fc.params.set("OA_MARGIN_M", 2.0)  # or one of the avoider's own
    fc.apply_params()
    assert fc.commander.avoider is avoider and avoider.holding == held, "not rebuilt in the middle of the pass"
    assert avoider.params.safety_margin_m == 2.0, "but it took the new value"


def test_orca_builds_its_polygons_again_only_when_the_static_obstacles_change() -> None:
    orca = OrcaAvoider()

    def picture(center_n: float, mover_e: float) -> ObstacleSet:
        return ObstacleSet.build([(center_n, 0.5), (20.0, mover_e)], [2.0, R_VEH], [(0.0, 0.0), (0.0, 1.0)],
                                 [SENSED, TRAFFIC], 0, [5, 9], 0)  # fmt: skip

    for k in range(5):  # new pictures: the scan cluster jitters, the traffic moves
        orca.update((0.0, 0.0), (5.0, 0.0), (5.0, 0.0), picture(15.0 + 0.02 * k, -10.0 + k), 0, 5.0, (80.0, 0.0))
    assert orca.builds == 1
    out = orca.update((0.0, 0.0), (5.0, 0.0), (5.0, 0.0), picture(16.0, -5.0), 0, 5.0, (80.0, 0.0))
    assert orca.builds == 2 and not out.active, "rebuilt: the cluster moved by more than the tolerance"


class _Fixed:
    """An avoider that always commands one velocity (how the commander points the nose, whatever the algorithm), or
    with None passes the guidance's through, inactive."""

    def __init__(self, velocity_ne_m_s: tuple[float, float] | None) -> None:
        self.params, self.velocity = None, velocity_ne_m_s

    def update(self, *args: object, **kwargs: object) -> AvoidanceCommand:
        if self.velocity is None:
            return AvoidanceCommand(velocity_ne_m_s=args[2], active=False)
        return AvoidanceCommand(velocity_ne_m_s=self.velocity, active=True)

    def reset(self) -> None:
        pass


def test_the_nose_follows_an_avoiding_course_but_not_one_that_backs_off() -> None:
    from fcc.commander import Commander
    from fcc.nav_state import NavState

    nav = NavState(0, (0.0, 0.0, -10.0), (4.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    picture = ObstacleSet.build([(10.0, 0.0)], [1.0])
    yaws = {}
    for name, command in (("aside", (3.0, 3.0)), ("back", (-3.0, 1.0)), ("slow", (0.2, 0.1))):
        c = Commander()
        c.avoider, c.picture = _Fixed(command), picture
        sp = c._fly_to(nav, (60.0, 0.0), -10.0, stop=True)
        assert sp.velocity_ne_m_s == command
        yaws[name] = sp.yaw_rad
    assert yaws["aside"] == pytest.approx(math.radians(45.0))  # along the avoiding course
    assert yaws["back"] == pytest.approx(0.0, abs=1e-9)  # backing off: the nose stays on the leg (north)
    assert yaws["slow"] == pytest.approx(0.0, abs=1e-9)  # too slow to have a course


def test_the_leg_goes_on_from_where_the_avoidance_ends() -> None:
    """Once the avoider lets go, the leg restarts at the vehicle: straight for its end, not back onto the old line."""
    from fcc.commander import Commander
    from fcc.nav_state import NavState

    def at(n: float, e: float) -> NavState:
        return NavState(0, (n, e, -10.0), (5.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    c = Commander()
    c.avoider, c.picture = _Fixed((3.0, 3.0)), ObstacleSet.build([(10.0, 0.0)], [1.0])
    c._leg_start = (0.0, 0.0)
    c._fly_to(at(10.0, 8.0), (60.0, 0.0), -10.0, stop=True)  # avoiding, 8 m east of the leg
    assert c._leg_start == (0.0, 0.0), "the leg is kept while the avoider flies"
    c.avoider = _Fixed(None)
    sp = c._fly_to(at(20.0, 8.0), (60.0, 0.0), -10.0, stop=True)  # let go at (20, 8)
    assert c._leg_start == (20.0, 8.0)
    sp = c._fly_to(at(21.0, 8.0), (60.0, 0.0), -10.0, stop=True)
    assert math.atan2(sp.velocity_ne_m_s[1], sp.velocity_ne_m_s[0]) == pytest.approx(math.atan2(-8.0, 39.0), abs=0.02)
    assert c._leg_start == (20.0, 8.0), "and only once"
    # NAV_OA_RESTART 0: back onto the line it left
    from fcc.commander import CommanderParams

    kept = Commander(CommanderParams(restart_leg_after_avoid=False))
    kept.avoider, kept.picture, kept._leg_start = _Fixed((3.0, 3.0)), c.picture, (0.0, 0.0)
    kept._fly_to(at(10.0, 8.0), (60.0, 0.0), -10.0, stop=True)
    kept.avoider = _Fixed(None)
    kept._fly_to(at(20.0, 8.0), (60.0, 0.0), -10.0, stop=True)
    assert kept._leg_start == (0.0, 0.0)
