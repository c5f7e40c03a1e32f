"""A resumed planner's first fence keeps the threats found before the kill: a vehicle's fence
is replaced whole, so one sent without them would take them off the vehicle."""

from __future__ import annotations

from gcs_planner.live.protocol.fence import plan_fence
from gcs_planner.live.resume import resume
from gcs_planner.offline.replay import read_log
from gcs_planner.offline.tlog import TlogWriter
from swarm_loopback import EPOCH, run_lockstep
from tests.test_sim_missions import FENCE
from vehicle_sim.fleet import Fleet

EXCL_CIRCLE = 5004


def _circles(items) -> set[tuple[float, int, int]]:
    """The exclusion circles of a stored fence (vehicle-sim's items: x, y) or of a planned
    one (lat, lon)."""
    return {(float(i.param1), int(getattr(i, "x", getattr(i, "lat", 0))),
             int(getattr(i, "y", getattr(i, "lon", 0)))) for i in items
            if i.command == EXCL_CIRCLE}


def test_the_fence_after_a_resume_holds_the_threats_found_before(small_mission, tmp_path):
    log = tmp_path / "run.tlog"
    fleet = Fleet(small_mission, seed=1, start_time=EPOCH)
    writer = TlogWriter(log)
    first = run_lockstep(small_mission, 1, fleet=fleet, on_traffic=writer.write,
                         max_sim_seconds=400)  # the planner dies here, mid-search
    writer.close()
    known = dict(first.runtime.threats_seen)
    assert known, "the small mission meets its threats in 400 s"
    before = _circles(plan_fence(first.runtime.grid, known))
    for v in fleet.vehicles.values():  # the vehicles hold them
        assert _circles(v.stored[FENCE]) == before
    t = EPOCH + 400.0
    for _ in range(60):  # a 6 s gap, then the planner comes back
        t += 0.1
        fleet.step(t)
        fleet.outgoing()
    timeline = read_log(log)
    uploads: list[tuple[int, set]] = []
    second = run_lockstep(small_mission, 1, fleet=fleet, start=t,
                          prepare=lambda rt: resume(rt, timeline),
                          max_sim_seconds=t - EPOCH + 20.0)
    rt = second.runtime
    assert all(f.stored is not None for f in rt.fences.values()), "re-sent to every vehicle"
    for sysid, v in fleet.vehicles.items():
        uploads.append((sysid, _circles(v.stored[FENCE])))
    for sysid, circles in uploads:
        assert before <= circles, (sysid, sorted(before - circles))
    assert set(known) <= set(rt.threats_seen)
