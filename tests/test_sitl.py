"""Against ArduPilot's own ArduCopter SITL (../shared/sitl), each test in its own private
network namespace (`unshare -n`, as root). Skipped only when the binary is absent."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gcs_planner.sitl import find_arducopter, netns_argv

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "tests" / "sitl_scenarios.py"

pytestmark = pytest.mark.skipif(
    find_arducopter() is None,
    reason="no ArduCopter SITL binary at ../shared/sitl/arducopter (or $ARDUCOPTER_SITL)")


def run_scenario(name: str, *args: str, timeout: float = 150.0) -> dict:
    """Run one scenario of tests/sitl_scenarios.py in a fresh namespace; its JSON result."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run(netns_argv([sys.executable, str(SCENARIOS), name, *args]),
                          capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
    assert proc.returncode == 0, f"scenario {name} exited {proc.returncode}:\n" \
                                 f"{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_launcher_starts_one_sitl_with_its_sysid_and_extra_parameters():
    r = run_scenario("boot")
    assert r["sysid"] == 7
    assert r["autopilot"] == 3  # MAV_AUTOPILOT_ARDUPILOTMEGA
    assert r["FS_GCS_TIMEOUT"] == pytest.approx(7.0)
    assert r["FS_GCS_ENABLE"] == 0.0  # ArduCopter's default: the planner must set it
