"""The "sweep" method: its strips, re-division, zig-zag, revisits and whole runs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gcs_planner.methods.acoapf.agent import AgentConfig, Observation
from gcs_planner.methods.registry import agent_rng, make_agents
from gcs_planner.methods.sweep import SweepAgent, diagonal_swath, lane_groups, split_strips
from gcs_planner.offline.headless import simulate
from swarm_common.mission import Sweep


def test_split_strips_gives_a_lost_strip_to_both_neighbours_by_unsearched_cells():
    strips = {1: (0, 10), 2: (10, 20), 3: (20, 30)}
    unsearched = np.zeros(30)
    unsearched[10:20] = [0, 0, 0, 0, 0, 0, 10, 10, 10, 10]  # only its north end is left
    out = split_strips(strips, [1, 2, 3], 2, unsearched)
    assert 2 not in out
    assert out[1][0] == 0 and out[3][1] == 30 and out[1][1] == out[3][0]
    assert 16 <= out[1][1] <= 18  # half of the unsearched lines each side
    # an end strip goes whole to its only neighbour
    assert split_strips(strips, [1, 2, 3], 3, unsearched) == {1: (0, 10), 2: (10, 30)}
    assert split_strips(strips, [1, 2, 3], 1, unsearched) == {2: (0, 20), 3: (20, 30)}


def _agents(mission, seed=1):
    return {a.sysid: a for a in make_agents(mission, seed, "sweep")}


def test_strips_follow_the_launch_line_and_are_re_divided_when_a_uav_drops_out(paper_mission):
    agents = _agents(paper_mission)
    assert [agents[s].strip() for s in sorted(agents)] == [(10 * k, 10 * k + 10)
                                                           for k in range(10)]
    a4 = agents[4]
    a4.update_roster(50, [s for s in sorted(agents) if s != 5])
    assert a4.strip()[0] == 30 and 40 < a4.strip()[1] < 50  # it took half of UAV 5's strip
    a6 = agents[6]
    a6.update_roster(50, [s for s in sorted(agents) if s != 5])
    assert a6.strip() == (a4.strip()[1], 60)  # and UAV 6 the other half, the same cut
    agents[1].update_roster(50, [s for s in sorted(agents) if s != 5])
    assert agents[1].strip() == (0, 10)  # nobody else changes


def test_first_pass_zig_zags_between_the_strip_edges(paper_mission):
    m = dataclasses.replace(paper_mission, steps=60,
                            sweep=dataclasses.replace(paper_mission.sweep, lane_group=1))
    path = simulate(m, 1).record.vehicles[1].path
    xs = [c[0] for c in path[5:60]]
    assert min(xs) <= 1 and max(xs) >= 8  # bounces across its 10-column strip
    assert all(0 <= x < 11 for x in xs)
    assert path[60][1] >= 50  # while climbing the strip about a row per step


def test_the_diagonal_swath_and_the_lane_groups_it_gives():
    assert diagonal_swath(3000.0, 1000.0) == 9  # R = 3 cells: 9 a row on a diagonal
    assert diagonal_swath(1000.0, 1000.0) == 3
    # the paper's map: 10-line strips, one line of slack each; groups of 5, lanes one
    # swath (9 lines) apart within a group, a 5-line gap between groups
    assert lane_groups(10, 10.0, 9, 0) == [0, 1, 2, 3, 4] * 2
    lanes = [10 * k - s for k, s in enumerate(lane_groups(10, 10.0, 9, 0))]
    assert list(np.diff(lanes)) == [9, 9, 9, 9, 14, 9, 9, 9, 9]
    assert lane_groups(7, 10.0, 9, 0)[5:] == [0, 1]  # a last, smaller group
    assert lane_groups(4, 10.0, 9, 4) == [0, 1, 2, 3]  # a chosen size
    assert lane_groups(10, 10.0, 9, 1) == [0] * 10  # no groups
    assert lane_groups(2, 30.0, 9, 0) == [0, 0]  # a wide strip: slack over half a swath
    assert lane_groups(2, 5.0, 3, 0) == [0, 0]  # the tiny map's 1-cell sensor, likewise
    assert lane_groups(3, 8.0, 9, 0) == [0, 0, 0]  # strips narrower than the swath


def test_grouped_zig_zags_gather_the_first_pass_holes_between_the_groups(paper_mission):
    """By step 100 (the end of the first pass) about half the holes away from threats and
    the map's edges lie in the 5-line gap between the two groups, against a line in every
    strip without groups."""
    from swarm_common.grid import GridFrame

    def holes(lane_group):
        m = dataclasses.replace(paper_mission, steps=100, sweep=dataclasses.replace(
            paper_mission.sweep, lane_group=lane_group))
        rec = simulate(m, 1).record
        grid = GridFrame(m.grid, m.origin)
        seen = np.zeros(grid.shape, dtype=bool)
        for sc in rec.scans:
            seen[grid.footprint(sc.cell, sc.radius)] = True
        ii, jj = np.indices(seen.shape)
        clear = np.ones_like(seen)
        for t in m.truth.threats:
            d = np.hypot(ii + 0.5 - t.x / 1000.0, jj + 0.5 - t.y / 1000.0)
            clear &= d > t.radius / 1000.0 + 4
        inner = clear & (ii >= 5) & (ii < 95) & (jj >= 5) & (jj < 95)
        return ~seen & inner, ii

    grouped, ii = holes(0)
    plain, _ = holes(1)
    # UAVs 5 and 6 zig-zag 14 lines apart (lanes 36-45 and 50-59): the 5-line hole between
    # their swaths moves with them across lines 41 to 54
    gap = (ii >= 40) & (ii < 56)
    # measured: 469 of 860 holes in those 16 lines grouped, 178 of 952 without groups
    assert (grouped & gap).sum() > 0.45 * grouped.sum()
    assert (plain & gap).sum() < 0.25 * plain.sum()


def test_a_re_divided_strip_is_swept_between_its_own_edges(paper_mission):
    agents = _agents(paper_mission)
    a4, a1 = agents[4], agents[1]
    assert a4._lanes() == (27, 36) and a1._lanes() == (0, 9)  # towards UAV 1's strip
    for a in (a4, a1):
        a.update_roster(50, [s for s in sorted(agents) if s != 5])
    lo, hi = a4.strip()
    assert a4._lanes() == (lo, hi - 1)  # its new strip: no group any more
    assert a1._lanes() == (0, 9)  # UAV 1 keeps its strip and lanes
    a3 = agents[3]
    a3.update_roster(50, [s for s in sorted(agents) if s != 5])
    assert a3._lanes() == (18, 27)  # and UAV 3 its group's


def test_a_suspicious_cell_pulls_the_uav_back_until_it_is_decided(paper_mission):
    m = dataclasses.replace(paper_mission, sweep=dataclasses.replace(paper_mission.sweep,
                                                                     guided_passes=0))
    config = AgentConfig.from_mission(m)
    launches = {u.sysid: u.cell for u in m.uavs}
    agent = SweepAgent(config, 1, (5, 20), 0.0, agent_rng(1, 1), launches=launches,
                       params=m.sweep)
    # everything around is searched and empty, but one cell 4 east has net +3 detections
    i, j = np.indices((config.cols, config.rows))
    agent.searched.mark(i.ravel(), j.ravel())
    det = {(9, 20)}
    for _ in range(3):
        agent.observe(0, Observation(sysid=2, cell=(9, 20), radius=0.0, detections=det))
    d = agent.decide(1)
    assert d.cell[0] == 6  # turns towards it
    # once dismissed (evidence back at 0) it is worth nothing more than searched ground
    for _ in range(3):
        agent.observe(1, Observation(sysid=2, cell=(9, 20), radius=0.0))
    assert float(agent.tpm.evidence(9, 20, 1)) == pytest.approx(0.0, abs=1e-5)


def test_sweep_runs_are_deterministic_safe_and_out_search_the_paper(paper_mission):
    a = simulate(paper_mission, 3).summary
    b = simulate(paper_mission, 3).summary
    assert a == b and a["method"] == "sweep"
    assert a["threat_incursions"] == 0 and a["collisions"] == 0
    paper = simulate(paper_mission, 3, method="acoapf", case=2).summary
    assert a["coverage_curve"][100] > paper["coverage_curve"][100] + 0.15
    assert a["coverage"] > paper["coverage"] + 0.08
    assert a["targets_found"] > paper["targets_found"]


def test_sweep_parameters_are_validated(tmp_path):
    from swarm_common.mission import MissionError, load_mission

    path = tmp_path / "m.yaml"
    path.write_text("grid: {cols: 10, rows: 10, cell_size: 100}\n"
                    "sensor: {radius: 200, p_detect: 0.9, p_false: 0.1}\n"
                    "uavs: {count: 2}\nsweep: {horizon: 0}\n")
    with pytest.raises(MissionError, match=r"m.yaml: sweep.horizon: must be in \[1, 8\]"):
        load_mission(path)
    path.write_text(path.read_text().replace("horizon: 0", "lane_group: -1"))
    with pytest.raises(MissionError, match=r"m.yaml: sweep.lane_group: must be >= 0"):
        load_mission(path)
    assert Sweep().horizon == 5


def test_a_second_zig_zag_pass_turns_on_the_other_lane_where_the_first_turned(paper_mission):
    m = dataclasses.replace(paper_mission, sweep=dataclasses.replace(paper_mission.sweep,
                                                                     guided_passes=2))
    path = simulate(m, 1, method="sweep").record.vehicles[1].path  # strip [0, 10)
    top = max(range(len(path)), key=lambda k: path[k][1])
    up, down = path[:top], path[top:]

    def turns(leg, near):  # rows where the leg reached a lane (within one cell)
        return {y for x, y in leg if near(x)}

    left, right = (lambda x: x <= 1), (lambda x: x >= 8)
    for a, b in ((turns(up, left), turns(down, right)), (turns(up, right), turns(down, left))):
        assert len(a) >= 8 and len(b) >= 8
        # the pass down turns on one lane where the pass up turned on the other
        assert sum(any(abs(y - z) <= 2 for z in b) for y in a) >= len(a) - 3


def test_a_zig_zag_leg_blocked_by_a_threat_goes_around_it():
    from swarm_common.mission import mission_from_dict

    # one UAV, a wall of threats across the area with a gap at its east end
    m = mission_from_dict({
        "grid": {"cols": 30, "rows": 40, "cell_size": 100.0},
        "sensor": {"radius": 200.0, "p_detect": 0.9, "p_false": 0.1},
        "uavs": [{"sysid": 1, "cell": [2, 0], "heading": 0}],
        "steps": 120,
        "acoapf": {"d_0": 50.0, "d_m": 300.0, "d_t": 200.0, "d_min": 50.0},
        "truth": {"threats": [{"x": 300.0 + 500.0 * k, "y": 1500.0, "radius": 300.0}
                              for k in range(5)]},
    }, "wall")
    s = simulate(m, 1).summary
    path = s["paths"]["1"] if "1" in s["paths"] else s["paths"][1]
    assert s["threat_incursions"] == 0
    assert max(y for _, y in path) >= 30  # it found the way past the wall
    # routed round it, rather than sliding along the wall until the turn limit gives way
    # (3 turns beyond the limit when heading straight for each waypoint)
    assert s["turns_beyond_limit"] == 0
    assert s["coverage"] > 0.4


def test_a_move_into_a_corner_is_left_out_while_another_keeps_a_way_out(paper_mission):
    """Facing the grid's north edge one row short of it, straight on leaves no turn-limited
    way on (every next move is off the grid): only the diagonals are open moves."""
    config = AgentConfig.from_mission(paper_mission)
    launches = {u.sysid: u.cell for u in paper_mission.uavs}
    agent = SweepAgent(config, 1, (5, 98), 0.0, agent_rng(1, 1), launches=launches,
                       params=paper_mission.sweep)
    dirs = [0, 1, 7]  # N, NE, NW
    assert agent._open_moves(dirs, agent._window(0)[2]) == [1, 2]
    agent.cell = (5, 50)  # in the open every move is
    assert agent._open_moves(dirs, agent._window(0)[2]) == [0, 1, 2]


def test_no_turn_beyond_the_limit_on_the_paper_map_where_one_happened(paper_mission):
    """Seed 3 turned once beyond 45 degrees before the pass and goal routes kept to open
    moves; 20 seeds now turn none (benchmarks/RESULTS.md)."""
    assert simulate(paper_mission, 3).summary["turns_beyond_limit"] == 0
