"""Mission files that load today but should not, or print what they should not: a key given
twice, a threat over a launch point or over the whole area, and names full of control
characters or 200 KB long."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from gcs_planner import cli
from swarm_common.geo import LatLon, ne_to_latlon
from swarm_common.limits import load_yaml
from swarm_common.mission import MissionError, load_mission
from vehicle_sim import cli as sim_cli

SMALL = Path(__file__).resolve().parent.parent / "missions" / "small.yaml"


def _write(tmp_path: Path, text: str, name: str = "m.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _line(text: str, needle: str) -> int:
    return next(n for n, line in enumerate(text.splitlines(), 1) if needle in line)


# ---------------------------------------------------------------- keys given twice

def test_a_key_given_twice_is_refused_naming_both_lines(tmp_path):
    base = SMALL.read_text()
    text = base.replace("steps: 40", "steps: 40\nflight: {altitude: 50.0}")
    path = _write(tmp_path, text)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    first, second = _line(text, "flight: {altitude: 30.0}"), _line(text, "flight: {altitude: 50")
    assert str(info.value) == (f"{path}: 'flight' is given twice, at lines {min(first, second)} "
                               f"and {max(first, second)} (a key may be given once)")
    # nested, and in flow style
    text = base.replace("cols: 20, rows: 20", "cols: 20, rows: 20, cols: 30")
    with pytest.raises(MissionError, match=r"'cols' is given twice, at lines 6 and 6"):
        load_mission(_write(tmp_path, text))
    text = base.replace("  d_t: 300.0\n", "  d_t: 300.0\n  d_0: 50.0\n  d_t: 600.0\n")
    with pytest.raises(MissionError, match=r"'d_t' is given twice, at lines 20 and 22") as info:
        load_mission(_write(tmp_path, text))
    assert _line(text, "d_t: 300.0") == 20 and _line(text, "d_t: 600.0") == 22
    assert cli.main(["simulate", str(_write(tmp_path, text))]) == 2


def test_merge_keys_may_still_be_overridden():
    data = load_yaml("base: &b {a: 1, b: 2}\nx:\n  <<: *b\n  a: 3\n"
                     "y: &y {<<: *b, b: 4}\nz: {<<: *y, a: 5}\n")
    assert data["x"] == {"a": 3, "b": 2} and data["y"] == {"a": 1, "b": 4}
    assert data["z"] == {"a": 5, "b": 4}


def test_every_shipped_mission_has_unique_keys():
    for path in sorted((SMALL.parent).rglob("*.yaml")):
        load_mission(path)


# ---------------------------------------------------------------- threats

def _small_with(**changes) -> dict:
    data = yaml.safe_load(SMALL.read_text())
    data.update(changes)
    return data


def test_a_threat_over_a_launch_point_is_refused_naming_the_uav(tmp_path):
    # UAV 2 stands at the centre of cell [10, 0]: (1050, 50) m
    threats = [{"x": 1000, "y": 1000, "radius": 250}, {"x": 1080, "y": 120, "radius": 100}]
    data = _small_with(truth={"targets": [{"x": 450, "y": 1250}], "threats": threats})
    path = _write(tmp_path, yaml.safe_dump(data))
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(info.value) == (f"{path}: truth.threats[1]: the threat at (1080, 120) m of "
                               "radius 100 m covers UAV 2's launch point (1050, 50) m in cell "
                               "[10, 0] (uavs[1])")
    assert cli.main(["simulate", str(path)]) == 2
    # where a home is given, the vehicle stands there: a small threat over it, not over the
    # cell's centre
    data["truth"]["threats"][1] = {"x": 1095, "y": 95, "radius": 20}
    assert load_mission(_write(tmp_path, yaml.safe_dump(data), "centre.yaml"))
    home = ne_to_latlon(LatLon(-35.363262, 149.165237), 90.0, 1090.0)  # (1090, 90) m
    data["uavs"][1]["home"] = {"lat": home.lat, "lon": home.lon}
    with pytest.raises(MissionError, match=r"truth.threats\[1\]: .* covers UAV 2's launch "
                                           r"point \(1090, 90\) m"):
        load_mission(_write(tmp_path, yaml.safe_dump(data), "home.yaml"))
    # a pop-up threat there at step 0 too; later, when the UAVs have left, it may
    data = _small_with()
    data["events"] = [{"step": 0, "kind": "threat", "x": 360, "y": 40, "radius": 30}]
    with pytest.raises(MissionError, match=r"events\[0\]: .* covers UAV 1's launch point"):
        load_mission(_write(tmp_path, yaml.safe_dump(data), "popup.yaml"))
    data["events"][0]["step"] = 5
    assert load_mission(_write(tmp_path, yaml.safe_dump(data), "later.yaml")).events


def test_a_threat_over_the_whole_area_is_refused_naming_the_threat(tmp_path):
    # the 2 km x 2 km area has its far corners 1414 m from its centre
    threats = [{"x": 400, "y": 600, "radius": 150}, {"x": 1000, "y": 1000, "radius": 1500}]
    data = _small_with(truth={"targets": [], "threats": threats})
    path = _write(tmp_path, yaml.safe_dump(data))
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(info.value) == (f"{path}: truth.threats[1].radius: the threat at (1000, 1000) m "
                               "of radius 1500 m covers the whole 2000 x 2000 m area")
    data["events"] = [{"step": 9, "kind": "threat", "x": 10, "y": 1990, "radius": 3000}]
    data["truth"]["threats"] = threats[:1]
    with pytest.raises(MissionError, match=r"events\[0\].radius: .* covers the whole"):
        load_mission(_write(tmp_path, yaml.safe_dump(data), "popup.yaml"))
    assert sim_cli.main([str(path)]) == 2


# ---------------------------------------------------------------- names printed

NASTY = "\x1b[2J\x1b]0;owned\x07" + "n" * 200_000 + "\r\nFAKE: all targets found"


def test_names_are_printed_escaped_and_short(tmp_path, capsys):
    data = _small_with(name=NASTY, steps=3)
    path = _write(tmp_path, yaml.safe_dump(data, width=10**7))
    assert load_mission(path).name == NASTY  # kept whole (the JSON has it, escaped by JSON)
    assert cli.main(["simulate", str(path)]) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert first.startswith(r"mission \x1b[2J\x1b]0;owned\x07nnn"), first[:100]
    assert f"({len(NASTY)} characters)" in first and len(first) < 300, first[:300]
    assert "\x1b" not in out and "\x07" not in out and "FAKE" not in out
    # an error that names the mission: one short line, escaped, from both programs
    data.pop("truth")
    path = _write(tmp_path, yaml.safe_dump(data, width=10**7), "no-truth.yaml")
    for main in (cli.main, sim_cli.main):
        argv = ["simulate", str(path)] if main is cli.main else [str(path)]
        assert main(argv) == 2
        captured = capsys.readouterr()
        err = captured.err + captured.out
        assert "\x1b" not in err and len(err) < 3000, err[:300]
        assert len(err.strip().splitlines()) == 1, err[:300]


def test_printable_escapes_every_control_and_format_character():
    from swarm_common.limits import printable

    assert printable("a\tb\x00c\x7f\x9b\u202e\u2028d") == r"a\tb\x00c\x7f\x9b\u202e\u2028d"
    assert printable("é 中 ok") == "é 中 ok"
    assert printable("x" * 100, 10) == "xxxxxxxxxx... (100 characters)"
