"""Architecture rules, checked by walking the imports of every module.

- the pure core (mission, geometry, algorithm, protocol, simulated vehicle) imports no
  socket, asyncio, threading, select, time or stdlib random: time and randomness come in as
  parameters, which is what makes lockstep tests and deterministic replays possible;
- vehicle_sim never imports gcs_planner;
- the planner's live side never reads the ground truth.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
IO_MODULES = {"socket", "asyncio", "threading", "select", "selectors", "time", "random"}
# modules allowed to touch sockets, clocks or processes: the edges
EDGES = {
    "swarm_common/dialect/__init__.py",  # generates code on disk once
    "gcs_planner/cli.py", "gcs_planner/bench.py", "gcs_planner/transport.py",
    "gcs_planner/live.py", "gcs_planner/demo.py", "gcs_planner/replay_out.py",
    "gcs_planner/sitl.py",  # starts ArduCopter SITL processes
    "vehicle_sim/server.py", "vehicle_sim/cli.py", "vehicle_sim/payload_link.py",
    "gcs_planner/view/server.py",  # the browser view's web server
}


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def python_files(*packages: str) -> list[Path]:
    return sorted(p for pkg in packages for p in (ROOT / pkg).rglob("*.py")
                  if "__pycache__" not in p.parts)


@pytest.mark.parametrize("path", python_files("swarm_common", "gcs_planner", "vehicle_sim"),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_pure_core_does_no_io(path):
    rel = str(path.relative_to(ROOT))
    if rel in EDGES or rel.endswith("__main__.py"):
        pytest.skip("an edge module")
    bad = {n for n in imports_of(path) if n.split(".")[0] in IO_MODULES}
    assert not bad, f"{rel} imports {sorted(bad)}"


@pytest.mark.parametrize("path", python_files("vehicle_sim", "swarm_common"),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_simulator_and_shared_code_never_import_the_planner(path):
    bad = {n for n in imports_of(path) if n.split(".")[0] == "gcs_planner"}
    assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"


LIVE_SIDE = ["gcs_planner/live.py", "gcs_planner/protocol", "gcs_planner/transport.py"]


def test_live_planner_never_reads_ground_truth():
    for rel in LIVE_SIDE:
        base = ROOT / rel
        files = [base] if base.suffix == ".py" else python_files(rel)
        for path in files:
            if not path.exists():
                continue
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.Attribute) and node.attr == "truth":
                    raise AssertionError(f"{path.relative_to(ROOT)}:{node.lineno} reads .truth")
                if isinstance(node, ast.ImportFrom) and node.module == "vehicle_sim.world":
                    raise AssertionError(f"{path.relative_to(ROOT)} imports the world")
