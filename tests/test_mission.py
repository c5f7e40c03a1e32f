"""Mission files: the paper's values, defaults, validation naming file and field."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

from swarm_common.mission import (
    MissionError,
    dump_mission,
    load_mission,
    mission_from_dict,
    mission_to_dict,
    scaled,
)
from tests.conftest import MISSIONS, build


def test_paper_mission_is_section_3(paper_mission):
    m = paper_mission
    assert (m.grid.cols, m.grid.rows, m.grid.cell_size) == (100, 100, 1000.0)
    assert len(m.uavs) == 10 and m.steps == 200 and m.case == 2
    assert (m.sensor.radius, m.sensor.p_detect, m.sensor.p_false) == (3000.0, 0.9, 0.1)
    a = m.acoapf
    assert (a.theta_max, a.local_decrement, a.global_increment, a.uncertainty) == (
        45.0, 0.8, 80.0, 0.02)
    assert (a.alpha, a.beta, a.n_t) == (1.0, 3.0, 10)
    targets = [(t.x / 1000, t.y / 1000) for t in m.truth.targets]
    assert len(targets) == 18
    assert targets[0] == (8, 15) and targets[8] == (50, 70) and targets[17] == (95, 95)
    threats = [(t.x / 1000, t.y / 1000, t.radius / 1000) for t in m.truth.threats]
    assert threats == [(20, 70, 6), (85, 60, 4), (60, 30, 6), (25, 25, 2), (70, 85, 3)]


def test_every_open_choice_is_a_named_field_in_paper_yaml():
    """The paper file spells out each choice the paper leaves open, with a comment."""
    text = (MISSIONS / "paper.yaml").read_text()
    for name in ("tau:", "prior:", "confirm_threshold:", "d_t:", "k_r:", "d_0:", "d_m:",
                 "d_min:", "comm_range:", "global_interval:", "omega:", "altitude:", "heading"):
        lines = [ln for ln in text.splitlines() if name in ln]
        assert lines, name
        assert any("#" in ln for ln in lines), f"{name} has no comment"


def test_defaults_fill_missing_sections(small_mission):
    m = small_mission
    assert m.acoapf.theta_max == 45.0 and m.acoapf.confirm_threshold == 0.9999
    assert m.origin.lat == pytest.approx(-35.363262)
    assert m.trigger_radius == pytest.approx(10.0)
    assert m.scan_min_altitude == pytest.approx(27.0)


def test_uav_count_shorthand_spreads_along_south_edge(small_dict):
    small_dict["uavs"] = {"count": 4}
    m = build(small_dict)
    assert [u.sysid for u in m.uavs] == [1, 2, 3, 4]
    assert [u.cell for u in m.uavs] == [(2, 0), (7, 0), (12, 0), (17, 0)]


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.pop("grid"), "test.yaml: grid: missing"),
    (lambda d: d["grid"].pop("cols"), "test.yaml: grid.cols: missing"),
    (lambda d: d["grid"].update(cols="ten"), "test.yaml: grid.cols: must be an integer"),
    (lambda d: d["grid"].update(cols=2.5), "test.yaml: grid.cols: must be an integer"),
    (lambda d: d["sensor"].update(radius=-3), "test.yaml: sensor.radius: must be > 0"),
    (lambda d: d["sensor"].update(p_detect=True), "test.yaml: sensor.p_detect: must be a number"),
    (lambda d: d["truth"]["threats"][1].update(radius=-1),
     "test.yaml: truth.threats[1].radius: must be > 0"),
    (lambda d: d["truth"]["targets"][2].update(x=2500),
     "test.yaml: truth.targets[2].x: 2500 is outside the area"),
    (lambda d: d["truth"]["targets"][0].pop("y"), "test.yaml: truth.targets[0].y: missing"),
    (lambda d: d["acoapf"].update(alhpa=1), "test.yaml: acoapf.alhpa: unknown field"),
    (lambda d: d["uavs"][1].update(sysid=1), "test.yaml: uavs[1].sysid: 1 is already used"),
    (lambda d: d["uavs"][0].update(cell=[30, 0]), "test.yaml: uavs[0].cell: [30, 0] is outside"),
    (lambda d: d["uavs"][0].update(cell=[3]), "test.yaml: uavs[0].cell: must be a list of 2"),
    (lambda d: d.update(case=3), "test.yaml: case: must be one of 1, 2"),
    (lambda d: d["acoapf"].update(share="all"), "test.yaml: acoapf.share: must be one of"),
    (lambda d: d["acoapf"].update(d_0=400.0), "test.yaml: acoapf.d_0: must be < d_m"),
    (lambda d: d.update(steps=0), "test.yaml: steps: must be >= 1"),
    (lambda d: d["truth"].update(targets={"x": 1}), "test.yaml: truth.targets: must be a list"),
])
def test_malformed_missions_name_the_field(small_dict, edit, message):
    edit(small_dict)
    with pytest.raises(MissionError) as err:
        build(small_dict)
    assert str(err.value).startswith(message), str(err.value)


def test_bad_files(tmp_path):
    bad = tmp_path / "x.yaml"
    bad.write_text("grid: [1, 2\n")
    with pytest.raises(MissionError, match=r"x\.yaml: line \d+: not valid YAML"):
        load_mission(bad)
    with pytest.raises(MissionError, match="cannot read"):
        load_mission(tmp_path / "missing.yaml")
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(MissionError, match="must be a mapping at the top level"):
        load_mission(bad)


def test_round_trip_dump_and_load(tmp_path, paper_mission):
    path = tmp_path / "flown.yaml"
    dump_mission(paper_mission, path)
    again = load_mission(path)
    assert again == paper_mission
    assert mission_from_dict(mission_to_dict(paper_mission.without_truth())).truth is None


def test_scaled_mission_changes_lengths_only(paper_mission):
    s = scaled(paper_mission, 0.1)
    assert s.grid.cell_size == pytest.approx(100.0) and s.sensor.radius == pytest.approx(300.0)
    assert s.truth.threats[0].radius == pytest.approx(600.0)
    assert s.truth.targets[0].x == pytest.approx(800.0)
    assert s.acoapf.d_min == pytest.approx(50.0) and s.acoapf.comm_range == pytest.approx(2000.0)
    assert s.flight.altitude == paper_mission.flight.altitude
    assert s.vehicle.speed == paper_mission.vehicle.speed
    assert s.acoapf.alpha == paper_mission.acoapf.alpha


@pytest.mark.parametrize("command", ["simulate", "bench"])
def test_cli_rejects_malformed_mission_with_exit_2(tmp_path, small_dict, command):
    small_dict["truth"]["threats"][0]["radius"] = -5
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(small_dict))
    proc = subprocess.run([sys.executable, "-m", "gcs_planner.cli", command, str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert f"{path}: truth.threats[0].radius: must be > 0" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_home_outside_its_launch_cell_is_refused_naming_the_field(small_dict):
    small_dict["uavs"][1]["home"] = {"lat": -35.3, "lon": 149.2}
    with pytest.raises(MissionError, match=r"test.yaml: uavs\[1\].home: .* not in the launch "
                                           r"cell \[10, 0\]"):
        build(small_dict)
    small_dict["uavs"][1]["home"] = {"lat": -35.363262}
    with pytest.raises(MissionError, match=r"uavs\[1\].home.lon: missing"):
        build(small_dict)
