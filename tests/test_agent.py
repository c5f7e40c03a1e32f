"""The ACOAPF agent's rules and constraints, each in a small hand-made situation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gcs_planner.methods.acoapf.agent import (
    Agent,
    AgentConfig,
    KnownThreat,
    Neighbour,
    Observation,
    Rule,
)
from gcs_planner.methods.acoapf.equations import DIRECTIONS
from gcs_planner.offline.headless import simulate
from tests.conftest import build


def make_agent(small_dict, *, cell=(10, 10), heading=0.0, case=2, seed=0, **acoapf):
    small_dict["acoapf"].update(acoapf)
    small_dict["case"] = case
    m = build(small_dict)
    return Agent(AgentConfig.from_mission(m), 1, cell, heading, np.random.default_rng(seed))


def obs(cell, detections=(), threats=(), sysid=1, radius=300.0):
    return Observation(sysid=sysid, cell=cell, radius=radius, detections=frozenset(detections),
                       threats=tuple(threats))


def turn(a: tuple[int, int], b: tuple[int, int]) -> float:
    ang = np.degrees(np.arctan2(a[0], a[1]) - np.arctan2(b[0], b[1]))
    return abs((ang + 180) % 360 - 180)


def test_turning_limit_in_open_ground(small_dict):
    small_dict["grid"] = {"cols": 200, "rows": 200, "cell_size": 100.0}
    a = make_agent(small_dict, cell=(100, 100))
    prev = DIRECTIONS[a.heading]
    for step in range(40):
        a.observe(step, obs(a.cell))
        before = a.cell
        d = a.decide(step)
        move = (d.cell[0] - before[0], d.cell[1] - before[1])
        assert move in DIRECTIONS
        assert turn(move, prev) <= 45.0 + 1e-9
        prev = move


def test_never_enters_a_known_threat(small_dict):
    threat = KnownThreat(ident=0, x=1050.0, y=1450.0, radius=250.0)  # centre of cell (10, 14)
    a = make_agent(small_dict, cell=(10, 10), heading=0.0)
    for step in range(30):
        a.observe(step, obs(a.cell, threats=[threat]))
        d = a.decide(step)
        x, y = (d.cell[0] + 0.5) * 100, (d.cell[1] + 0.5) * 100
        assert np.hypot(x - threat.x, y - threat.y) >= threat.radius + 50.0 - 1e-6


def test_never_takes_a_cell_held_or_claimed_by_a_neighbour(small_dict):
    # d_min of half a cell: the cell ahead is held, the cell ahead-right is claimed
    a = make_agent(small_dict, cell=(10, 10), heading=0.0, d_min=50.0)
    a.observe(0, obs((10, 10)))
    d = a.decide(0, [Neighbour(2, (10, 11)), Neighbour(3, (12, 11), claim=(11, 11))])
    assert d.cell == (9, 11)


def test_crossing_paths_are_not_allowed(small_dict):
    # neighbour at (11, 10) claims (10, 11): the agent's NE move (11, 11) would cross... and
    # its N move to (10, 11) is taken; only NW remains
    a = make_agent(small_dict, cell=(10, 10), heading=45.0, d_min=50.0)
    a.observe(0, obs((10, 10)))
    d = a.decide(0, [Neighbour(2, (11, 10), claim=(10, 11))])
    assert d.cell not in {(10, 11), (11, 11)}


def test_deterministic_rule_approaches_a_likely_target(small_dict):
    a = make_agent(small_dict, cell=(10, 10), heading=0.0)
    # two detections of (13, 10), east of the UAV and within d_T = 3 cells
    a.observe(0, obs((10, 10), detections=[(13, 10)]))
    a.observe(0, obs((10, 10), detections=[(13, 10)], sysid=2))
    d = a.decide(0)
    assert d.rule == Rule.DETERMINISTIC and d.cell == (11, 11)  # NE: closest to east allowed


def test_single_false_alarm_does_not_trigger_the_deterministic_rule(small_dict):
    a = make_agent(small_dict, cell=(10, 10), heading=0.0)
    a.observe(0, obs((10, 10), detections=[(13, 10)]))
    assert a.decide(0).rule == Rule.HEURISTIC


def test_repulsion_turns_away_from_a_threat_ahead(small_dict):
    threat = KnownThreat(ident=0, x=1050.0, y=1300.0, radius=100.0)  # just ahead (north)
    a = make_agent(small_dict, cell=(10, 10), heading=0.0)
    a.observe(0, obs((10, 10), threats=[threat]))
    force, size = a.force(0)
    assert size > a.config.params.force_threshold and force[1] < 0
    d = a.decide(0)
    assert d.rule == Rule.DETERMINISTIC and d.cell in {(9, 11), (11, 11)}


def test_escape_after_nt_steps_without_new_ground(small_dict):
    a = make_agent(small_dict, cell=(10, 10), heading=0.0, n_t=3)
    a.searched.mask[:] = True
    a.searched.mask[19, 19] = False
    a.searched.count = a.searched.mask.sum()
    rules = []
    for step in range(6):
        a.observe(step, obs(a.cell))
        rules.append(a.decide(step).rule)
    assert rules[:2] == [Rule.HEURISTIC, Rule.HEURISTIC]
    assert Rule.ESCAPE in rules[2:] and a.goal == (19, 19)


def test_case_1_follows_pheromone_only(small_dict):
    for case, expected in ((1, (9, 11)), (2, (11, 11))):
        a = make_agent(small_dict, cell=(10, 10), heading=0.0, case=case)
        a.observe(0, obs((10, 10)))
        # ahead-left (9, 11): more pheromone, but the ground west of it is searched;
        # ahead-right (11, 11): less pheromone, unsearched ground east
        a.searched.mask[:10, :] = True
        a.pheromone.stored[:] = 5.0
        a.pheromone.stored[9, 11] = 6.0
        gains = a._coverage_gain([7, 1])  # NW, NE
        assert gains[1] > 1.3 * gains[0]
        d = a.decide(0)
        assert d.cell == expected, case


def test_confirmations_are_reported_once(small_dict):
    a = make_agent(small_dict)
    for step in range(7):
        a.observe(step, obs((10, 10), detections=[(11, 10)]))
        if step == 4:
            assert a.take_confirmed() == [(11, 10)]
        else:
            assert a.take_confirmed() == []
    assert a.confirmed == [(4, (11, 10))]


def test_agent_ignores_what_is_out_of_range(small_mission):
    far = dataclasses.replace(small_mission, acoapf=dataclasses.replace(
        small_mission.acoapf, comm_range=100.0))
    res = simulate(far, seed=2, steps=5)
    # agent 1 knows only the footprints around its own path
    path = res.record.vehicles[1].path
    for i, j in np.argwhere(res.agents[0].searched.mask):
        assert min(np.hypot(i - p[0], j - p[1]) for p in path) <= 3.0 + 1e-9


@pytest.mark.parametrize("method", ["acoapf", "lawnmower", "random"])
def test_same_seed_same_run(small_mission, method):
    a = simulate(small_mission, seed=5, method=method)
    b = simulate(small_mission, seed=5, method=method)
    assert a.record.paths() == b.record.paths() and a.summary == b.summary
    c = simulate(small_mission, seed=6, method=method)
    if method != "lawnmower":
        assert c.record.paths() != a.record.paths()


def test_headless_keeps_the_constraints(paper_mission):
    for seed in (1, 2, 3):
        s = simulate(paper_mission, seed=seed, steps=120).summary
        assert s["threat_incursions"] == 0 and s["collisions"] == 0
        assert s["min_separation_m"] >= paper_mission.acoapf.d_min
