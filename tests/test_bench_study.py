"""The benchmark study: a folder of missions, every method, a parameter sweep, and the same
study on a Dask cluster (a LocalCluster on 127.0.0.1) giving the local figures to the bit."""

from __future__ import annotations

import copy

import pytest
import yaml

from gcs_planner.cli import main
from gcs_planner.offline.bench import METHODS, load_missions, parse_sweep, run_study, study_tables
from swarm_common.mission import MissionError
from tests.conftest import MISSIONS

FAST = [m for m in METHODS if m.method in ("acoapf", "lawnmower-replan")][:2]


@pytest.fixture()
def folder(tmp_path):
    """Two small missions (one with a loss and a pop-up) in a folder, 12 steps each."""
    d = yaml.safe_load((MISSIONS / "small.yaml").read_text())
    d["steps"] = 12
    (tmp_path / "a.yaml").write_text(yaml.safe_dump(dict(d, name="a")))
    e = copy.deepcopy(d)
    e.update(name="b", events=[{"step": 5, "kind": "lost", "uavs": [3]},
                               {"step": 3, "kind": "target", "x": 950, "y": 450}])
    (tmp_path / "b.yaml").write_text(yaml.safe_dump(e))
    return tmp_path


def test_the_benchmark_set_loads_and_spans_what_it_should():
    missions = load_missions(MISSIONS / "bench")
    names = {m.name for m in missions}
    assert {"paper", "corridor", "clusters", "large", "loss", "tiny"} <= names
    sizes = [len(m.uavs) for m in missions]
    cells = [m.grid.cols * m.grid.rows for m in missions]
    assert min(sizes) == 2 and max(sizes) == 30
    assert min(cells) == 100 and max(cells) == 300 * 300
    kinds = {e.kind for m in missions for e in m.events}
    assert {"lost", "target", "threat"} <= kinds


def test_a_folder_study_over_every_method_with_a_sweep(folder, tmp_path, capsys):
    out = tmp_path / "tables.md"
    assert main(["bench", str(folder), "--seeds", "2", "--workers", "1", "--sweep",
                 "acoapf.omega=0,0.5", "--out", str(out)]) == 0
    text = out.read_text()
    for label in ("### a [acoapf.omega=0]", "### a [acoapf.omega=0.5]", "### b [acoapf.omega=0]",
                  "2 events"):
        assert label in text
    for m in METHODS:
        assert f"| {m.label} | 2 |" in text
    assert "Paper Case" not in text  # the paper's figures belong to the paper mission only
    assert "[" in capsys.readouterr().err  # the progress bar


def test_bad_sweeps_and_folders_exit_2(folder, tmp_path, capsys):
    assert main(["bench", str(folder), "--seeds", "1", "--sweep", "acoapf.nope=1"]) == 2
    assert "no such mission field" in capsys.readouterr().err
    assert main(["bench", str(folder), "--seeds", "1", "--sweep", "steps=-3"]) == 2
    assert "steps: must be >= 1" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["bench", str(tmp_path / "empty"), "--seeds", "1"]) == 2
    with pytest.raises(MissionError):
        parse_sweep("omega")


def test_the_dask_run_equals_the_local_run(folder, tmp_path):
    import distributed

    missions = load_missions(folder)
    local = run_study(missions, 2, methods=FAST, workers=1,
                      sweep=("acoapf.omega", [0.0, 0.5]))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        remote = run_study(missions, 2, methods=FAST, scheduler=cluster.scheduler_address,
                           sweep=("acoapf.omega", [0.0, 0.5]))
        # and the command line, every method, against its local run
        for where, extra in (("dask", ["--scheduler", cluster.scheduler_address]),
                             ("local", ["--workers", "1"])):
            assert main(["bench", str(folder / "b.yaml"), "--seeds", "1", "--json",
                         str(tmp_path / f"{where}.json")] + extra) == 0
    assert (tmp_path / "dask.json").read_text() == (tmp_path / "local.json").read_text()
    assert remote == local
    assert len(local) == 2 * 2 * len(FAST) * 2
    assert study_tables(remote, missions) == study_tables(local, missions)
