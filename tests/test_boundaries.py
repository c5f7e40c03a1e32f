"""Architecture rules, checked by walking the imports of every module.

- which room may import which (docs/architecture.md draws them): `swarm_common` imports
  no other package of ours; `vehicle_sim` only `swarm_common`; inside `gcs_planner` the
  rooms stack `methods` < `report` < `offline` < `live`, with `view` beside `live` and `cli`
  on top; the planner never imports the simulator; only `swarm_loopback`, the in-process
  harness, joins the two halves;
- the pure core (mission, geometry, algorithm, protocol, simulated vehicle) imports no
  socket, asyncio, threading, select, time or stdlib random: time and randomness come in as
  parameters, which is what makes lockstep tests and deterministic replays possible;
- the planner's live side never reads the ground truth.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("swarm_common", "gcs_planner", "vehicle_sim", "swarm_loopback")
IO_MODULES = {"socket", "asyncio", "threading", "select", "selectors", "time", "random"}
# modules allowed to touch sockets, clocks or processes: the edges
EDGES = {
    "swarm_common/dialect/__init__.py",  # generates code on disk once
    "gcs_planner/offline/bench.py",  # a process pool and the wall clock for the speed figures
    "gcs_planner/live/transport.py", "gcs_planner/live/run.py", "gcs_planner/live/demo.py",
    "gcs_planner/live/playback.py",
    "gcs_planner/live/sitl.py",  # starts ArduCopter SITL processes
    "gcs_planner/view/server.py",  # the browser view's web server
    "vehicle_sim/server.py", "vehicle_sim/cli.py", "vehicle_sim/payload_link.py",
}
EDGE_FOLDERS = ("gcs_planner/cli/",)  # the command line wires everything to the world

# room -> the rooms it may import (its own always included)
ALLOWED = {
    "swarm_common": set(),
    "vehicle_sim": {"swarm_common"},
    "gcs_planner": set(),  # the package's own __init__
    "gcs_planner.methods": {"swarm_common"},
    "gcs_planner.report": {"swarm_common", "gcs_planner.methods"},
    "gcs_planner.offline": {"swarm_common", "gcs_planner.methods", "gcs_planner.report"},
    "gcs_planner.live": {"swarm_common", "gcs_planner.methods", "gcs_planner.report",
                         "gcs_planner.offline"},
    "gcs_planner.view": {"swarm_common", "gcs_planner.methods", "gcs_planner.report",
                         "gcs_planner.offline"},
    "gcs_planner.cli": {"swarm_common", "gcs_planner", "gcs_planner.methods",
                        "gcs_planner.report", "gcs_planner.offline", "gcs_planner.live",
                        "gcs_planner.view"},
    "swarm_loopback": {"swarm_common", "gcs_planner", "gcs_planner.methods",
                       "gcs_planner.report", "gcs_planner.offline", "gcs_planner.live",
                       "vehicle_sim"},
}


def room_of(module: str) -> str | None:
    """The room a dotted module name belongs to: `gcs_planner.<sub>` inside the planner,
    the top-level package elsewhere; None for a module that is not ours."""
    parts = module.split(".")
    if parts[0] not in PACKAGES:
        return None
    if parts[0] == "gcs_planner" and len(parts) > 1:
        return f"gcs_planner.{parts[1]}"
    return parts[0]


def module_of(rel: str) -> str:
    """`gcs_planner/live/run.py` -> `gcs_planner.live.run` (a package is its __init__)."""
    parts = list(Path(rel).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_in(source: str, module: str, is_package: bool) -> set[str]:
    """Every module `source` imports, anywhere in it (functions too), relative ones made
    absolute against `module`."""
    tree = ast.parse(source)
    names: set[str] = set()
    package = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - (node.level - 1)]
                names.add(".".join(base + ([node.module] if node.module else [])))
            elif node.module:
                names.add(node.module)
    return names


def forbidden_arrows(sources: dict[str, str]) -> list[str]:
    """The imports among `sources` ({path relative to the checkout: text}) that break
    `ALLOWED`, as 'path imports module (room -> room)'."""
    bad = []
    for rel, text in sorted(sources.items()):
        module = module_of(rel)
        room = room_of(module)
        if room is None:
            continue
        for name in sorted(imports_in(text, module, rel.endswith("__init__.py"))):
            target = room_of(name)
            if target is None or target == room:
                continue
            if target not in ALLOWED[room]:
                bad.append(f"{rel} imports {name} ({room} -> {target})")
    return bad


def python_files(*packages: str) -> list[Path]:
    return sorted(p for pkg in packages for p in (ROOT / pkg).rglob("*.py")
                  if "__pycache__" not in p.parts)


def project_sources() -> dict[str, str]:
    return {str(p.relative_to(ROOT)): p.read_text() for p in python_files(*PACKAGES)}


def test_every_room_imports_only_the_rooms_below_it():
    sources = project_sources()
    assert any(rel.startswith("gcs_planner/methods/") for rel in sources)
    bad = forbidden_arrows(sources)
    assert not bad, "\n".join(bad)


def test_every_module_is_in_a_known_room():
    unknown = {room_of(module_of(rel)) for rel in project_sources()} - set(ALLOWED)
    assert not unknown, f"rooms without rules: {sorted(unknown)}"


@pytest.mark.parametrize("rel, line, arrow", [
    ("gcs_planner/methods/sweep/agent.py", "from gcs_planner.live.runtime import Runtime",
     "gcs_planner.methods -> gcs_planner.live"),
    ("gcs_planner/offline/headless.py", "from vehicle_sim.world import World",
     "gcs_planner.offline -> vehicle_sim"),
    ("gcs_planner/report/summary.py", "    from gcs_planner.offline import bench",
     "gcs_planner.report -> gcs_planner.offline"),
    ("gcs_planner/offline/replay.py", "from ..live import runtime",
     "gcs_planner.offline -> gcs_planner.live"),
    ("vehicle_sim/world.py", "import gcs_planner.methods.acoapf.agent",
     "vehicle_sim -> gcs_planner.methods"),
    ("swarm_common/mission/load.py", "from swarm_loopback import run_lockstep",
     "swarm_common -> swarm_loopback"),
])
def test_a_forbidden_import_added_to_the_project_is_caught(rel, line, arrow):
    """The rule test above would fail: the project's own sources with one arrow added."""
    sources = project_sources()
    body = sources.get(rel, '"""a new module"""\n')
    indent = "def added():\n" if line.startswith(" ") else ""
    sources[rel] = body + "\n" + indent + line + "\n"
    bad = forbidden_arrows(sources)
    assert len(bad) == 1 and bad[0].startswith(f"{rel} imports ") and bad[0].endswith(
        f"({arrow})"), bad


def test_the_planner_never_names_the_simulator():
    """Not even in a string or a comment (the issue's `grep -r vehicle_sim gcs_planner/`)."""
    hits = [str(p.relative_to(ROOT)) for p in (ROOT / "gcs_planner").rglob("*")
            if p.is_file() and "__pycache__" not in p.parts
            and b"vehicle_sim" in p.read_bytes()]
    assert not hits, hits


@pytest.mark.parametrize("path", python_files(*PACKAGES),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_pure_core_does_no_io(path):
    rel = str(path.relative_to(ROOT))
    if rel in EDGES or rel.startswith(EDGE_FOLDERS) or rel.endswith("__main__.py"):
        pytest.skip("an edge module")
    module = module_of(rel)
    bad = {n for n in imports_in(path.read_text(), module, rel.endswith("__init__.py"))
           if n.split(".")[0] in IO_MODULES}
    assert not bad, f"{rel} imports {sorted(bad)}"


LIVE_SIDE = ["gcs_planner/live/run.py", "gcs_planner/live/protocol",
             "gcs_planner/live/transport.py"]


def test_live_planner_never_reads_ground_truth():
    for rel in LIVE_SIDE:
        base = ROOT / rel
        files = [base] if base.suffix == ".py" else python_files(rel)
        assert files and all(p.exists() for p in files), rel
        for path in files:
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.Attribute) and node.attr == "truth":
                    raise AssertionError(f"{path.relative_to(ROOT)}:{node.lineno} reads .truth")
                if isinstance(node, ast.ImportFrom) and node.module == "swarm_common.world":
                    raise AssertionError(f"{path.relative_to(ROOT)} imports the world")
