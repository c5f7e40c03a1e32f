"""pymavlink's own log tools on the demo's tlog give the figures our summary reports.

mavloss: no packet lost by anyone; mavflighttime and mavsummarize on each vehicle's share
of the log (split with mavlogdump, as the README says): the distance flown and the time
spent moving, within 5 % of the summary's `flight` block.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from swarm_common.mission import dump_mission

BIN = Path(sys.executable).parent


def _tool(name: str, *args: str) -> str:
    env = dict(os.environ, MAVLINK20="1")
    p = subprocess.run([sys.executable, str(BIN / name), *args], capture_output=True,
                       text=True, timeout=120, env=env)
    assert p.returncode == 0, p.stderr[-2000:]
    return p.stdout


@pytest.fixture(scope="module")
def demo(small_mission, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("logtools")
    path = tmp / "quick.yaml"
    dump_mission(dataclasses.replace(small_mission, steps=12), path)
    out = tmp / "demo"
    p = subprocess.run([sys.executable, "-m", "gcs_planner.cli", "demo", str(path),
                        "--speedup", "25", "--out", str(out), "--seed", "4"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    return out, json.loads((out / "summary.json").read_text())


def test_mavloss_sees_no_loss(demo):
    out, _ = demo
    text = _tool("mavloss.py", "--dialect", "acoapf", str(out / "mission.tlog"))
    rows = re.findall(r"^\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+([\d.]+)%", text, re.M)
    assert {int(r[0]) for r in rows} == {1, 2, 3, 255}, text
    assert all(int(r[3]) == 0 for r in rows), text
    assert re.search(r"Total: \d+ packets, 0 lost 0.0%", text), text


def test_mavflighttime_and_mavsummarize_agree_with_the_summary(demo, tmp_path):
    out, summary = demo
    distance = moving = 0.0
    for sysid in (1, 2, 3):
        part = tmp_path / f"uav{sysid}.tlog"
        _tool("mavlogdump.py", "--dialect", "acoapf", "--source-system", str(sysid), "-q",
              "-o", str(part), str(out / "mission.tlog"))
        text = _tool("mavflighttime.py", str(part))
        mm, ss = re.search(r"Total time in air: (\d+):(\d+)", text).groups()
        moving += 60 * int(mm) + int(ss)
        d = float(re.search(r"Total distance travelled: ([\d.]+) meters", text).group(1))
        distance += d
        text = _tool("mavsummarize.py", "--dialect", "acoapf", str(part))
        assert "No GPS data" not in text
        assert float(re.search(r"Total distance : ([\d.]+)m", text).group(1)) == \
            pytest.approx(d, abs=0.1)
    flight = summary["flight"]
    assert distance / 1000.0 == pytest.approx(flight["flown_distance_km"], rel=0.05)
    assert moving == pytest.approx(flight["flown_moving_s"], rel=0.05)
    assert moving > 100


def test_replay_of_the_demo_log_redecides_and_gives_its_summary(demo, tmp_path):
    """The demo's own tlog (vehicle-sim in its process, over UDP) through `replay`: every
    decision re-made agrees, and the summary is the demo's, field for field."""
    out, summary = demo
    p = subprocess.run([sys.executable, "-m", "gcs_planner.cli", "replay",
                        str(out / "mission.tlog"), "--mission", str(out / "mission.yaml"),
                        "--redecide", "--json", str(tmp_path / "replay.json")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert re.search(r"redecide: all \d+ decisions agree with the log", p.stdout), p.stdout
    assert json.loads((tmp_path / "replay.json").read_text()) == summary
