"""Resume: a planner killed mid-search, restarted with --resume on its log, goes on from
where the log stops with the vehicles where they are, and the whole mission's decisions and
summary are the uninterrupted run's."""

from __future__ import annotations

import pytest

from gcs_planner import cli
from gcs_planner.live.resume import check_log, resume
from gcs_planner.offline.redecide import redecide
from gcs_planner.offline.replay import LogError, read_log, record_of
from gcs_planner.offline.tlog import TlogWriter
from swarm_loopback import EPOCH, run_lockstep
from vehicle_sim.fleet import Fleet

KEYS = ("coverage", "coverage_curve", "targets_found", "false_targets", "threat_incursions",
        "collisions", "steps", "vehicles", "vehicles_lost", "decisions", "confirmed_cells")


def test_resume_after_a_kill_mid_search_equals_the_uninterrupted_run(small_mission, tmp_path):
    full = run_lockstep(small_mission, 1)
    log = tmp_path / "run.tlog"
    fleet = Fleet(small_mission, seed=1, start_time=EPOCH)
    writer = TlogWriter(log)
    first = run_lockstep(small_mission, 1, fleet=fleet, on_traffic=writer.write,
                         max_sim_seconds=400)  # the planner dies here, mid-search
    writer.close()
    assert 0 < first.runtime.search.round_step < small_mission.steps
    t = EPOCH + 400.0
    for _ in range(30):  # 3 s without a ground station (less than FS_GCS_TIMEOUT): they hover
        t += 0.1
        fleet.step(t)
        fleet.outgoing()
    timeline = read_log(log)
    assert check_log(timeline, small_mission) == 1
    size = log.stat().st_size
    writer = TlogWriter(log, append=True)
    second = run_lockstep(small_mission, 1, fleet=fleet, start=t, on_traffic=writer.write,
                          prepare=lambda rt: resume(rt, timeline))
    writer.close()
    assert second.runtime.completed
    assert any("flying; back to the search" in line for line in second.log)
    assert not any("takeoff" in line for line in second.log)  # taken where they were
    assert second.record.paths() == full.record.paths()
    for sysid, v in full.record.vehicles.items():
        assert second.record.vehicles[sysid].rules == v.rules
    for key in KEYS:
        assert second.summary[key] == full.summary[key], key
    # the flight figures are the whole mission's too (the tracks logged before the kill)
    assert second.summary["flight"]["flown_distance_km"] == pytest.approx(
        full.summary["flight"]["flown_distance_km"], rel=0.02)
    # the log was appended to, and the whole of it replays to the same decisions
    assert log.stat().st_size > size
    whole = read_log(log)
    assert redecide(whole, small_mission).divergence is None
    assert record_of(whole, small_mission).paths() == full.record.paths()


def test_resume_refuses_a_log_of_another_mission(small_mission, paper_mission, tmp_path):
    log = tmp_path / "run.tlog"
    writer = TlogWriter(log)
    run_lockstep(small_mission, 1, on_traffic=writer.write, max_sim_seconds=200)
    writer.close()
    with pytest.raises(LogError, match="another mission"):
        check_log(read_log(log), paper_mission)
    not_a_log = tmp_path / "x.tlog"
    not_a_log.write_bytes(b"hello" * 100)
    assert cli.main(["run", "missions/small.yaml", "--resume", str(not_a_log)]) == 2
    assert cli.main(["run", "missions/paper.yaml", "--resume", str(log)]) == 2


def _killed_then(small_mission, tmp_path, gap_s: float, during=None):
    """Fly until the planner dies at 400 s, leave the vehicles alone for `gap_s` seconds
    (`during(fleet, t)` at its start), resume; (modes at the resume, second run, log, round
    at the kill, fleet)."""
    log = tmp_path / "run.tlog"
    fleet = Fleet(small_mission, seed=1, start_time=EPOCH)
    writer = TlogWriter(log)
    first = run_lockstep(small_mission, 1, fleet=fleet, on_traffic=writer.write,
                         max_sim_seconds=400)
    writer.close()
    killed_at = first.runtime.search.round_step
    t = EPOCH + 400.0
    if during is not None:
        during(fleet, t)
    for _ in range(round(gap_s * 10)):
        t += 0.1
        fleet.step(t)
        fleet.outgoing()
    modes = {s: v.vehicle.mode.name for s, v in fleet.vehicles.items()}
    timeline = read_log(log)
    writer = TlogWriter(log, append=True)
    second = run_lockstep(small_mission, 1, fleet=fleet, start=t, on_traffic=writer.write,
                          prepare=lambda rt: resume(rt, timeline))
    writer.close()
    return modes, second, log, killed_at, fleet


def test_resume_after_the_gcs_failsafe_puts_them_back_in_guided_and_goes_on(small_mission,
                                                                            tmp_path):
    """Down longer than FS_GCS_TIMEOUT (5 s): every vehicle went RTL, and stays in RTL, as
    ArduCopter does, until a mode is chosen. The resumed planner chooses GUIDED and flies
    each on from where it is; the search completes, the same up to the kill."""
    full = run_lockstep(small_mission, 1)
    modes, second, log, killed_at, _ = _killed_then(small_mission, tmp_path, 12.0)
    assert set(modes.values()) == {"RTL"}
    assert second.runtime.completed
    for sysid in modes:
        assert any(line.startswith(f"UAV {sysid}: found in RTL") for line in second.log)
    paths, expected = second.record.paths(), full.record.paths()
    for sysid, path in paths.items():
        assert len(path) == small_mission.steps + 1
        assert path[:killed_at + 1] == expected[sysid][:killed_at + 1]
    whole = read_log(log)
    assert redecide(whole, small_mission).divergence is None
    assert {m for _, m, _ in whole.modes[1]} >= {"GUIDED", "RTL"}


def test_a_vehicle_found_in_another_mode_at_resume_was_taken_over(small_mission, tmp_path):
    """A pilot's LOITER while the planner was down is not the failsafe's: that vehicle is out
    of the search (exit code 3), never switched back; the others go on."""
    def pilot(fleet, t):
        fleet[2].vehicle.set_mode(5, t)  # LOITER

    modes, second, _, _, fleet = _killed_then(small_mission, tmp_path, 2.0, during=pilot)
    assert modes[2] == "LOITER"
    assert second.runtime.outcomes() == {1: "completed", 2: "taken-over", 3: "completed"}
    assert any("UAV 2: TAKEN OVER" in line and "LOITER" in line for line in second.log)
    assert fleet[2].vehicle.mode.name == "LOITER"
