"""Slower, never wrong (issue 18): a short mission flown live, `gcs-planner demo` (the planner
and the vehicle-sim process over loopback UDP) at 40x, while six CPU-bound processes keep
the machine's cores busy, as on a laptop doing other work. Every vehicle flies its search
and lands, none is reported taken over, failed or lost, and the decisions are the headless
run's: the vehicles' clock slowed instead of jumping, and the planner counted their time.

The busy loops are started by the test and always stopped by it (`busy`); the only time
limit is a generous hang guard.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import re
import subprocess
import sys
from collections.abc import Iterator

from gcs_planner.offline.headless import simulate
from gcs_planner.offline.replay import read_log
from swarm_common.mission import dump_mission

BUSY = 6  # CPU-bound processes beside the run (Debian's `stress-ng --cpu 6`, in Python)
SPEEDUP = 40
SEED = 4


@contextlib.contextmanager
def busy(n: int) -> Iterator[list[subprocess.Popen]]:
    """`n` processes spinning on the CPU for as long as the block runs."""
    procs: list[subprocess.Popen] = []
    try:
        for _ in range(n):
            procs.append(subprocess.Popen([sys.executable, "-c", "while True: pass"]))
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def test_a_short_mission_under_cpu_load_flies_every_vehicle_as_headless(small_mission,
                                                                        tmp_path):
    m = dataclasses.replace(small_mission, steps=12)
    path = tmp_path / "quick.yaml"
    dump_mission(m, path)
    out = tmp_path / "demo"
    with busy(BUSY) as procs:
        p = subprocess.run([sys.executable, "-m", "gcs_planner.cli", "demo", str(path),
                            "--speedup", str(SPEEDUP), "--out", str(out), "--seed", str(SEED)],
                           capture_output=True, text=True, timeout=900)  # a hang guard
        assert all(b.poll() is None for b in procs), "the load stopped before the run did"
    text = p.stdout + p.stderr
    assert p.returncode == 0, text[-4000:]
    for bad in ("TAKEN OVER", "lost (no heartbeat", "giving up", "going on without",
                "not completed", "Traceback"):
        assert bad not in text, (bad, text[-4000:])
    live = json.loads((out / "summary.json").read_text())
    headless = simulate(m, SEED).summary
    for key in ("coverage_curve", "confirmed_cells", "decisions", "paths"):
        assert live[key] == headless[key], key
    tl = read_log(out / "mission.tlog")
    for sysid, modes in tl.modes.items():
        assert modes[-1][2] is False, f"UAV {sysid} still armed at the end"
    # the vehicles' own pace is reported, against the speed-up asked
    assert re.search(rf"s of vehicle time, [\d.]+x real time of the {SPEEDUP}x asked\)",
                     p.stdout), p.stdout[-2000:]
    assert "Traceback" not in (out / "vehicle-sim.log").read_text()
