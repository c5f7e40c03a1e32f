"""What a new user reads and sees: figure titles, legends and scale; a mistyped mission
name; `demo` with no arguments; the length of a long flight said before it starts; the
default method as every command's --help describes it."""

from __future__ import annotations

import dataclasses
import re
import shlex
from pathlib import Path

import matplotlib.pyplot as plt
import pytest
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

from gcs_planner.cli import build_parser, main
from gcs_planner.cli.common import DEFAULT_METHOD
from gcs_planner.live.duration import flight_seconds
from gcs_planner.offline.headless import simulate
from gcs_planner.report.plots import figure_title, paths_axes
from swarm_common.mission import Mission, load_mission, scaled

ROOT = Path(__file__).resolve().parent.parent


# ---------------------------------------------------------------------------- figures

@pytest.mark.parametrize("method, case, label", [
    (None, None, "sweep"), ("acoapf", 1, "ACOAPF case 1"), ("lawnmower-lanes", None,
                                                            "lawnmower-lanes")])
def test_every_figure_title_names_the_method_flown(small_mission, method, case, label):
    m = small_mission
    if method is not None:
        m = dataclasses.replace(m, method=method)
    if case is not None:
        m = dataclasses.replace(m, case=case)
    record = simulate(dataclasses.replace(m, steps=3), 1).record
    title = figure_title(record)
    assert title == f"small: {label}, seed 1, 3 steps"
    if label == "sweep":
        assert "case" not in title


def test_the_paths_figure_has_threats_and_missed_targets_in_its_legend_and_a_scale(
        paper_mission):
    result = simulate(dataclasses.replace(paper_mission, steps=40), 1)
    confirmed = [tuple(c) for c in result.summary["confirmed_cells"]]
    fig = paths_axes(cols=100, rows=100, cell_size=1000.0, paths=result.record.paths(),
                     truth=paper_mission.truth, title="t", confirmed=confirmed)
    try:
        (ax,) = fig.axes
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        found = result.summary["targets_found"]
        assert f"threats ({len(paper_mission.truth.threats)})" in labels
        assert f"targets found ({found})" in labels
        assert f"targets missed ({len(paper_mission.truth.targets) - found})" in labels
        assert "km" in ax.get_xlabel() and "east" in ax.get_xlabel()
        assert "north" in ax.get_ylabel()
        bars = [a for a in ax.artists if isinstance(a, AnchoredSizeBar)]
        assert len(bars) == 1 and bars[0].txt_label.get_text() == "20 km"
        assert any(t.get_text() == "N" for t in ax.texts)  # the north arrow
    finally:
        plt.close(fig)
    small = paths_axes(cols=20, rows=20, cell_size=100.0, paths={}, title="t")
    try:
        assert "/ m east" in small.axes[0].get_xlabel()  # a small area in metres
    finally:
        plt.close(small)


# ---------------------------------------------------------------------------- messages

def test_a_mistyped_mission_name_suggests_the_nearest_shipped_one(capsys, tmp_path,
                                                                 monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "papr"]) == 2
    err = capsys.readouterr().err
    assert "papr: cannot read: No such file or directory" in err
    assert "did you mean paper?" in err and "`gcs-planner missions`" in err
    assert main(["demo", "missions/smal.yaml"]) == 2
    assert "did you mean small?" in capsys.readouterr().err
    assert main(["simulate", "zzzz"]) == 2
    err = capsys.readouterr().err
    assert "did you mean" not in err and "`gcs-planner missions`" in err


class Flown(Exception):
    """Raised by the stand-in for the demo's flight, with what it was asked to fly."""


@pytest.fixture()
def no_flight(monkeypatch, capsys):
    """`run_demo` replaced by a stand-in that records its arguments and what was printed
    before it was called, then stops the command."""
    import gcs_planner.live.demo as demo

    def fake(mission, *, out_dir, seed, speedup, **kw):
        raise Flown({"mission": mission, "out": str(out_dir), "seed": seed,
                     "speedup": speedup, "printed": capsys.readouterr().out})

    monkeypatch.setattr(demo, "run_demo", fake)

    def fly(*argv):
        with pytest.raises(Flown) as caught:
            main(["demo", *argv])
        return caught.value.args[0]

    return fly


def test_demo_with_no_arguments_flies_what_make_demo_flies(no_flight):
    line = next(ln for ln in (ROOT / "Makefile").read_text().splitlines()
                if "gcs-planner demo" in ln)
    words = shlex.split(line.split("gcs-planner demo", 1)[1].replace("\\", ""))
    following = (ROOT / "Makefile").read_text().split(line, 1)[1].splitlines()[0]
    words += shlex.split(following)  # the recipe goes on on the next line
    make = no_flight(*words)
    bare = no_flight()
    assert "what `make demo` flies" in bare["printed"]
    assert bare["mission"] == make["mission"]
    assert bare["mission"].grid.cell_size == 100.0 and bare["mission"].name == "paper"
    assert (bare["speedup"], bare["seed"], bare["out"]) == (40.0, 1, "demo-out")
    assert (make["speedup"], make["seed"], make["out"]) == (40.0, 1, "demo-out")
    # a mission given: its own scale, the usual speed-up
    small = no_flight("small")
    assert small["mission"].grid.cell_size == 100.0 and small["speedup"] == 10.0


def test_a_long_unscaled_demo_says_how_long_before_it_starts(no_flight):
    long = no_flight("paper")
    said = re.search(r"this flight takes about (\d+) min of wall time \((\S+) h of the "
                     r"vehicles' time at 10x\); --scale 0.1 flies the same search in cell "
                     r"units in about (\d+) min", long["printed"])
    assert said, long["printed"]
    assert 25 <= int(said[1]) <= 40  # the "about 30 minutes"
    assert int(said[3]) <= 6
    assert "this flight takes" not in no_flight()["printed"]  # make demo's 80 s: no word


def test_the_flight_estimate_is_near_the_flights_measured(paper_mission, small_mission):
    # benchmarks/RESULTS.md: the demo (paper at 1:10, sweep) flew 3080 s of vehicle time;
    # the small mission at 40x 783 s (this session's demo)
    assert flight_seconds(scaled(paper_mission, 0.1)) == pytest.approx(3080, rel=0.1)
    assert flight_seconds(small_mission) == pytest.approx(783, rel=0.1)


def test_every_commands_help_describes_the_default_method_as_it_is():
    default = next(f.default for f in dataclasses.fields(Mission) if f.name == "method")
    assert DEFAULT_METHOD == default == "sweep"
    assert load_mission("paper").method == default
    parser = build_parser()
    assert f"Default method: {default}" in " ".join(parser.format_help().split())
    sub = next(a for a in parser._actions if a.dest == "command")
    for name in ("simulate", "bench", "run", "demo", "replay", "sitl"):
        text = " ".join(sub.choices[name].format_help().split())
        assert default in text, name
        assert "ACOAPF loop" not in text, name
        if "--method" in text:
            assert f"the mission's `method`, {default} unless" in text, name
