"""Hostile mission files: every one ends in one clear line naming file and field, fast, small.

And a seeded fuzz of the loader: any mutation of a good file loads or raises MissionError,
nothing else escapes, nothing hangs.
"""

from __future__ import annotations

import os
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from gcs_planner import cli
from swarm_common.limits import MAX_FILE_BYTES
from swarm_common.mission import MissionError, load_mission, mission_from_dict
from vehicle_sim import cli as sim_cli

SMALL = Path(__file__).resolve().parent.parent / "missions" / "small.yaml"


def _small() -> str:
    return SMALL.read_text()


def _bomb() -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]" for k in range(1, 10)]
    return "\n".join(lines) + "\nname: *a9\n"


HOSTILE = {
    # name: (file text, what the one line must say)
    "alias-bomb": (_bomb, "aliases"),
    "alias-bomb-in-field": (lambda: _small().replace(
        "steps: 40", "x0: &x0 [1, 2, 3, 4, 5, 6, 7, 8, 9]\n" + "\n".join(
            f"x{k}: &x{k} [" + ", ".join([f"*x{k - 1}"] * 9) + "]" for k in range(1, 8))
        + "\nsteps: *x7"), "aliases"),
    "self-alias": (lambda: _small().replace("name: small", "name: &r [*r]"), "refers to itself"),
    "deep-list": (lambda: "name: " + "[" * 100_000 + "]" * 100_000 + "\n", "nested"),
    "deep-map": (lambda: "name: " + "{a: " * 5000 + "1" + "}" * 5000 + "\n", "nested"),
    "grid-30k": (lambda: _small().replace("cols: 20, rows: 20, cell_size: 100.0",
                                          "cols: 30000, rows: 30000, cell_size: 10.0"),
                 "grid.cols, grid.rows, uavs: 30000 x 30000 cells for 3 UAVs"),
    "grid-1e6": (lambda: _small().replace("cols: 20, rows: 20", "cols: 1000000, rows: 1000000"),
                 "grid.cols: must be <= 65535"),
    "cols-1e30": (lambda: _small().replace("cols: 20", "cols: " + "1" + "0" * 30),
                  "grid.cols: must be at most 2^53"),
    "steps-1e12": (lambda: _small().replace("steps: 40", "steps: 1000000000000"),
                   "steps, uavs: 1000000000000 steps x 3 UAVs"),
    "radius-1e300": (lambda: _small().replace("radius: 300.0", "radius: 1.0e+300"),
                     "sensor.radius: must be at most 1e+12"),
    "radius-200-cells": (lambda: _small().replace("radius: 300.0", "radius: 20000.0"),
                         "sensor.radius: 20000 m is 200 cells"),
    "inf": (lambda: _small().replace("speed: 10.0", "speed: .inf"),
            "vehicle.speed: must be finite"),
    "oversize": (lambda: _small() + "#" + "x" * (MAX_FILE_BYTES + 10) + "\n",
                 "more than the 262144"),
    "nul-bytes": (lambda: _small() + "\x00" * 100, "NUL"),
    "long-value": (lambda: _small().replace("steps: 40", "steps: '" + "z" * 100_000 + "'"),
                   "steps: must be an integer"),
    "long-key": (lambda: _small().replace("steps: 40", "? " + "z" * 100_000 + "\n: 1"),
                 "unknown field"),
}


def _one_line(exc: MissionError, path: Path) -> str:
    text = str(exc)
    assert "\n" not in text and len(text) < 500, text
    assert text.startswith(f"{path}: "), text
    return text


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_file_is_one_line_naming_file_and_field(tmp_path, name):
    make, expect = HOSTILE[name]
    path = tmp_path / f"{name}.yaml"
    path.write_text(make())
    tracemalloc.start()
    t0 = time.process_time()
    try:
        with pytest.raises(MissionError) as info:
            load_mission(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert time.process_time() - t0 < 5.0  # generous for a loaded CI box; ~0.1 s here
    assert peak < 100e6
    assert expect in _one_line(info.value, path)


def test_non_utf8_and_not_a_file(tmp_path):
    path = tmp_path / "latin.yaml"
    path.write_bytes(_small().encode() + b"# \xff\xfe\n")
    with pytest.raises(MissionError, match="not UTF-8"):
        load_mission(path)
    with pytest.raises(MissionError, match="Is a directory|not a regular file"):
        load_mission(tmp_path)
    for dev in ("/dev/zero", "/dev/urandom"):
        if os.path.exists(dev):
            with pytest.raises(MissionError, match="not a regular file"):
                load_mission(dev)


def test_commands_exit_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bomb.yaml"
    path.write_text(_bomb())
    for argv, main in ((["simulate", str(path)], cli.main), (["run", str(path)], cli.main),
                       (["demo", str(path)], cli.main), ([str(path)], sim_cli.main)):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and str(path) in err and "aliases" in err, err


def test_steps_override_is_held_to_the_budget(capsys):
    assert cli.main(["simulate", str(SMALL), "--steps", str(10**9)]) == 2
    assert "decisions at about 1 ms (sweep): take about" in capsys.readouterr().err


def test_good_missions_still_load():
    for name in ("small.yaml", "paper.yaml"):
        assert load_mission(SMALL.parent / name).uavs


# ----------------------------------------------------------------------------- fuzz

_TOKENS = ["&a ", "*a", "[", "]", "{", "}", ": ", "- ", "\n", "  ", "1e9", "-1", "0", ".nan",
           "99999999999999999999", "'", '"', "!!python/object:os.system", "~", "true", ",",
           "#", "\t", "?", "|", ">", "%YAML 1.1\n", "---\n", "...\n"]


def _mutate(text: str, rng: np.random.Generator) -> str:
    chars = list(text)
    for _ in range(int(rng.integers(1, 6))):
        kind = rng.integers(4)
        at = int(rng.integers(len(chars) + 1))
        if kind == 0 and chars:
            del chars[at: at + int(rng.integers(1, 40))]
        elif kind == 1:
            chars[at:at] = list(_TOKENS[int(rng.integers(len(_TOKENS)))])
        elif kind == 2 and chars:
            start = int(rng.integers(len(chars)))
            chars[at:at] = chars[start: start + int(rng.integers(1, 80))]
        else:
            chars[at:at] = [chr(int(rng.integers(1, 0x3000)))]
    return "".join(chars)


def test_fuzzed_mission_files_load_or_fail_cleanly(tmp_path):
    """500 seeded mutations of small.yaml: a Mission or a one-line MissionError, nothing
    else, each fast."""
    rng = np.random.default_rng(11)
    base = _small()
    path = tmp_path / "fuzz.yaml"
    outcomes = {"loaded": 0, "refused": 0}
    t_end = time.monotonic() + 20.0
    for _ in range(500):
        path.write_text(_mutate(base, rng), encoding="utf-8", errors="surrogatepass")
        t0 = time.process_time()
        try:
            load_mission(path)
            outcomes["loaded"] += 1
        except MissionError as exc:
            _one_line(exc, path)
            outcomes["refused"] += 1
        assert time.process_time() - t0 < 2.0
        if time.monotonic() > t_end:
            break
    assert outcomes["loaded"] and outcomes["refused"]


def _random_value(rng: np.random.Generator, depth: int = 0):
    kind = int(rng.integers(9 if depth < 3 else 6))
    return [lambda: None, lambda: bool(rng.integers(2)), lambda: int(rng.integers(-5, 70000)),
            lambda: float(rng.choice([0.0, -1.0, 1e300, float("nan"), 0.5, 100.0])),
            lambda: "x" * int(rng.integers(0, 200)), lambda: 10 ** int(rng.integers(0, 40)),
            lambda: [_random_value(rng, depth + 1) for _ in range(int(rng.integers(4)))],
            lambda: {str(k): _random_value(rng, depth + 1) for k in ("grid", "cols", "x", "count")
                     [: int(rng.integers(5))]},
            lambda: {"cols": _random_value(rng, depth + 1), "rows": 5, "cell_size": 10.0}][kind]()


def test_fuzzed_mission_dicts_load_or_fail_cleanly():
    import yaml

    rng = np.random.default_rng(12)
    base = yaml.safe_load(_small())
    sections = sorted(base) + ["uavs.count"]
    for _ in range(400):
        data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
        for _ in range(int(rng.integers(1, 4))):
            key = sections[int(rng.integers(len(sections)))]
            if key == "uavs.count":
                data["uavs"] = {"count": _random_value(rng)}
            elif isinstance(data.get(key), dict) and rng.integers(2):
                sub = sorted(data[key])
                data[key][sub[int(rng.integers(len(sub)))]] = _random_value(rng)
            else:
                data[key] = _random_value(rng)
        try:
            mission_from_dict(data, "fuzz.yaml")
        except MissionError as exc:
            assert "\n" not in str(exc) and len(str(exc)) < 500, str(exc)
