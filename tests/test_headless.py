"""Headless runs end to end through the CLI: summary keys, determinism, figures, bench."""

from __future__ import annotations

import json
import subprocess
import sys

from gcs_planner.offline.bench import markdown_table, run_bench
from gcs_planner.report.summary import SUMMARY_KEYS
from tests.conftest import MISSIONS


def run_cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "gcs_planner.cli", *args],
                          capture_output=True, text=True, timeout=timeout)


def test_simulate_writes_the_summary_and_repeats_exactly(tmp_path):
    out1, out2 = tmp_path / "a.json", tmp_path / "b.json"
    plot = tmp_path / "fig.png"
    p = run_cli("simulate", str(MISSIONS / "paper.yaml"), "--case", "2", "--seed", "1",
                "--json", str(out1), "--plot", str(plot))
    assert p.returncode == 0, p.stderr
    assert "coverage" in p.stdout and str(out1) in p.stdout
    p = run_cli("simulate", str(MISSIONS / "paper.yaml"), "--case", "2", "--seed", "1",
                "--json", str(out2))
    assert p.returncode == 0, p.stderr
    assert out1.read_bytes() == out2.read_bytes()
    s = json.loads(out1.read_text())
    assert set(SUMMARY_KEYS) <= set(s)
    assert len(s["coverage_curve"]) == 201 and s["coverage"] == s["coverage_curve"][-1]
    assert s["targets_total"] == 18 and 0 <= s["targets_found"] <= 18
    assert s["vehicles"] == 10 and s["seed"] == 1 and s["case"] == 2 and s["steps"] == 200
    assert all(a <= b for a, b in zip(s["coverage_curve"], s["coverage_curve"][1:],
                                      strict=False))
    assert plot.stat().st_size > 10000
    assert (tmp_path / "fig_coverage.png").stat().st_size > 5000


def test_different_seed_gives_a_different_run(tmp_path):
    outs = []
    for seed in ("1", "2"):
        out = tmp_path / f"{seed}.json"
        assert run_cli("simulate", str(MISSIONS / "small.yaml"), "--seed", seed,
                       "--json", str(out)).returncode == 0
        outs.append(json.loads(out.read_text()))
    assert outs[0]["coverage_curve"] != outs[1]["coverage_curve"]


def test_bad_usage_exits_2():
    assert run_cli("simulate").returncode == 2
    assert run_cli("simulate", str(MISSIONS / "small.yaml"), "--case", "3").returncode == 2
    assert run_cli("bench", str(MISSIONS / "small.yaml"), "--seeds", "0").returncode == 2


def test_bench_table_has_every_method_and_the_paper_rows(small_mission, tmp_path):
    from gcs_planner.offline.bench import METHODS

    rows = run_bench(small_mission, 2, workers=1)
    assert len(rows) == 2 * len(METHODS)
    table = markdown_table(rows, small_mission.steps)
    for label in ("ACOAPF Case 1", "ACOAPF Case 2", "Lawnmower", "Random walk",
                  "Lawnmower, lanes", "Lawnmower, re-plan", "targets sighted",
                  "Paper Case 1", "Paper Case 2", "coverage @40"):
        assert label in table
    from gcs_planner.offline.bench import bench_figure

    path = bench_figure(tmp_path / "bench.png", rows)
    assert path.stat().st_size > 10000


def test_bench_table_statistics_by_hand():
    rows = [{"method": "ACOAPF Case 2", "seed": s, "coverage@50": c / 2, "coverage@100": c,
             "coverage@200": c, "targets_found": f, "targets_total": 18, "false_targets": 0,
             "threat_incursions": 0, "collisions": 0}
            for s, c, f in ((1, 0.80, 12), (2, 0.90, 14))]
    table = markdown_table(rows, 200)
    line = next(ln for ln in table.splitlines() if ln.startswith("| ACOAPF Case 2"))
    # mean 85 %, sample sd 7.07 %, min 80 %; targets 13 +- 1.41 (12)
    assert "85.00 ± 7.07 (80.00)" in line and "13.00 ± 1.41 (12)" in line
    paper = next(ln for ln in table.splitlines() if ln.startswith("| Paper Case 2"))
    assert "85.54" in paper and "18 of 18" in paper


def test_a_scaled_mission_makes_the_same_decisions(paper_mission):
    """--scale multiplies every length: in cell units the same mission, the same run."""
    from gcs_planner.offline.headless import simulate
    from swarm_common.mission import scaled

    for seed in (1, 2):
        a = simulate(paper_mission, seed, steps=120)
        b = simulate(scaled(paper_mission, 0.1), seed, steps=120)
        assert a.record.paths() == b.record.paths()
        for key in ("coverage_curve", "confirmed_cells", "decisions", "targets_found"):
            assert a.summary[key] == b.summary[key]
        assert b.summary["min_separation_m"] == a.summary["min_separation_m"] / 10
