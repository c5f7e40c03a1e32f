"""One log, one run, one mission: two logs joined end to end replay as the first run (and say
so), and `replay --mission` with another mission's file exits 2 unless --force."""

from __future__ import annotations

import dataclasses
import json

import pytest

from gcs_planner import cli
from gcs_planner.live.resume import check_log
from gcs_planner.offline.replay import LogError, read_log, record_of
from gcs_planner.offline.tlog import TlogWriter
from gcs_planner.report.summary import summarize
from swarm_loopback import EPOCH, run_lockstep
from tests.conftest import MISSIONS
from vehicle_sim.fleet import Fleet


@pytest.fixture(scope="module")
def short(small_mission):
    return dataclasses.replace(small_mission, steps=6)


def _flown(mission, path, seed, *, fleet=None, start=None, append=False):
    writer = TlogWriter(path, append=append)
    limit = None if start is None else start - EPOCH + 1200.0  # the limit counts from EPOCH
    result = run_lockstep(mission, seed, fleet=fleet, start=start, on_traffic=writer.write,
                          max_sim_seconds=limit)
    writer.close()
    assert result.runtime.completed
    return result


def _same_first_run(joined, first, mission):
    whole, alone = read_log(joined), read_log(first)
    assert record_of(whole, mission).paths() == record_of(alone, mission).paths()
    assert summarize(record_of(whole, mission)) == summarize(record_of(alone, mission))
    assert len(whole.journal) == len(alone.journal)
    return whole


def test_two_logs_joined_end_to_end_replay_as_the_first_and_say_so(short, tmp_path, capsys):
    a, b, joined = tmp_path / "a.tlog", tmp_path / "b.tlog", tmp_path / "joined.tlog"
    _flown(short, a, 1)
    # another demo later on: vehicle-sim started again (a new boot), another seed
    _flown(short, b, 2, fleet=Fleet(short, seed=2, start_time=EPOCH + 5000.0),
           start=EPOCH + 5000.0)
    joined.write_bytes(a.read_bytes() + b.read_bytes())
    whole = _same_first_run(joined, a, short)
    assert whole.second_run is not None and "booted again" in whole.second_run[1]
    assert any("a second run starts at record" in w and "Replayed the first run only" in w
               for w in whole.warnings), whole.warnings
    # the command says so and scores the first run
    out = tmp_path / "out.json"
    assert cli.main(["replay", str(joined), "--mission", str(MISSIONS / "small.yaml"),
                     "--json", str(out), "--force"]) == 0
    err = capsys.readouterr().err
    assert "a second run starts at record" in err and "booted again" in err, err
    alone = tmp_path / "alone.json"
    assert cli.main(["replay", str(a), "--json", str(alone)]) == 0
    first = json.loads(alone.read_text())
    mine = json.loads(out.read_text())
    assert mine["paths"] == first["paths"] and mine["coverage"] == first["coverage"]
    # the same logs the other way round: time runs backwards, the vehicles boot again
    joined.write_bytes(b.read_bytes() + a.read_bytes())
    _same_first_run(joined, b, short)
    # and a joined log is no log to resume from
    with pytest.raises(LogError, match="more than one run"):
        check_log(read_log(joined), short)


def test_a_second_planner_run_with_the_same_vehicles_starts_a_new_run(short, tmp_path):
    """No reboot between (real vehicles flown twice, one log appended to): the journal
    starting again at step 0 says it is another run."""
    log, first_only = tmp_path / "two.tlog", tmp_path / "one.tlog"
    fleet = Fleet(short, seed=1, start_time=EPOCH)
    first = _flown(short, log, 1, fleet=fleet)
    first_only.write_bytes(log.read_bytes())
    t = EPOCH + first.sim_seconds + 30.0
    for _ in range(100):
        t += 0.1
        fleet.step(t)
        fleet.outgoing()
    _flown(short, log, 1, fleet=fleet, start=t, append=True)
    whole = _same_first_run(log, first_only, short)
    assert whole.second_run is not None and "journal starts again" in whole.second_run[1]


def test_replay_with_another_missions_file_exits_2_unless_forced(small_mission, tmp_path,
                                                                  capsys):
    log = tmp_path / "small.tlog"
    _flown(dataclasses.replace(small_mission, steps=4), log, 1)
    paper = str(MISSIONS / "paper.yaml")
    assert cli.main(["replay", str(log), "--mission", paper]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "is not the mission this log flew" in err, err
    assert "--force" in err and "fingerprint" in err, err
    assert cli.main(["replay", str(log), "--mission", paper, "--force"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "is not the mission this log flew" in err, err
    # its own mission (steps as flown) is fine
    own = tmp_path / "own.yaml"
    own.write_text((MISSIONS / "small.yaml").read_text().replace("steps: 40", "steps: 4"))
    assert cli.main(["replay", str(log), "--mission", str(own)]) == 0
    assert "not the mission" not in capsys.readouterr().err
