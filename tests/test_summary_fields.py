"""The summary's honest-scoring fields on records made by hand: targets sighted against
confirmed, when each was confirmed, false targets, turns beyond the limit, holds, paths."""

from __future__ import annotations

import json

from gcs_planner.report.record import MissionRecord, ScanRecord, VehicleRecord
from gcs_planner.report.summary import SUMMARY_KEYS, summarize
from swarm_common.mission import Event, Target, Threat, Truth


def _record(paths: dict[int, list], headings: dict[int, float], radius: float = 100.0,
            lost: dict[int, int] | None = None) -> MissionRecord:
    """Cells of 100 m, 10 x 10, theta_max 45; one scan per path entry, one decision per move."""
    steps = max(len(p) for p in paths.values()) - 1
    rec = MissionRecord(name="hand", cols=10, rows=10, cell_size=100.0, d_min=10.0,
                        steps=steps, seed=0, case=2, theta_max=45.0)
    for s, path in paths.items():
        v = VehicleRecord(sysid=s, path=list(path), heading=headings[s],
                          lost_step=(lost or {}).get(s))
        v.rules = [0] * (len(path) - 1) if v.lost_step else [0] * steps
        rec.vehicles[s] = v
        for k, c in enumerate(path):
            rec.scans.append(ScanRecord(k, s, c, radius))
    return rec


def test_targets_sighted_confirmed_and_when():
    # UAV 1 flies north along column 1; its footprint (R = 1 cell) covers columns 0..2
    rec = _record({1: [(1, 0), (1, 1), (1, 2), (1, 3)]}, {1: 0.0})
    rec.confirmations = [(2, 1, (0, 2)), (3, 1, (0, 2)), (3, 1, (2, 3)), (1, 1, (1, 0))]
    truth = Truth(targets=(Target(x=50, y=250),     # cell (0, 2): seen, confirmed at 2
                           Target(x=250, y=350),    # cell (2, 3): seen, confirmed at 3
                           Target(x=850, y=850),    # cell (8, 8): never in a footprint
                           Target(x=150, y=450)))   # cell (1, 4): next to the last scan: seen
    s = summarize(rec, truth)
    assert s["targets_total"] == 4
    assert s["targets_confirmed"] == s["targets_found"] == 2
    assert s["targets_sighted"] == 3
    assert s["target_confirm_steps"] == [2, 3, None, None]
    assert s["false_targets"] == 1  # cell (1, 0) holds no target
    assert set(SUMMARY_KEYS) <= set(s)
    json.dumps(s)  # all of it JSON


def test_a_popup_target_counts_only_from_its_step():
    rec = _record({1: [(1, 0), (1, 1), (1, 2), (1, 3), (1, 4), (1, 5)]}, {1: 0.0})
    truth = Truth()
    early = summarize(rec, truth, events=(Event(step=0, kind="target", x=150, y=50),))
    late = summarize(rec, truth, events=(Event(step=3, kind="target", x=150, y=50),))
    assert early["targets_total"] == late["targets_total"] == 1
    assert early["targets_sighted"] == 1  # the step-0 scan at (1, 0) saw its cell
    assert late["targets_sighted"] == 0   # by step 3 the UAV was 3 cells away
    # a pop-up threat counts an incursion only once it is there
    threat = Threat(x=150, y=350, radius=60)  # around cell (1, 3), entered at step 3
    assert summarize(rec, Truth(threats=(threat,)))["threat_incursions"] == 1
    assert summarize(rec, truth, events=(
        Event(step=2, kind="threat", x=150, y=350, radius=60),))["threat_incursions"] == 1
    assert summarize(rec, truth, events=(
        Event(step=4, kind="threat", x=150, y=350, radius=60),))["threat_incursions"] == 0


def test_turns_beyond_the_limit_and_holds():
    # heading north: N (ok), E (90 deg: beyond), hold, E (ok), S (90: beyond), SW (45: ok)
    path = [(1, 1), (1, 2), (2, 2), (2, 2), (3, 2), (3, 1), (2, 0)]
    rec = _record({1: path, 2: [(8, 8)] * 7}, {1: 0.0, 2: 180.0})
    s = summarize(rec)
    assert s["turns_beyond_limit"] == 2
    assert s["holds"] == 1 + 6  # UAV 2 held every step
    assert s["paths"] == {"1": [list(c) for c in path], "2": [[8, 8]] * 7}
    assert s["lost_steps"] == {"1": None, "2": None}
    # the first move is measured from the launch heading
    rec = _record({1: [(1, 1), (1, 0)]}, {1: 0.0})
    assert summarize(rec)["turns_beyond_limit"] == 1
    rec = _record({1: [(1, 1), (1, 0)]}, {1: 180.0})
    assert summarize(rec)["turns_beyond_limit"] == 0


def test_a_lost_uav_path_and_step():
    rec = _record({1: [(1, 1), (1, 2), (1, 3)], 2: [(5, 1)]}, {1: 0.0, 2: 0.0}, lost={2: 1})
    s = summarize(rec)
    assert s["lost_steps"] == {"1": None, "2": 1}
    assert s["paths"]["2"] == [[5, 1]]
    assert s["vehicles_lost"] == 1 and s["holds"] == 0
