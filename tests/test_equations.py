"""Each equation against values worked by hand; the lazy maps against eager ones."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs_planner.methods.acoapf.equations import (
    DIRECTIONS,
    bayes_update,
    candidate_directions,
    deterministic_choice,
    global_increment,
    heuristic_scores,
    local_decrement,
    log_odds_steps,
    point_segment_distance,
    repulsion,
    segment_distance,
)
from gcs_planner.methods.acoapf.maps import PheromoneMap, TargetMap


def test_eq6_bayes_by_hand():
    # p = 0.5: detection 0.45 / 0.5 = 0.9; miss 0.05 / 0.5 = 0.1
    assert bayes_update(0.5, True, 0.9, 0.1) == pytest.approx(0.9)
    assert bayes_update(0.5, False, 0.9, 0.1) == pytest.approx(0.1)
    # p = 0.9 detected again: 0.81 / 0.82
    assert bayes_update(0.9, True, 0.9, 0.1) == pytest.approx(0.81 / 0.82)
    # p = 0.2 missed: 0.02 / 0.74
    assert bayes_update(0.2, False, 0.9, 0.1) == pytest.approx(0.02 / 0.74)


def test_eq6_in_log_odds_is_the_same_update():
    hit, miss = log_odds_steps(0.9, 0.1)
    assert hit == pytest.approx(math.log(9)) and miss == pytest.approx(-math.log(9))
    p = 0.3
    for detected in (True, False, True, True, False):
        lo = math.log(p / (1 - p)) + (hit if detected else miss)
        p_next = float(bayes_update(p, detected, 0.9, 0.1))
        assert 1 / (1 + math.exp(-lo)) == pytest.approx(p_next)
        p = p_next


def test_eq8_repulsion_by_hand():
    # K_r = 3, d_0 = 0.5, d_m = 3 (cells), d measured from the threat's edge
    assert repulsion(1.5, 3.0, 0.5, 3.0) == pytest.approx(3 * (1 - 1 / 6.25))
    assert repulsion(2.0, 3.0, 0.5, 3.0) == pytest.approx(3 * (1 / 2.25 - 1 / 6.25))
    assert repulsion(3.0, 3.0, 0.5, 3.0) == 0.0
    assert repulsion(4.0, 3.0, 0.5, 3.0) == 0.0
    # inside the margin it is capped, never negative, never attractive
    assert repulsion(0.5, 3.0, 0.5, 3.0) == pytest.approx(3 * (1 / 0.05**2 - 1 / 6.25))
    values = repulsion(np.linspace(0, 3, 50), 3.0, 0.5, 3.0)
    assert (values >= 0).all() and (np.diff(values) <= 1e-12).all()


def test_eq11_local_decrement_by_hand():
    assert local_decrement(0.0, 3.0, 0.8) == pytest.approx(0.8)
    assert local_decrement(1.0, 3.0, 0.8) == pytest.approx(0.8 * 80 / 81)
    assert local_decrement(math.sqrt(2), 3.0, 0.8) == pytest.approx(0.8 * 77 / 81)
    assert local_decrement(3.0, 3.0, 0.8) == 0.0
    assert local_decrement(3.1, 3.0, 0.8) == 0.0


def test_eq12_global_increment_by_hand():
    assert global_increment(0.02, 80.0) == pytest.approx(1.6)


def test_turning_limit_candidates():
    assert candidate_directions(0, 45.0) == [0, 1, 7]
    assert candidate_directions(2, 90.0) == [2, 3, 1, 4, 0]
    assert candidate_directions(5, 30.0) == [5]
    assert sorted(candidate_directions(0, 180.0)) == list(range(8))


def test_eq13_smallest_angle_to_the_force():
    moves = np.array([DIRECTIONS[d] for d in (0, 1, 2)], dtype=float)  # N, NE, E
    # force (1, 0.2): angles 78.7, 33.7, 11.3 degrees -> E
    assert deterministic_choice(np.array([1.0, 0.2]), moves) == 2
    assert deterministic_choice(np.array([0.2, 1.0]), moves) == 0
    # exactly between N and NE: the first listed (straight ahead) wins
    half = math.radians(22.5)
    assert deterministic_choice(np.array([math.sin(half), math.cos(half)]), moves) == 0


def test_eq14_argmax_by_hand():
    tau = [10.0, 5.0, 10.0]
    eta = [0.1, 0.3, 0.2]
    scores = heuristic_scores(tau, eta, 1.0, 3.0)
    assert scores == pytest.approx([0.01, 0.135, 0.08])
    assert int(np.argmax(scores)) == 1
    # Case 1 drops eta: pheromone alone
    assert list(heuristic_scores(tau, eta, 1.0, 3.0, use_eta=False)) == tau


def test_segment_distances():
    assert segment_distance((0, 0), (1, 1), (1, 0), (2, 1)) == pytest.approx(1 / math.sqrt(2))
    assert segment_distance((0, 0), (1, 1), (1, 0), (0, 1)) == 0.0  # crossing diagonals
    assert segment_distance((0, 0), (0, 1), (1, 0), (1, 1)) == pytest.approx(1.0)
    assert segment_distance((0, 0), (0, 0), (3, 4), (3, 4)) == pytest.approx(5.0)
    assert point_segment_distance((0, 2), (-1, 0), (1, 0)) == pytest.approx(2.0)
    assert point_segment_distance((3, 0), (-1, 0), (1, 0)) == pytest.approx(2.0)


def test_target_map_lazy_attenuation_equals_eager():
    rng = np.random.default_rng(4)
    shape, prior, tau = (6, 5), 0.5, 0.8
    lazy = TargetMap(shape, prior=prior, tau=tau, p_detect=0.9, p_false=0.1,
                     confirm_threshold=0.9999)
    eager = np.full(shape, prior)
    l0 = 0.0
    for step in range(25):
        seen = rng.random(shape) < 0.3
        detected = rng.random(shape) < 0.4
        # eager: every unseen cell relaxes towards the prior in log-odds, seen cells update
        lo = np.log(eager / (1 - eager))
        lo = np.where(seen, lo, l0 + tau * (lo - l0))
        eager = np.where(seen, bayes_update(1 / (1 + np.exp(-lo)), detected, 0.9, 0.1),
                         1 / (1 + np.exp(-lo)))
        i, j = np.nonzero(seen)
        lazy.apply(step, i, j, detected[i, j])
        np.testing.assert_allclose(lazy.full(step), eager, rtol=1e-5, atol=1e-6)  # float32 maps


def test_target_map_confirms_once():
    m = TargetMap((3, 3), prior=0.5, tau=1.0, p_detect=0.9, p_false=0.1,
                  confirm_threshold=0.9999)
    i, j = np.array([1]), np.array([1])
    newly = [m.apply(k, i, j, np.array([True])).size for k in range(7)]
    assert newly == [0, 0, 0, 0, 1, 0, 0]  # net +5 detections: 1 - 1/59050 > 0.9999


def test_pheromone_lazy_global_update_equals_eager():
    rng = np.random.default_rng(7)
    shape, lo, hi = (5, 4), 0.1, 10.0
    lazy = PheromoneMap(shape, initial=hi, lo=lo, hi=hi)
    eager = np.full(shape, hi)
    for _ in range(60):
        if rng.random() < 0.2:
            lazy.add_everywhere(1.6)
            eager = np.minimum(eager + 1.6, hi)
        else:
            flat = rng.choice(eager.size, size=6, replace=False)
            i, j = np.unravel_index(flat, shape)
            amount = rng.random(6) * 3
            lazy.subtract(i, j, amount)
            eager[i, j] = np.maximum(eager[i, j] - amount, lo)
        np.testing.assert_allclose(lazy.full(), eager, rtol=0, atol=1e-5)  # float32 maps


def test_eq7_and_eq8_force_on_an_agent_by_hand(small_mission):
    """Attraction towards the strongest unconfirmed cell, repulsion from a known threat."""
    from gcs_planner.methods.acoapf.agent import Agent, AgentConfig, KnownThreat, Observation

    a = Agent(AgentConfig.from_mission(small_mission), 1, (10, 10), 0.0,
              np.random.default_rng(0))
    hit = Observation(sysid=2, cell=(10, 10), radius=300.0, detections=frozenset({(12, 10)}))
    a.observe(0, hit)
    a.observe(0, hit)  # two detections: p = 0.81 / 0.82
    p = 0.81 / 0.82
    force, size = a.force(0)
    # k_a (p - prior) / (1 - prior) towards +x (east); misses elsewhere give no attraction
    assert force == pytest.approx([(p - 0.5) / 0.5, 0.0])
    # a threat of radius 100 m centred 3 cells north of the UAV's cell centre: edge 2 cells
    # away; d = 2 - d_0 (0.5) = 1.5 cells; K_r (1/1.5^2 - 1/(3 - 0.5)^2) = 3 (0.4444 - 0.16)
    a2 = Agent(AgentConfig.from_mission(small_mission), 1, (10, 10), 0.0,
               np.random.default_rng(0))
    a2.observe(0, Observation(sysid=1, cell=(10, 10), radius=300.0, threats=(
        KnownThreat(ident=0, x=1050.0, y=1350.0, radius=100.0),)))
    force, size = a2.force(0)
    assert force == pytest.approx([0.0, -3.0 * (1 / 1.5**2 - 1 / 2.5**2)])


def test_eq10_sums_the_neighbours_before_the_floor(small_mission):
    """Two ants one cell apart: each cell loses the sum of both Eq. 11 amounts."""
    from gcs_planner.methods.acoapf.agent import Agent, AgentConfig

    a = Agent(AgentConfig.from_mission(small_mission), 1, (10, 10), 0.0,
              np.random.default_rng(0))
    a._local_update([(10, 10), (11, 10)])
    tau = a.pheromone.full()
    # cell (10, 10): 0.8 from the ant on it, 0.8 x 80/81 from the ant one cell east
    assert tau[10, 10] == pytest.approx(10.0 - 0.8 - 0.8 * 80 / 81, abs=1e-5)
    # cell (13, 10): 3 cells from the first ant (nothing), 2 from the second: 0.8 x 65/81
    assert tau[13, 10] == pytest.approx(10.0 - 0.8 * 65 / 81, abs=1e-5)
    assert tau[15, 10] == pytest.approx(10.0)


def test_eq2_coverage_by_hand(small_mission):
    from gcs_planner.report.record import MissionRecord, ScanRecord
    from gcs_planner.report.summary import coverage_curve

    rec = MissionRecord.for_mission(small_mission, 1, steps=2)
    rec.scans = [ScanRecord(0, 1, (0, 0), 300.0),  # a corner: 11 cells of the 29
                 ScanRecord(1, 1, (0, 0), 300.0),  # the same cells again: nothing new
                 ScanRecord(2, 2, (10, 10), 300.0)]  # 29 new cells
    assert coverage_curve(rec) == pytest.approx([11 / 400, 11 / 400, 40 / 400])
