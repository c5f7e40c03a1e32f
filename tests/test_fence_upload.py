"""The planner shows its plan: the search area and the threats it learns as each vehicle's
geofence, read back whole from vehicle-sim; STATUSTEXT to the operator."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from gcs_planner.live.protocol.fence import FenceUpload, plan_fence
from gcs_planner.live.sitl import find_arducopter, netns_argv
from swarm_common.dialect import new_codec
from swarm_common.grid import GridFrame
from swarm_loopback import run_lockstep
from tests.conftest import MISSIONS
from tests.test_sim_missions import FENCE, download
from vehicle_sim.testing import Lockstep, small_mission

INCL_POLY, EXCL_CIRCLE = 5001, 5004
HERE = Path(__file__).resolve().parent


def _statustexts(traffic):
    codec = new_codec(254, 1)
    out = []
    for _, data in traffic:
        for m in codec.parse_buffer(data) or []:
            if m.get_type() == "STATUSTEXT" and m.get_srcSystem() == 255:
                out.append(m.text)
    return out


def test_fence_upload_against_the_simulator_reads_back_whole():
    mission = small_mission()
    ls = Lockstep(mission)
    ls.advance(4.0)
    grid = GridFrame(mission.grid, mission.origin)
    items = plan_fence(grid, {3: (int(ls.fleet.vehicles[1].origin.lat * 1e7) + 1000,
                                  int(ls.fleet.vehicles[1].origin.lon * 1e7), 40.0)})
    logs = []
    done = []
    up = FenceUpload(sysid=1, compid=1, timeout=1.0, retries=3, log=logs.append,
                     on_done=lambda s, it: done.append(it))
    up.want(items, ls.now)
    for _ in range(20):
        msgs, up.outbox = up.outbox, []
        for msg in msgs:
            for reply in ls.send(1, ls.gcs.pack(msg)):
                up.handle(reply, ls.now)
        if not up.busy:
            break
    assert done == [items] and up.stored == items and logs == []
    got = download(ls, 1, FENCE)
    assert [(i.command, i.param1, i.x, i.y) for i in got] == [
        (it.command, it.param1, it.lat, it.lon) for it in items]
    w = mission.grid.cols * mission.grid.cell_size
    corner = grid.latlon_of_xy(w, 0.0)
    assert (got[3].x, got[3].y) == (round(corner.lat * 1e7), round(corner.lon * 1e7))
    assert [i.command for i in got] == [INCL_POLY] * 4 + [EXCL_CIRCLE]
    # a silent vehicle: retried, then given up with a log line
    up2 = FenceUpload(sysid=9, compid=1, timeout=1.0, retries=2, log=logs.append)
    up2.want(items, 0.0)
    for t in range(1, 5):
        up2.tick(float(t))
    assert [m.get_type() for m in up2.outbox] == ["MISSION_COUNT"] * 3 and not up2.busy
    assert logs == ["UAV 9: fence upload unanswered, given up"]


def test_the_planner_uploads_area_and_learned_threats_to_every_vehicle(small_mission):
    traffic = []
    m = dataclasses.replace(small_mission, steps=16)
    result = run_lockstep(m, 2, on_traffic=lambda t, d: traffic.append((t, d)))
    rt = result.runtime
    assert rt.threats_seen, "the mission should meet a threat in 16 steps"
    expected = plan_fence(rt.grid, rt.threats_seen)
    assert len(expected) == 4 + len(rt.threats_seen)
    for sysid, v in result.fleet.vehicles.items():
        stored = v.stored[FENCE]
        assert [(i.command, i.param1, i.x, i.y) for i in stored] == [
            (it.command, it.param1, it.lat, it.lon) for it in expected], sysid
        assert not v.fence.empty and len(v.fence.exclusion_circles) == len(rt.threats_seen)
    texts = _statustexts(traffic)
    assert any(t.startswith("ACOAPF: threat") for t in texts), texts
    assert any(t.startswith("ACOAPF: fence to UAV") for t in texts), texts
    assert any("search over" in t for t in texts), texts
    # the same run without the upload: no fence anywhere, the same decisions
    off = dataclasses.replace(m, planner=dataclasses.replace(m.planner, upload_fence=False))
    quiet = run_lockstep(off, 2)
    assert all(v.stored[FENCE] == [] for v in quiet.fleet.vehicles.values())
    assert quiet.summary["coverage_curve"] == result.summary["coverage_curve"]


@pytest.mark.skipif(find_arducopter() is None,
                    reason="no ArduCopter SITL binary at ../shared/sitl/arducopter")
def test_arducopter_sitl_accepts_the_planners_fence_and_gives_it_back_whole(tmp_path):
    """The same uploader against ArduPilot's own SITL, in a private network namespace."""
    proc = subprocess.run(netns_argv([sys.executable, str(HERE / "sitl_fence.py"),
                                      str(MISSIONS / "small.yaml")]), capture_output=True,
                          text=True, timeout=180, cwd=tmp_path)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["stored"] and out["logs"] == [], out
    assert out["count"] == len(out["sent"]) == 4 + 2
    assert [[c, p, x, y] for c, p, x, y in out["got"]] == out["sent"]
