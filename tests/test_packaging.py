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


def test_version_and_log_levels(tmp_path):
    from importlib.metadata import version

    p = _cli("--version", cwd=tmp_path)
    assert p.returncode == 0 and p.stdout.strip() == f"gcs-planner {version('acoapf-swarm')}"
    # a bad log file is a usage error naming it
    p = _cli("--log-file", str(tmp_path), "missions", cwd=tmp_path)
    assert p.returncode == 2 and f"--log-file {tmp_path}" in p.stderr


def test_logging_setup_levels_and_file(tmp_path):
    import logging

    from gcs_planner.cli import setup_logging

    log = logging.getLogger("gcs_planner")
    try:
        setup_logging(quiet=True)
        assert log.handlers[0].level == logging.WARNING
        setup_logging(verbose=1, log_file=str(tmp_path / "x" / "run.log"))
        assert log.handlers[0].level == logging.DEBUG
        log.debug("hello %s", "file")
        for h in log.handlers:
            h.flush()
        assert "DEBUG gcs_planner: hello file" in (tmp_path / "x" / "run.log").read_text()
    finally:
        setup_logging()


def test_the_dialect_works_in_another_pymavlink(tmp_path):
    """`gcs-planner dialect --mdef DIR` + MDEF: a pymavlink without our dialect decodes a log
    of our search messages (here: a copy of pymavlink with acoapf removed)."""
    import os
    import shutil

    import pymavlink

    from gcs_planner.offline.tlog import TlogWriter
    from swarm_common.dialect import new_codec

    src = Path(pymavlink.__file__).parent
    shutil.copytree(src, tmp_path / "site" / "pymavlink",
                    ignore=shutil.ignore_patterns("acoapf*", "__pycache__", "*.pyc"))
    codec = new_codec(3, 1)
    log = tmp_path / "x.tlog"
    w = TlogWriter(log)
    msg = codec.search_scan_encode(1000, 7, 4, 5, 0, 0, 300.0, 0, 1, 0, [0] * 40, [0] * 40)
    w.write(1.8e9, msg.pack(codec))
    w.close()
    p = _cli("dialect", "--mdef", str(tmp_path / "mdef"), cwd=tmp_path)
    assert p.returncode == 0 and f"MDEF={tmp_path / 'mdef'}" in p.stdout
    env = dict(os.environ, MDEF=str(tmp_path / "mdef"), MAVLINK20="1",
               PYTHONPATH=str(tmp_path / "site"))
    tool = Path(sys.executable).parent / "mavlogdump.py"
    p = subprocess.run([sys.executable, str(tool), "--dialect", "acoapf", str(log)], env=env,
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "SEARCH_SCAN" in p.stdout and "scan_seq : 7" in p.stdout
    assert (tmp_path / "site" / "pymavlink" / "dialects" / "v20" / "acoapf.py").exists()
