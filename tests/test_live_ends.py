"""How a live run ends when it does not end well: a Ctrl-C'd demo's summary stops where the
run stopped, `run` with no vehicle says what it waits for and gives up, and a demo killed
with SIGKILL takes its vehicle-sim with it. All on loopback, ephemeral ports; every process
started here is stopped here."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from gcs_planner import cli
from gcs_planner.offline.headless import simulate
from gcs_planner.offline.replay import read_log
from swarm_common.mission import load_mission

ROOT = Path(__file__).resolve().parent.parent
SMALL = ROOT / "missions" / "small.yaml"
HANG_S = 120.0  # guards against a hang only; nothing here is timed


def _wait(what: str, ready, limit: float = HANG_S):
    end = time.monotonic() + limit
    while time.monotonic() < end:
        value = ready()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"still waiting for {what} after {limit:.0f} s")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=30)


def _decided_step(tlog: Path) -> int:
    """The highest step the planner's journal shows decided so far (-1: none yet)."""
    if not tlog.exists() or tlog.stat().st_size == 0:
        return -1
    try:
        return max((m.step for _, m in read_log(tlog).journal), default=-1)
    except Exception:  # a log being written: not readable yet
        return -1


def test_a_ctrl_c_demo_summary_says_where_it_stopped_and_claims_nothing_after(tmp_path):
    # 60 steps, so that a curve counted to the end would show "step 50"; a start-up wait of
    # 2000 planner seconds (50 s of wall time at 40x), so that a loaded machine does not fail
    # a vehicle before the search (the planner's clock is the vehicles', item 1 of issue 18)
    data = yaml.safe_load(SMALL.read_text())
    data.update(steps=60, planner={"startup_timeout_s": 2000.0})
    path = tmp_path / "sixty.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "demo"
    demo = subprocess.Popen([sys.executable, "-m", "gcs_planner.cli", "-q", "demo",
                             str(path), "--speedup", "40", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=ROOT)
    try:
        def third_step() -> bool:
            if demo.poll() is not None:
                raise AssertionError(f"the demo ended first, exit {demo.returncode}: "
                                     f"{demo.stdout.read()[-2000:]} {demo.stderr.read()[-2000:]}")
            return _decided_step(out / "mission.tlog") >= 3

        _wait("the demo's 3rd step", third_step)
        demo.send_signal(signal.SIGINT)
        stdout, stderr = demo.communicate(timeout=HANG_S)
    finally:
        _stop(demo)
    assert demo.returncode == 130, stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    stopped = summary["stopped_at_step"]
    assert 3 <= stopped < 60, stopped
    curve = summary["coverage_curve"]
    assert len(curve) == stopped + 1 and summary["coverage"] == curve[-1]
    assert summary["steps"] == 60  # what was asked, beside where it stopped
    first = stdout.splitlines()[1]
    assert first.startswith("mission small:") and f"STOPPED at step {stopped}" in first, stdout
    assert "step 50:" not in stdout and "step 200:" not in stdout, stdout
    # a run that went to its end says nothing of the kind
    assert "stopped_at_step" not in simulate(load_mission(SMALL), 1).summary


def test_run_with_no_vehicle_names_what_it_waits_for_and_gives_up(tmp_path, capsys):
    data = yaml.safe_load(SMALL.read_text())
    data["planner"] = {"startup_timeout_s": 2.0}
    path = tmp_path / "alone.yaml"
    path.write_text(yaml.safe_dump(data))
    code = cli.main(["run", str(path), "--connect", "udpin:127.0.0.1:0"])
    captured = capsys.readouterr()
    err = captured.err
    assert code == 3, err[-2000:]  # the README's exit code: not every vehicle completed
    assert "listening/connecting on udpin:127.0.0.1:" in err and ":0\n" not in err, err
    hint = next(line for line in err.splitlines() if "waiting for UAV 1, 2, 3" in line)
    assert "no heartbeat from system ids 1, 2, 3 on udpin:127.0.0.1:" in hint, hint
    assert ("given up after planner.startup_timeout_s = 2 s of the planner's clock and at "
            "least 2 s of wall time") in hint, hint
    for sysid in (1, 2, 3):
        assert (f"UAV {sysid}: giving up at connecting: nothing heard from system id {sysid} "
                "in 2 s of the planner's clock, ") in err, err
        assert "s of wall time (planner.startup_timeout_s = 2 s)" in err, err
    assert "not completed: UAV 1 failed, UAV 2 failed, UAV 3 failed" in captured.out


def _children(pid: int) -> list[int]:
    kids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(entry))
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_a_demo_killed_with_sigkill_leaves_no_vehicle_sim(tmp_path):
    out = tmp_path / "demo"
    demo = subprocess.Popen([sys.executable, "-m", "gcs_planner.cli", "-q", "demo",
                             str(SMALL), "--speedup", "1", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    sims: list[int] = []
    try:
        sims = _wait("vehicle-sim under the demo", lambda: [
            p for p in _children(demo.pid)
            if b"vehicle-sim" in Path(f"/proc/{p}/cmdline").read_bytes()])
        _wait("vehicle-sim's first line", lambda: (out / "vehicle-sim.log").exists()
              and "Ctrl-C to stop" in (out / "vehicle-sim.log").read_text())
        demo.send_signal(signal.SIGKILL)
        demo.wait(timeout=30)
        left = [p for p in sims if _alive(p)]
        end = time.monotonic() + 30.0
        while left and time.monotonic() < end:
            time.sleep(0.2)
            left = [p for p in sims if _alive(p)]
        assert not left, f"vehicle-sim {left} outlived the demo"
    finally:
        _stop(demo)
        for p in sims:  # before the fix: it is ours to stop
            if _alive(p):
                os.kill(p, signal.SIGKILL)
