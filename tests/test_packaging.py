"""Packaging and CLI basics: the shipped missions work from any folder."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from swarm_common.mission import (
    MISSIONS_DIR,
    load_mission,
    packaged_missions,
    resolve_mission_path,
)
from tests.conftest import MISSIONS, ROOT


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "gcs_planner.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_missions_ship_inside_the_package_and_the_top_level_path_still_works():
    assert set(packaged_missions()) >= {"paper", "small"}
    assert MISSIONS_DIR.parent.name == "swarm_common"
    assert (MISSIONS / "paper.yaml").resolve() == (MISSIONS_DIR / "paper.yaml").resolve()
    text = (ROOT / "pyproject.toml").read_text()
    assert '"missions/*.yaml"' in text  # package data, so a wheel carries them


def test_a_shipped_mission_is_found_by_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("small", "small.yaml", "missions/small.yaml"):
        assert resolve_mission_path(name) == MISSIONS_DIR / "small.yaml"
        assert load_mission(name).name == "small"
    (tmp_path / "small.yaml").write_text("name: mine\n")
    assert resolve_mission_path("small.yaml") == Path("small.yaml")  # a real file wins
    assert resolve_mission_path("other/small.yaml") == Path("other/small.yaml")


def test_missions_command_lists_them_and_simulate_runs_from_elsewhere(tmp_path):
    p = _cli("missions", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    lines = {line.split()[0]: line for line in p.stdout.splitlines()}
    assert "10 UAVs, 100 x 100 cells of 1000 m, 200 steps" in lines["paper"]
    assert str(MISSIONS_DIR / "small.yaml") in lines["small"]
    p = _cli("simulate", "small", "--steps", "3", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    p = _cli("simulate", "nosuch", cwd=tmp_path)
    assert p.returncode == 2 and "nosuch: cannot read" in p.stderr
