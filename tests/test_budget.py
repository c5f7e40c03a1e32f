"""The input budget on the whole mission: memory and time estimated from grid cells, UAVs,
steps, footprint and threats before anything is allocated, and a mission over the budget
the README states refused with exit 2 naming the fields, small and fast.

The refusals are measured in a child process of a child (so that no earlier test's child
counts): its peak RSS from `resource.getrusage(RUSAGE_CHILDREN)` and its CPU time; the wall
clock only guards against a hang. The command runs under an address-space limit of 1 GiB,
so that a mission that is not refused fails at once instead of eating the machine.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from swarm_common import limits
from swarm_common.mission import MissionError, check_budget, load_mission, packaged_missions

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SMALL = ROOT / "missions" / "small.yaml"

# the 499-byte mission: a 10000 x 10000 grid, 1 UAV, 3 steps (5.5 GB before)
BIG_GRID = """\
name: big
grid: {cols: 10000, rows: 10000, cell_size: 10.0}
sensor: {radius: 30.0, p_detect: 0.9, p_false: 0.1}
steps: 3
uavs:
  - {sysid: 1, cell: [5000, 0], heading: 0}
acoapf: {d_t: 30.0, d_0: 5.0, d_m: 30.0, d_min: 5.0, comm_range: 200.0}
truth:
  targets:
    - {x: 4500, y: 12500}
  threats:
    - {x: 10000, y: 10000, radius: 250}
"""

# measure one command in a child of a child: (exit code, stderr, peak RSS bytes, CPU s)
_MEASURE = """
import json, resource, subprocess, sys
def limit():
    resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))
try:
    r = subprocess.run(sys.argv[1:], capture_output=True, text=True, timeout=120,
                       preexec_fn=limit)
    code, err = r.returncode, r.stderr
except subprocess.TimeoutExpired as exc:
    code, err = None, "hang: still running after 120 s"
u = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"code": code, "err": err, "rss": u.ru_maxrss * 1024,
                  "cpu": u.ru_utime + u.ru_stime}))
"""


def _measure(argv: list[str]) -> dict:
    out = subprocess.run([sys.executable, "-c", _MEASURE, *argv], capture_output=True,
                         text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _planner(*args: str) -> list[str]:
    return [sys.executable, "-m", "gcs_planner.cli", *args]


def _steps_mission(tmp_path: Path, uavs: int, steps: int) -> Path:
    data = yaml.safe_load(SMALL.read_text())
    data["uavs"] = data["uavs"][:uavs] if uavs <= len(data["uavs"]) else {"count": uavs}
    data["steps"] = steps
    path = tmp_path / f"steps-{uavs}x{steps}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _refused_small_and_fast(result: dict, path: Path, fields: str) -> str:
    err = result["err"].strip()
    assert result["code"] == 2, err
    assert len(err.splitlines()) == 1 and str(path) in err, err
    assert f"{path}: {fields}: " in err, err
    assert result["rss"] < 200e6, result
    assert result["cpu"] < 5.0, result  # ~0.3 s here; a hang guard, not a timing claim
    return err


def test_the_10000_x_10000_grid_is_refused_small_and_fast(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text(BIG_GRID)
    assert len(BIG_GRID.encode()) < 500
    result = _measure(_planner("simulate", str(path)))
    err = _refused_small_and_fast(result, path, "grid.cols, grid.rows, uavs")
    assert "10000 x 10000 cells for 1 UAV" in err and "the budget is 4 GiB" in err, err
    # vehicle-sim and the live commands hold the same line
    for argv in (_planner("run", str(path)), _planner("demo", str(path)),
                 [sys.executable, "-m", "vehicle_sim.cli", str(path)]):
        r = _measure(argv)
        assert r["code"] == 2 and "grid.cols, grid.rows, uavs: " in r["err"], (argv, r)
        assert r["rss"] < 200e6, (argv, r)


@pytest.mark.parametrize("uavs, steps", [(1, 10_000_000), (10, 1_000_000)])
def test_ten_million_decisions_are_refused_small_and_fast(tmp_path, uavs, steps):
    """steps x UAVs = 10^7: about three hours headless, beyond the half hour."""
    path = _steps_mission(tmp_path, uavs, steps)
    err = _refused_small_and_fast(_measure(_planner("simulate", str(path))), path,
                                  "steps, uavs")
    assert f"{steps} steps x {uavs} UAV" in err and "30 min" in err, err


def test_bench_steps_and_method_overrides_are_held_to_the_budget(tmp_path):
    result = _measure(_planner("bench", str(SMALL), "--seeds", "1", "--steps", "10000000"))
    assert result["code"] == 2 and "with --steps 10000000: steps, uavs: " in result["err"], \
        result
    # a grid within the sweep's budget whose lanes of one cell (R < 1 cell) are not: the
    # re-planning lawnmower keeps every lane cell as Python tuples, in each agent
    data = yaml.safe_load(SMALL.read_text())
    data.update(grid={"cols": 3000, "rows": 3000, "cell_size": 10.0}, steps=40,
                uavs=[{"sysid": 1, "cell": [1500, 0]}, {"sysid": 2, "cell": [2500, 0]}],
                sensor={"radius": 5.0, "p_detect": 0.9, "p_false": 0.1},
                acoapf={"d_t": 5.0, "d_0": 2.0, "d_m": 5.0, "d_min": 2.0},
                truth={"targets": [{"x": 100, "y": 100}], "threats": []})
    path = tmp_path / "lanes.yaml"
    path.write_text(yaml.safe_dump(data))
    load_mission(path)  # the sweep fits
    result = _measure(_planner("simulate", str(path), "--method", "lawnmower-replan"))
    assert result["code"] == 2, result
    assert "with --method lawnmower-replan: grid.cols, grid.rows, sensor.radius: " in \
        result["err"], result


def test_the_scans_kept_count_with_their_footprint(tmp_path):
    """Per step the footprint: the record keeps every scan's detections (about P_F of the
    footprint), so a wide, noisy sensor over many steps is refused though its decisions fit
    in the time."""
    data = yaml.safe_load(SMALL.read_text())
    data.update(grid={"cols": 300, "rows": 300, "cell_size": 10.0}, steps=2000,
                sensor={"radius": 1200.0, "p_detect": 0.9, "p_false": 0.5},
                acoapf={"d_t": 30.0, "d_0": 5.0, "d_m": 30.0, "d_min": 5.0},
                truth={"targets": [{"x": 100, "y": 100}], "threats": []},
                uavs=[{"sysid": 1, "cell": [100, 0]}, {"sysid": 2, "cell": [200, 0]}])
    path = tmp_path / "wide.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(MissionError, match=r"steps, uavs, sensor.radius, sensor.p_false: "
                                           r"4e\+03 scans kept with about 2.26e\+04 detections"):
        load_mission(path)
    data["sensor"]["p_false"] = 0.01
    path.write_text(yaml.safe_dump(data))
    assert load_mission(path).steps == 2000


def test_every_shipped_mission_and_every_method_fits():
    methods = ("sweep", "acoapf", "lawnmower", "lawnmower-lanes", "lawnmower-replan", "random")
    for name, path in packaged_missions().items():
        m = load_mission(path)
        check_budget(m, name, methods=methods)
        g = m.grid
        e = limits.estimate(cols=g.cols, rows=g.rows, cell_size=g.cell_size, radius=m.sensor.radius,
                     d_t=m.acoapf.d_t, uavs=len(m.uavs), steps=m.steps, method=m.method,
                     threats=len(m.truth.threats) if m.truth else 0)
        assert e.memory < limits.MEMORY_BUDGET_BYTES / 10, name
        assert e.seconds < limits.TIME_BUDGET_S / 10, name


def test_the_estimate_grows_with_each_product():
    base = dict(cols=100, rows=100, cell_size=100.0, radius=300.0, d_t=300.0, uavs=10,
                steps=200)
    e = limits.estimate(**base)
    grid = e.memory_parts[0][0]  # the grid-sized arrays: twice the cells, twice the bytes
    assert limits.estimate(**{**base, "cols": 200}).memory - e.memory >= grid
    assert limits.estimate(**{**base, "steps": 400}).seconds > 1.7 * e.seconds  # steps
    assert limits.estimate(**{**base, "radius": 3000.0}).seconds > 3 * e.seconds  # footprint
    assert limits.estimate(**{**base, "uavs": 20}).memory > e.memory  # agents
    assert limits.estimate(**base, threats=1000).seconds > 10 * e.seconds  # known threats
    # and the paper's 200 steps of 10 UAVs: a few seconds, as measured (~2 s)
    assert 1.0 < e.seconds < 10.0


def test_an_override_after_loading_is_checked_with_the_fields():
    m = load_mission(SMALL)
    import dataclasses

    with pytest.raises(MissionError, match=r"^x: steps, uavs: 10000000 steps x 3 UAVs"):
        check_budget(dataclasses.replace(m, steps=10_000_000), "x")
