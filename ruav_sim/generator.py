"""Seeded scenario families for sweeps, written in the scenario TOML format (docs/plant-world.md, docs/sweep.md).

``generate(family, seed, index)`` is a pure function of its arguments: the case's generator is
``numpy.random.default_rng([seed, family number, index])``. Families:

| family | what |
|---|---|
| static-known | one RUAV across a field of 4-10 cylinders, all on the fence (KNOWN) |
| static-sensed | the same, none on the fence: the range scan is the only way to learn them |
| crossing | 2-16 RUAVs: a swap (antipodal points of a circle, all meeting in the middle) or random crossings |
| movers | one RUAV whose leg 1-3 movers without transponders cross (sensed only) |
| mixed | 2-4 RUAVs, known and sensed cylinders, movers with and without transponders |

Every case is solvable by construction (rejection sampling): every start, waypoint and landing point is at least
``CLEAR_M`` from every cylinder's surface and from every mover's path (its surface), the starts are ``SPACING_M``
apart and so are the landing points; cylinders stand ``GAP_M`` apart (surface to surface), wider than the box the
steering behaviours need (2 x (rotor radius + margin) = 4.75 m), so a way between any two exists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.scenario import Scenario, parse_scenario

FAMILIES = ("static-known", "static-sensed", "crossing", "movers", "mixed")
CLEAR_M = 6.0  # starts, waypoints and landing points from any obstacle surface or mover path
SPACING_M = 10.0  # between starts, and between landing points
GAP_M = 6.0  # between cylinders, surface to surface
MOVER_POLE_GAP_M = 0.5  # between a mover's body and a cylinder, surface to surface, along its whole path
ALT_M = 10.0  # every RUAV flies at this height (so they all meet)
SPEED_M_S = 5.0
HOME = (47.397742, 8.545594, 488.0)
NE = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Cylinder:
    center_ne_m: NE
    radius_m: float
    known: bool


@dataclass(frozen=True, slots=True)
class Mover:
    path_ne_m: tuple[NE, NE]
    speed_m_s: float
    radius_m: float
    transponder: bool


@dataclass(frozen=True, slots=True)
class Route:
    start_ne_m: NE
    waypoints_ne_m: tuple[NE, ...]
    heading_deg: float


class GenerationError(RuntimeError):
    """No solvable case found within the attempts (a family's parameters contradict its rules)."""


def _seg_dist(p: NE, a: NE, b: NE) -> float:
    pa = np.subtract(p, a)
    ab = np.subtract(b, a)
    t = float(np.clip(pa @ ab / max(ab @ ab, 1e-12), 0.0, 1.0))
    return float(np.hypot(*(pa - t * ab)))


def _points(routes: list[Route]) -> list[NE]:
    return [p for r in routes for p in (r.start_ne_m, *r.waypoints_ne_m)]


def _clear_of(points: list[NE], cyl: list[Cylinder], movers: list[Mover]) -> bool:
    for p in points:
        for c in cyl:
            if math.dist(p, c.center_ne_m) - c.radius_m < CLEAR_M:
                return False
        for m in movers:
            if _seg_dist(p, *m.path_ne_m) - m.radius_m < CLEAR_M:
                return False
    return True


def _movers_pass_the_poles(cyl: list[Cylinder], movers: list[Mover]) -> bool:
    """Every mover's path keeps its body MOVER_POLE_GAP_M off every cylinder: a mover does not fly through a
    pole (mixed-s100-00134 had one pass 1.75 m from a 2.21 m pole's center, bodies overlapping)."""
    return all(_seg_dist(c.center_ne_m, *m.path_ne_m) - c.radius_m - m.radius_m >= MOVER_POLE_GAP_M
               for m in movers for c in cyl)  # fmt: skip


def _spaced(points: list[NE], d: float) -> bool:
    return all(math.dist(a, b) >= d for i, a in enumerate(points) for b in points[i + 1:])


def _heading(a: NE, b: NE) -> float:
    return math.degrees(math.atan2(b[1] - a[1], b[0] - a[0]))


def _route(rng: np.random.Generator, length_m: float) -> Route:
    """A leg of ``length_m`` in a random direction through the origin's neighbourhood, with 0-2 bends."""
    a = rng.uniform(0.0, 2.0 * math.pi)
    u = np.array([math.cos(a), math.sin(a)])
    n = np.array([-u[1], u[0]])
    start = -0.5 * length_m * u + rng.uniform(-10.0, 10.0) * n
    bends = int(rng.integers(0, 3))
    pts = []
    for k in range(1, bends + 1):
        pts.append(start + u * length_m * k / (bends + 1) + rng.uniform(-12.0, 12.0) * n)
    pts.append(start + u * length_m + rng.uniform(-10.0, 10.0) * n)
    wps = tuple((float(p[0]), float(p[1])) for p in pts)
    s = (float(start[0]), float(start[1]))
    return Route(s, wps, _heading(s, wps[0]))


def _field(rng: np.random.Generator, routes: list[Route], count: int, known: bool | None,
           span_m: float) -> list[Cylinder]:  # fmt: skip
    """Up to ``count`` cylinders near the routes, clear of their points and of each other."""
    segs = [(a, b) for r in routes for a, b in zip((r.start_ne_m, *r.waypoints_ne_m), r.waypoints_ne_m, strict=False)]
    out: list[Cylinder] = []
    for _ in range(count * 30):
        if len(out) >= count:
            break
        a, b = segs[int(rng.integers(len(segs)))]
        t = rng.uniform(0.2, 0.8)
        side = rng.normal(0.0, span_m)
        ab = np.subtract(b, a)
        u = ab / max(np.hypot(*ab), 1e-9)
        c = np.add(a, t * ab) + side * np.array([-u[1], u[0]])
        r = float(rng.uniform(1.0, 4.0))
        cyl = Cylinder((float(c[0]), float(c[1])), r, bool(rng.random() < 0.5) if known is None else known)
        if not _clear_of(_points(routes), [cyl], []):
            continue
        if any(math.dist(cyl.center_ne_m, o.center_ne_m) - r - o.radius_m < GAP_M for o in out):
            continue
        out.append(cyl)
    return out


def _mover_across(rng: np.random.Generator, route: Route, transponder: bool) -> Mover:
    pts = (route.start_ne_m, *route.waypoints_ne_m)
    k = int(rng.integers(len(pts) - 1))
    a, b = np.array(pts[k]), np.array(pts[k + 1])
    c = a + (b - a) * rng.uniform(0.35, 0.65)
    u = (b - a) / max(np.hypot(*(b - a)), 1e-9)
    ang = math.radians(rng.uniform(50.0, 130.0)) * (1 if rng.random() < 0.5 else -1)
    d = np.array([u[0] * math.cos(ang) - u[1] * math.sin(ang), u[0] * math.sin(ang) + u[1] * math.cos(ang)])
    half = rng.uniform(15.0, 25.0)
    p0, p1 = c - half * d, c + half * d
    return Mover(((float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1]))), float(rng.uniform(1.0, 3.0)),
                 float(rng.uniform(0.8, 2.0)), transponder)  # fmt: skip


def _crossing_routes(rng: np.random.Generator, n: int) -> list[Route]:
    if rng.random() < 0.5:  # a swap: antipodal points of a circle, all meet in the middle
        radius = max(30.0, SPACING_M * n / (2.0 * math.pi) * 1.3)
        a0 = rng.uniform(0.0, 2.0 * math.pi)
        routes = []
        for k in range(n):
            a = a0 + 2.0 * math.pi * k / n + rng.uniform(-0.05, 0.05)
            s = (radius * math.cos(a), radius * math.sin(a))
            g = (-s[0], -s[1])
            routes.append(Route(s, (g,), _heading(s, g)))
        return routes
    return [_route(rng, float(rng.uniform(60.0, 90.0))) for _ in range(n)]


def _ok(routes: list[Route]) -> bool:
    starts = [r.start_ne_m for r in routes]
    ends = [r.waypoints_ne_m[-1] for r in routes]
    return _spaced(starts, SPACING_M) and _spaced(ends, SPACING_M)


def _draw(family: str, rng: np.random.Generator) -> tuple[list[Route], list[Cylinder], list[Mover]]:
    if family in ("static-known", "static-sensed"):
        routes = [_route(rng, float(rng.uniform(60.0, 100.0)))]
        cyl = _field(rng, routes, int(rng.integers(4, 11)), family == "static-known", 5.0)
        return routes, cyl, []
    if family == "crossing":
        return _crossing_routes(rng, int(rng.integers(2, 17))), [], []
    if family == "movers":
        routes = [_route(rng, float(rng.uniform(60.0, 100.0)))]
        return routes, [], [_mover_across(rng, routes[0], False) for _ in range(int(rng.integers(1, 4)))]
    if family == "mixed":
        routes = [_route(rng, float(rng.uniform(60.0, 90.0))) for _ in range(int(rng.integers(2, 5)))]
        cyl = _field(rng, routes, int(rng.integers(3, 8)), None, 6.0)
        movers = [_mover_across(rng, routes[int(rng.integers(len(routes)))], bool(rng.random() < 0.5))
                  for _ in range(int(rng.integers(1, 3)))]  # fmt: skip
        return routes, cyl, movers
    raise ValueError(f"unknown family {family!r} (known: {', '.join(FAMILIES)})")


def generate(family: str, seed: int, index: int, attempts: int = 200) -> str:
    """Case ``index`` of ``family`` under ``seed``, as scenario TOML text (validated by plant.scenario)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r} (known: {', '.join(FAMILIES)})")
    rng = np.random.default_rng([seed, FAMILIES.index(family), index])
    for _ in range(attempts):
        routes, cyl, movers = _draw(family, rng)
        if not _ok(routes) or not _clear_of(_points(routes), cyl, movers) or not _movers_pass_the_poles(cyl, movers):
            continue
        if family.startswith("static") and not cyl:
            continue
        name = case_name(family, seed, index)
        text = to_toml(name, int(rng.integers(0, 2**31 - 1)), routes, cyl, movers)
        parse_scenario(text, f"{name}.toml")  # the loader's checks: a generated case is a valid file
        return text
    raise GenerationError(f"{family} seed {seed} case {index}: no solvable case in {attempts} attempts")


def case_name(family: str, seed: int, index: int) -> str:
    return f"{family}-s{seed}-{index:05d}"


def _f(x: float) -> str:
    return f"{x:.2f}"


def _ne(p: NE) -> str:
    return f"[{_f(p[0])}, {_f(p[1])}]"


def to_toml(name: str, world_seed: int, routes: list[Route], cyl: list[Cylinder], movers: list[Mover]) -> str:
    lines = [f'description = "generated: {name} ({len(routes)} RUAVs, {len(cyl)} cylinders, {len(movers)} movers)"',
             "", "[home]", f"lat_deg = {HOME[0]}", f"lon_deg = {HOME[1]}", f"alt_m = {HOME[2]}", "",
             "[world]", f"seed = {world_seed}", ""]  # fmt: skip
    for i, r in enumerate(routes, start=1):
        wps = ", ".join(f"[{_f(n)}, {_f(e)}, {ALT_M}]" for n, e in r.waypoints_ne_m)
        lines += ["[[vehicle]]", f"sysid = {i}", f"start_ne_m = {_ne(r.start_ne_m)}", f"speed_m_s = {SPEED_M_S}",
                  f"start_heading_deg = {_f(r.heading_deg % 360.0)}", f"waypoints_ne_alt_m = [{wps}]", ""]  # fmt: skip
    for c in cyl:
        lines += ["[[obstacle]]", f"center_ne_m = {_ne(c.center_ne_m)}", f"radius_m = {_f(c.radius_m)}",
                  f"known = {'true' if c.known else 'false'}", ""]  # fmt: skip
    for m in movers:
        lines += ["[[obstacle]]", f"path_ne_m = [{_ne(m.path_ne_m[0])}, {_ne(m.path_ne_m[1])}]",
                  f"speed_m_s = {_f(m.speed_m_s)}", f"radius_m = {_f(m.radius_m)}",
                  f"transponder = {'true' if m.transponder else 'false'}", f"alt_m = {ALT_M}", ""]  # fmt: skip
    return "\n".join(lines)


def check_solvable(scenario: Scenario) -> list[str]:
    """What breaks the family rules in a loaded scenario ([] when none): the generator's own test."""
    problems = []
    pts = [p for v in scenario.vehicles for p in (v.start_ne_m, *[w[:2] for w in v.waypoints_ne_alt_m])]
    for p in pts:
        for o in scenario.static_obstacles:
            if math.dist(p, o.center_ne_m) - o.radius_m < CLEAR_M - 0.02:
                problems.append(f"{p} within {CLEAR_M} m of the cylinder at {o.center_ne_m}")
        for m in scenario.moving_obstacles:
            for a, b in zip(m.path_ne_m, m.path_ne_m[1:], strict=False):
                if _seg_dist(p, a, b) - m.radius_m < CLEAR_M - 0.02:
                    problems.append(f"{p} within {CLEAR_M} m of a mover's path")
    s = scenario.static_obstacles
    for i, a in enumerate(s):
        for b in s[i + 1:]:
            if math.dist(a.center_ne_m, b.center_ne_m) - a.radius_m - b.radius_m < GAP_M - 0.02:
                problems.append(f"cylinders at {a.center_ne_m} and {b.center_ne_m} closer than {GAP_M} m")
    starts = [v.start_ne_m for v in scenario.vehicles]
    ends = [v.waypoints_ne_alt_m[-1][:2] for v in scenario.vehicles]
    if not _spaced(starts, SPACING_M - 0.02) or not _spaced(ends, SPACING_M - 0.02):
        problems.append(f"starts or landing points closer than {SPACING_M} m")
    return problems
