"""Scenario events (`events:` in a mission) and the baselines that answer them.

Each event type changes the run as it should: a lost UAV stops deciding and (with the
re-planning lawnmower) the survivors take over its area; a pop-up target gets confirmed; a
pop-up threat is seen only from its step; a blackout cuts what the UAVs share. The
lockstep MAVLink run honours the same events and still equals the headless run.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from gcs_planner.cli import main
from gcs_planner.methods.batch import neighbours_in_range
from gcs_planner.offline.headless import simulate
from swarm_common.grid import footprint_offsets
from swarm_common.mission import mission_from_dict
from tests.conftest import MISSIONS


@pytest.fixture()
def strips():
    """3 UAVs over 36 x 30 cells of 100 m, 90 steps: one strip of two lanes each."""
    d = yaml.safe_load((MISSIONS / "small.yaml").read_text())
    d.update(grid={"cols": 36, "rows": 30, "cell_size": 100.0}, steps=90, uavs={"count": 3},
             truth={"targets": [{"x": 1250, "y": 1550}],
                    "threats": [{"x": 1800, "y": 1500, "radius": 250}]})
    return d


def _mission(d, events):
    d = copy.deepcopy(d)
    d["events"] = events
    return mission_from_dict(d, "strips.yaml")


def _covered(record, cols):
    """Cells of columns `cols` inside some scan's footprint."""
    seen = np.zeros((record.cols, record.rows), dtype=bool)
    oi, oj = footprint_offsets(record.scans[0].radius, record.cell_size)
    for s in record.scans:
        i, j = oi + s.cell[0], oj + s.cell[1]
        keep = (i >= 0) & (i < record.cols) & (j >= 0) & (j < record.rows)
        seen[i[keep], j[keep]] = True
    return int(seen[cols].sum())


def test_a_lost_uav_stops_deciding_and_the_replanning_lawnmower_takes_over_its_strip(strips):
    m = _mission(strips, [{"step": 10, "kind": "lost", "uavs": [2]}])
    lanes = simulate(m, 1, method="lawnmower-lanes")
    replan = simulate(m, 1, method="lawnmower-replan")
    for run in (lanes, replan):
        lost = run.record.vehicles[2]
        assert lost.lost_step == 10 and len(lost.path) == 10 and len(lost.rules) == 10
        for s in (1, 3):
            assert len(run.record.vehicles[s].path) == m.steps + 1
        assert run.summary["vehicles_lost"] == 1
        assert run.summary["lost_steps"] == {"1": None, "2": 10, "3": None}
    # UAV 2's strip is columns 12..23: the survivors fly into it only when they re-plan
    middle = slice(12, 24)
    assert _covered(replan.record, middle) > _covered(lanes.record, middle) + 100
    visits = [c for s in (1, 3) for c in replan.record.vehicles[s].path[10:] if 12 <= c[0] < 24]
    assert len(visits) > 30
    assert replan.summary["coverage"] > lanes.summary["coverage"] + 0.1
    assert replan.summary["collisions"] == 0 and replan.summary["threat_incursions"] == 0
    # with no loss the re-planning lawnmower is the lane-keeping one, decision for decision
    calm = _mission(strips, [])
    assert (simulate(calm, 1, method="lawnmower-replan").record.paths()
            == simulate(calm, 1, method="lawnmower-lanes").record.paths())


def test_a_popup_target_gets_confirmed_after_it_appears(strips):
    popup = [{"step": 20, "kind": "target", "x": 950, "y": 1050}]  # on UAV 1's second lane
    with_it = simulate(_mission(strips, popup), 1, method="lawnmower-lanes").summary
    without = simulate(_mission(strips, []), 1, method="lawnmower-lanes").summary
    assert with_it["targets_total"] == 2 and without["targets_total"] == 1
    assert [9, 10] in with_it["confirmed_cells"] and [9, 10] not in without["confirmed_cells"]
    step = with_it["target_confirm_steps"][1]
    assert step is not None and step >= 20
    assert with_it["targets_sighted"] == 2 and with_it["false_targets"] == 0


def test_a_popup_threat_is_seen_from_its_step_on_and_avoided(strips):
    threat = {"step": 30, "kind": "threat", "x": 950, "y": 1500, "radius": 250}
    run = simulate(_mission(strips, [threat]), 1, method="lawnmower-lanes")
    assert 1 in run.agents[0].threats  # numbered after the truth's one threat
    assert run.summary["threat_incursions"] == 0
    calm = simulate(_mission(strips, []), 1, method="lawnmower-lanes")
    assert run.record.paths()[1][:31] == calm.record.paths()[1][:31]
    assert run.record.paths()[1] != calm.record.paths()[1]


def test_a_blackout_cuts_sharing_for_its_steps():
    cells = {1: (0, 0), 2: (1, 0), 3: (2, 0)}
    assert neighbours_in_range(cells, 1, 5.0) == [2, 3]
    assert neighbours_in_range(cells, 1, 5.0, frozenset({2})) == [3]
    assert neighbours_in_range(cells, 2, 5.0, frozenset({2})) == []


def test_a_blackout_changes_what_the_agents_know(small_mission, small_dict):
    small_dict["events"] = [{"step": 0, "kind": "blackout", "uavs": [1], "until": 25}]
    dark = simulate(mission_from_dict(small_dict), 1)
    calm = simulate(small_mission, 1)
    a_dark, a_calm = dark.agents[0], calm.agents[0]
    assert a_dark.known_coverage() < a_calm.known_coverage()
    # UAV 1 heard nothing while dark; after step 25 it hears the others again
    assert dark.record.paths() != calm.record.paths()
    small_dict["events"] = [{"step": 0, "kind": "blackout", "uavs": [1, 2, 3], "until": 41}]
    alone = simulate(mission_from_dict(small_dict), 1)
    own = alone.agents[0]
    assert own.known_coverage() <= a_dark.known_coverage()


@pytest.mark.parametrize("event, field", [
    ({"step": 5, "kind": "lost", "uavs": [7]}, "events[0].uavs[0]: no UAV has system id 7"),
    ({"step": 5, "kind": "threat", "x": 10, "y": 10}, "events[0].radius: missing"),
    ({"step": 5, "kind": "blackout", "uavs": [1], "until": 3}, "events[0].until: must be >"),
    ({"step": 5, "kind": "target", "x": 10, "y": 9000}, "events[0].y: 9000 is outside"),
    ({"step": 99, "kind": "target", "x": 10, "y": 10}, "events[0].step: must be <= steps"),
    ({"step": 5, "kind": "target", "x": 10, "y": 10, "until": 7}, "events[0].until: not used"),
    ({"step": 5, "kind": "storm"}, "events[0].kind: must be one of"),
])
def test_bad_events_name_file_and_field_and_exit_2(tmp_path, small_dict, capsys, event, field):
    small_dict["events"] = [event]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(small_dict))
    assert main(["simulate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: {field}" in err


def test_lockstep_honours_the_events_and_equals_headless(small_dict):
    from gcs_planner.live.protocol.vehicle import State
    from swarm_loopback import run_lockstep

    small_dict["events"] = [
        {"step": 12, "kind": "lost", "uavs": [2]},
        {"step": 4, "kind": "target", "x": 350, "y": 1450},
        {"step": 8, "kind": "threat", "x": 1600, "y": 1500, "radius": 200},
        {"step": 10, "kind": "blackout", "uavs": [3], "until": 20},
    ]
    m = mission_from_dict(small_dict)
    live = run_lockstep(m, 1)
    head = simulate(m, 1)
    assert live.record.paths() == head.record.paths()
    for sysid, v in head.record.vehicles.items():
        assert live.record.vehicles[sysid].rules == v.rules
        assert live.record.vehicles[sysid].lost_step == v.lost_step
    for key in ("coverage_curve", "confirmed_cells", "decisions", "targets_total",
                "targets_found", "targets_sighted", "target_confirm_steps", "false_targets",
                "threat_incursions", "collisions", "turns_beyond_limit", "holds", "paths",
                "lost_steps"):
        assert live.summary[key] == head.summary[key], key
    assert live.runtime.vehicles[2].state is State.LOST
    assert not live.fleet.vehicles[2].alive
    assert head.summary["lost_steps"]["2"] == 12 and head.summary["targets_total"] == 4
    assert 2 in head.agents[0].threats  # the pop-up threat (after the two of the truth)
