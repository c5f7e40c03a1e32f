"""Resume after a real SIGKILL: vehicle-sim and `gcs-planner run` as processes over UDP on
loopback, the planner killed mid-search and started again with `--resume LOG.tlog` within
FS_GCS_TIMEOUT (`planner.gcs_timeout_s`: 120 s of the vehicles' time, 6 s of wall time at
20x). The vehicles hover in GUIDED meanwhile, and the whole mission's summary is the
uninterrupted run's, field for field. (A gap longer than FS_GCS_TIMEOUT, the vehicles gone
RTL through the GCS failsafe, and a vehicle taken over meanwhile: tests/test_resume.py, in
lockstep.)"""

from __future__ import annotations

import dataclasses
import json
import signal
import subprocess
import sys
import time

import pytest

from gcs_planner.live.transport import open_link
from gcs_planner.offline.headless import simulate
from gcs_planner.offline.redecide import redecide
from gcs_planner.offline.replay import read_log
from gcs_planner.report.summary import SUMMARY_KEYS
from swarm_common.mission import dump_mission

SPEEDUP = 20.0
GCS_TIMEOUT_S = 120.0  # FS_GCS_TIMEOUT (vehicle time): 6 s of wall time at 20x
SEED = 3


@pytest.fixture()
def quick(small_mission, tmp_path):
    m = dataclasses.replace(small_mission, steps=12, planner=dataclasses.replace(
        small_mission.planner, gcs_timeout_s=GCS_TIMEOUT_S))
    path = tmp_path / "quick.yaml"
    dump_mission(m, path)
    return m, path


def _free_ports(n: int) -> list[int]:
    links = [open_link("udpin:127.0.0.1:0") for _ in range(n)]
    ports = [link.local_port for link in links]
    for link in links:
        link.close()
    return ports


def _planner(path, ports, tlog, *extra):
    return subprocess.Popen(
        [sys.executable, "-m", "gcs_planner.cli", "run", str(path), "--speedup", str(SPEEDUP),
         "--seed", str(SEED), "--tlog", str(tlog), *extra]
        + sum((["--connect", f"udpin:127.0.0.1:{p}"] for p in ports), []),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_round(tlog, round_step: int, proc, timeout: float = 120.0) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        time.sleep(0.3)
        if tlog.exists() and tlog.stat().st_size:
            journal = read_log(tlog).journal
            if journal and journal[-1][1].step >= round_step:
                return
    raise AssertionError(f"no decision at step {round_step} in {timeout} s")


def _fly(quick, tmp_path):
    m, path = quick
    ports = _free_ports(len(m.uavs))
    sim_log = open(tmp_path / "vehicle-sim.log", "w")  # noqa: SIM115 (closed below)
    sim = subprocess.Popen([sys.executable, "-m", "vehicle_sim.cli", str(path), "--speedup",
                            str(SPEEDUP), "--seed", str(SEED)]
                           + sum((["--out", f"udpout:127.0.0.1:{p}"] for p in ports), []),
                           stdout=sim_log, stderr=subprocess.STDOUT)
    tlog = tmp_path / "run.tlog"
    first = _planner(path, ports, tlog)
    second = None
    try:
        _wait_for_round(tlog, 5, first)
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=10)
        killed_at = read_log(tlog).journal[-1][1].step
        second = _planner(path, ports, tlog, "--resume", str(tlog), "--json",
                          str(tmp_path / "resumed.json"))
        out, err = second.communicate(timeout=240)
    finally:
        for proc in (first, second):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
        sim.send_signal(signal.SIGINT)
        sim.wait(timeout=20)
        sim_log.close()
    assert first.returncode == -signal.SIGKILL
    assert second.returncode == 0, (out + err)[-4000:]
    assert "Traceback" not in err
    summary = json.loads((tmp_path / "resumed.json").read_text())
    return m, tlog, killed_at, out + err, summary


def test_resume_after_sigkill_within_the_gcs_timeout_equals_the_uninterrupted_run(
        quick, tmp_path):
    m, tlog, killed_at, text, summary = _fly(quick, tmp_path)
    assert 0 < killed_at < m.steps - 2
    after = text.split("resumed from")[1]
    for u in m.uavs:  # taken where they were, in GUIDED: no failsafe, no take-off
        assert f"UAV {u.sysid}: flying; back to the search where it was" in after
    assert "takeoff" not in after and "found in" not in after
    # every field of the decision-level summary (SUMMARY_KEYS: coverage and its curve,
    # targets, incursions, collisions, separation, decisions, confirmed cells, paths, ...) is
    # the uninterrupted run's; the uninterrupted run being the headless one, which a live
    # run equals (tests/test_live_udp.py). Not compared: the `flight` block, what was flown
    # rather than decided (the hover while the planner was down adds time).
    full = simulate(m, SEED).summary
    for key in SUMMARY_KEYS:
        assert summary[key] == full[key], key
    assert summary["flight"]["flown_threat_incursions"] == 0
    whole = read_log(tlog)
    assert redecide(whole, m).divergence is None

