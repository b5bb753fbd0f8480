"""The import rules of docs/architecture.md, checked on the source: every import statement of every module (inside
functions and TYPE_CHECKING blocks too), read with ``ast``, so a rule broken anywhere fails here with its line."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hil_bridge", "plant", "fcc", "gcs", "ruav_sim")
FIRST_PARTY = frozenset({*PACKAGES, "tools", "tests"})

# What each package may import of the project (anything else first-party is a violation). ruav_sim, tools and
# tests may import all packages.
ALLOWED = {
    "hil_bridge": ("hil_bridge",),
    "plant": ("plant", "hil_bridge"),
    "fcc": ("fcc", "hil_bridge"),
    "gcs": ("gcs", "hil_bridge.mavlink_policy"),  # of the link layer only the shared MAVLink policy
    "ruav_sim": ("ruav_sim", "hil_bridge", "plant", "fcc", "gcs"),
    "tools": ("hil_bridge", "plant", "fcc", "gcs", "ruav_sim"),  # scripts: `tools` itself is not a package
    "tests": ("tests", "hil_bridge", "plant", "fcc", "gcs", "ruav_sim"),
}

# The pure modules: computation only, time passed in, no I/O.
PURE = (
    "fcc/estimation", "fcc/control", "fcc/guidance", "fcc/avoidance", "fcc/mission", "fcc/commander.py",
    "fcc/nav_state.py", "fcc/core.py", "plant/dynamics", "plant/world.py", "plant/sensors.py", "plant/simulation.py",
    "hil_bridge/contract.py", "hil_bridge/geo.py",
)  # fmt: skip
NOT_PURE = ("plant/dynamics/jsbsim_model.py",)  # the JSBSim adapter loads its aircraft files
IO_MODULES = frozenset({
    "os", "io", "pathlib", "shutil", "tempfile", "socket", "select", "selectors", "serial", "subprocess",
    "threading", "multiprocessing", "concurrent", "asyncio", "pty", "termios", "tty", "fcntl", "signal", "time",
    "sqlite3", "pymavlink.mavutil",
})  # fmt: skip

# MAVLink stays at the edges. The FCC modules that read or write wire values, and why each is one: the GCS endpoint
# (MAVLink messages to and from the GCS), the node (the process: the HIL link, its HEARTBEAT), the stored mission
# items (decode MISSION_ITEM_INT's command and frame), the mission package's front (re-exports the items' protocol
# API, validate_item/validate_plan, which answer in MAV_MISSION_RESULT codes) and `python -m fcc` (runs the node).
# Every other fcc module is inner: it imports no pymavlink, and of an edge module only its domain names.
FCC_EDGES = ("fcc/gcs_link", "fcc/node.py", "fcc/mission/items.py", "fcc/mission/__init__.py", "fcc/__main__.py")
INNER_MAY_TAKE = {
    "hil_bridge.mavlink_policy": frozenset({"FlightMode"}),  # the modes' table, shared with the gcs library
    "fcc.mission.items": frozenset({"MissionItem", "MissionCommand", "FenceCircle", "FencePolygon", "FenceExclusion",
                                    "fence_exclusions"}),  # fmt: skip
    "fcc.mission": frozenset({"MissionItem", "MissionSequencer"}),
    "fcc.gcs_link": frozenset(),
    "fcc.node": frozenset(),
}
WIRE_MODULES = ("pymavlink",)


def modules(where: str) -> list[Path]:
    base = ROOT / where
    return sorted(base.rglob("*.py")) if base.is_dir() else [base]


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imports(path: Path) -> Iterator[tuple[int, str]]:
    return imports_in(path.read_text(), module_name(path), path.name == "__init__.py")


def imports_in(source: str, module: str, is_package: bool = False) -> Iterator[tuple[int, str]]:
    """(line, dotted name) of everything a module imports; ``from a import b`` gives ``a`` and ``a.b``; relative
    imports resolved against ``module``."""
    for line, base, name in import_statements(source, module, is_package):
        yield line, base
        if name is not None:
            yield line, f"{base}.{name}"


def import_statements(source: str, module: str, is_package: bool = False) -> Iterator[tuple[int, str, str | None]]:
    """(line, module, name) for each name of ``from module import name``, (line, module, None) for ``import
    module``; relative imports resolved against ``module``."""
    tree = ast.parse(source, module)
    package = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, None
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                head = package[: len(package) - node.level + 1]
                base = ".".join([*head, base] if base else head)
            for alias in node.names:
                yield node.lineno, base, alias.name


def covered(name: str, allowed: tuple[str, ...] | frozenset[str]) -> bool:
    return any(name == a or name.startswith(a + ".") for a in allowed)


def violations_of_the_layering() -> list[str]:
    found = []
    for owner, allowed in ALLOWED.items():
        for path in modules(owner):
            for line, name in imports(path):
                top = name.split(".")[0]
                if top not in FIRST_PARTY:
                    continue
                # `from hil_bridge import mavlink_policy` names the package first: judge the full name then
                if top == "hil_bridge" and name == "hil_bridge" and owner == "gcs":
                    continue
                if not covered(name, allowed):
                    found.append(f"{path.relative_to(ROOT)}:{line}: {owner} imports {name}")
    return found


def violations_of_purity() -> list[str]:
    found = []
    not_pure = {ROOT / p for p in NOT_PURE}
    for where in PURE:
        for path in modules(where):
            if path in not_pure:
                continue
            for line, name in imports(path):
                if covered(name, IO_MODULES):
                    found.append(f"{path.relative_to(ROOT)}:{line}: a pure module imports {name}")
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "open":
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: a pure module calls open()")
    return found


def inner_fcc_modules() -> list[Path]:
    edges = {p for where in FCC_EDGES for p in modules(where)}
    return [p for p in modules("fcc") if p not in edges]


def taken_from_edges(source: str, module: str, is_package: bool = False) -> Iterator[tuple[int, str, str | None]]:
    """(line, edge module, name taken) for every import from an edge module of INNER_MAY_TAKE; name None when the
    whole module is imported (``import fcc.mission.items``, ``from fcc.mission import items``), wire tables and all."""
    for line, base, name in import_statements(source, module, is_package):
        if name is not None and f"{base}.{name}" in INNER_MAY_TAKE:
            yield line, f"{base}.{name}", None
        elif base in INNER_MAY_TAKE:
            yield line, base, name


def wire_leaks_in(source: str, module: str, is_package: bool = False) -> list[str]:
    found = []
    for line, name in imports_in(source, module, is_package):
        if covered(name, WIRE_MODULES):
            found.append(f"{line}: an inner FCC module imports {name} (MAVLink stays at the edges)")
    for line, edge, taken in taken_from_edges(source, module, is_package):
        if taken is None or taken not in INNER_MAY_TAKE[edge]:
            found.append(f"{line}: an inner FCC module takes {taken or 'all'} from the edge {edge}")
    return found


def violations_of_the_edges() -> list[str]:
    found = []
    for path in inner_fcc_modules():
        leaks = wire_leaks_in(path.read_text(), module_name(path), path.name == "__init__.py")
        found += [f"{path.relative_to(ROOT)}:{leak}" for leak in leaks]
    return found


def test_inner_fcc_modules_import_no_mavlink() -> None:
    """The flight logic works on domain types: only the edges (FCC_EDGES) import pymavlink, and the inner modules
    take only domain names from them (MissionCommand, not the MAV_CMD tables)."""
    assert violations_of_the_edges() == []


def test_the_edge_rule_covers_the_inner_modules_and_finds_planted_leaks() -> None:
    inner = {str(p.relative_to(ROOT)) for p in inner_fcc_modules()}
    must = {"fcc/commander.py", "fcc/core.py", "fcc/mission/sequencer.py", "fcc/nav_state.py"}
    assert must <= inner and not any(p.startswith(("fcc/gcs_link/", "fcc/mission/items")) for p in inner)
    for package in ("fcc/control", "fcc/estimation", "fcc/guidance", "fcc/avoidance"):
        assert {str(p.relative_to(ROOT)) for p in modules(package)} <= inner
    assert wire_leaks_in("from pymavlink.dialects.v20 import common as mavlink\n", "fcc.commander")
    assert wire_leaks_in("def f():\n    import pymavlink\n", "fcc.guidance.planted")
    assert wire_leaks_in("from fcc.mission.items import NAV_COMMANDS\n", "fcc.commander")
    assert wire_leaks_in("from hil_bridge.mavlink_policy import RELATIVE_ALT_FRAMES\n", "fcc.core")
    assert wire_leaks_in("import fcc.mission.items\n", "fcc.commander")
    assert wire_leaks_in("from .items import MISSION\n", "fcc.mission.sequencer")
    fine = "from fcc.mission.items import MissionCommand, MissionItem\nfrom hil_bridge.mavlink_policy import FlightMode"
    assert wire_leaks_in(fine, "fcc.commander") == []


def test_every_package_imports_only_what_the_layering_allows() -> None:
    """fcc and plant import hil_bridge, never each other; gcs imports no fcc, plant or ruav_sim, and of hil_bridge
    only the MAVLink policy; hil_bridge imports none of them; no package imports ruav_sim, tools or tests."""
    assert violations_of_the_layering() == []


def test_the_pure_modules_do_no_io() -> None:
    assert violations_of_purity() == []


def test_the_rules_see_every_module() -> None:
    counted = {owner: len(modules(owner)) for owner in ALLOWED}
    assert counted["fcc"] >= 25 and counted["plant"] >= 12 and counted["gcs"] >= 12 and counted["hil_bridge"] >= 8
    pure = [p for where in PURE for p in modules(where)]
    assert len(pure) >= 25 and all(p.exists() for p in pure)


def test_the_checker_finds_a_planted_violation() -> None:
    """The checker itself: imports inside functions and relative ones are seen."""
    source = "import math\n\ndef f():\n    from plant.world import World\n    import plant\n    from .. import gcs\n"
    names = [n for _, n in imports_in(source, "fcc.avoidance.planted")]
    assert "plant.world" in names and "plant" in names and "fcc.gcs" in names
    assert not covered("plant.world", ALLOWED["fcc"]) and covered("hil_bridge.geo", ALLOWED["fcc"])
    assert not covered("hil_bridge.contract", ALLOWED["gcs"]) and covered("hil_bridge.mavlink_policy", ALLOWED["gcs"])


def import_cycles(package: str) -> list[list[str]]:
    """Cycles among a package's modules (its ``__init__`` aside, which gathers them)."""
    paths = [p for p in modules(package) if p.name != "__init__.py"]
    names = {module_name(p) for p in paths}
    graph = {module_name(p): sorted({n for _, n in imports(p) if n in names} - {module_name(p)}) for p in paths}
    cycles: list[list[str]] = []
    state: dict[str, int] = {}  # 1 on the path, 2 done

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in graph[node]:
            if state.get(nxt) == 1:
                cycles.append([*path[path.index(nxt):], nxt])
            elif nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    return cycles


def test_no_import_cycles_in_any_package() -> None:
    """A module's place in its package is clear: e.g. gcs's link below vehicle (wait_vehicle is vehicle's)."""
    assert {package: import_cycles(package) for package in PACKAGES} == {package: [] for package in PACKAGES}
