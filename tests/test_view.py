"""The browser view: its frames (pure) and the page in a real headless chromium.

The browser test flies `missions/small.yaml` with `gcs-planner demo --view` (vehicle-sim in
its own process on loopback UDP), watches it with Debian's chromium driven by Playwright
(`make setup` installs chromium when it is missing), and checks what a person would see:
every vehicle drawn where the planner had it (against the run's own tlog), frames at least
twice a second, a page that connects late getting the whole picture, a page going away
costing the others nothing, the coverage on the page equal to the summary's at the end;
then `gcs-planner replay --view` on the log, whose time slider moves the vehicles to where
the log has them. It saves screenshots in the test's temporary folder.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from gcs_planner.offline.replay import read_log
from gcs_planner.offline.tlog import TlogWriter
from gcs_planner.view.server import ViewError, parse_address
from gcs_planner.view.state import LiveState, ReplayState, spread_of_bench
from swarm_common.geo import LatLon
from swarm_common.grid import GridFrame
from swarm_common.mission import load_mission
from swarm_loopback import run_lockstep

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


# ---------------------------------------------------------------------------- frames, pure

class _Watch:
    """A view feed that keeps every frame (what `LiveView` would publish)."""

    def __init__(self, mission):
        self.state = LiveState(mission, truth=mission.truth)
        self.frames: list[dict] = []
        self.t0 = None

    def __call__(self, runtime, summary):
        self.t0 = runtime.now if self.t0 is None else self.t0
        self.frames.append(self.state.frame(runtime, t0=self.t0, summary=summary,
                                            maps_for=[1]))


def _xy(grid: GridFrame, lat: float, lon: float) -> tuple[float, float]:
    return grid.xy_of_latlon(LatLon(lat, lon))


def test_parse_address():
    assert parse_address("8080") == ("127.0.0.1", 8080)
    assert parse_address("0.0.0.0:0") == ("0.0.0.0", 0)
    assert parse_address("[::1]:9000") == ("::1", 9000)
    for bad in ("http", "host:99999", ":80x"):
        with pytest.raises(ViewError, match="--view"):
            parse_address(bad)


def test_spread_of_bench_names_the_file(small_mission):
    curves = [[0.1, 0.2, 0.3], [0.1, 0.4, 0.5]]
    data = {"mission": "small", "rows": [{"method": "ACOAPF Case 2", "coverage_curve": c}
                                         for c in curves]}
    acoapf = dataclasses.replace(small_mission, method="acoapf", case=2)
    spread = spread_of_bench(data, acoapf)
    assert spread["mean"] == [0.1, 0.3, 0.4] and spread["runs"] == 2
    assert spread["sd"][1] == pytest.approx(np.std([0.2, 0.4], ddof=1), abs=1e-5)
    with pytest.raises(ValueError, match="b.json: mission: 'paper'"):
        spread_of_bench({**data, "mission": "paper"}, acoapf, "b.json")
    with pytest.raises(ValueError, match="b.json: rows"):
        spread_of_bench({"mission": "small"}, acoapf, "b.json")
    assert spread_of_bench(data, dataclasses.replace(acoapf, case=1)) is None
    assert spread_of_bench(data, dataclasses.replace(acoapf, method="lawnmower")) is None
    # the default method's rows, under the label the bench writes them with
    from gcs_planner.offline.bench import METHODS

    label = next(m.label for m in METHODS if m.method == "sweep")
    ours = {"mission": "small", "rows": [{"method": label, "coverage_curve": c} for c in curves]}
    assert spread_of_bench(ours, small_mission)["runs"] == 2


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    """A short lockstep flight of the small mission, its frames and its tlog."""
    mission = dataclasses.replace(load_mission(ROOT / "missions/small.yaml"), steps=12)
    path = tmp_path_factory.mktemp("view") / "run.tlog"
    writer = TlogWriter(str(path))
    watch = _Watch(mission)
    frames_every = {"n": 0}

    def view(runtime, summary):
        frames_every["n"] += 1
        if summary is not None or frames_every["n"] % 20 == 0:  # every 2 s of sim time
            watch(runtime, summary)

    try:
        result = run_lockstep(mission, seed=3, on_traffic=writer.write, view=view)
    finally:
        writer.close()
    return mission, result, watch, path


def test_live_frames_show_what_the_planner_has(lockstep_run):
    mission, result, watch, _ = lockstep_run
    grid = GridFrame(mission.grid, mission.origin)
    final = watch.frames[-1]
    assert final["coverage"] == result.summary["coverage"]
    assert final["curve"] == [round(c, 5) for c in result.summary["coverage_curve"]]
    assert final["final"]["targets_found"] == result.summary["targets_found"]
    rt = result.runtime
    for v in final["vehicles"]:
        _, lat, lon, _ = rt.tracks[v["id"]][-1]
        x, y = _xy(grid, lat, lon)
        assert (v["x"], v["y"]) == (round(x, 2), round(y, 2))
        assert v["state"] == "done" and len(v["trail"]) > 10
    confirmed = {tuple(c) for c in result.summary["confirmed_cells"]}
    assert {(i, j) for i, j, _ in final["confirmed"]} == confirmed
    assert all(real is not None for _, _, real in final["confirmed"])  # scored at the end
    cells = mission.grid.cols * mission.grid.rows
    assert len(final["maps"]["1"]["tpm"]) == 4 * ((cells + 2) // 3)  # base64 of one byte/cell
    bits = np.unpackbits(np.frombuffer(__import__("base64").b64decode(final["searched"]),
                                       np.uint8))[:cells]
    assert bits.sum() / cells == pytest.approx(final["coverage"])
    mid = watch.frames[len(watch.frames) // 2]
    assert 0 < mid["coverage"] < final["coverage"] and mid["final"] is None
    assert all(real is None for _, _, real in mid["confirmed"])  # not scored mid-run
    assert sum(k["rx"] for k in final["links"]) > 1000 and final["links"][0]["lost"] == 0


def test_replay_frames_follow_the_log(lockstep_run):
    mission, result, _, path = lockstep_run
    tl = read_log(path)
    replay = ReplayState(tl, mission)
    end = replay.frame(replay.span)
    assert end["coverage"] == pytest.approx(result.summary["coverage"])
    assert end["rules"] == {k: v for k, v in result.summary["decisions"].items()}
    grid = GridFrame(mission.grid, mission.origin)
    t = replay.span / 2
    frame = replay.frame(t)
    assert 0 < frame["coverage"] < end["coverage"]
    for v in frame["vehicles"]:
        pts = [p for p in tl.tracks[v["id"]] if p[0] <= tl.first_t + t]
        x, y = _xy(grid, pts[-1][1], pts[-1][2])
        assert v["x"] == pytest.approx(x, abs=0.01) and v["y"] == pytest.approx(y, abs=0.01)
        assert v["state"] == "searching"
    assert replay.frame(-5)["t"] == 0 and replay.frame(1e9)["t"] == replay.span
    # the agents re-run on the logged scans hold, at the end, the live agents' maps
    live = lockstep_run[2].frames[-1]["maps"]["1"]
    assert replay.frame(replay.span, maps_for=[1])["maps"]["1"] == live
    early = replay.frame(replay.span / 4, maps_for=[1])["maps"]["1"]  # back in time again
    assert early["tpm"] != live["tpm"]
    assert replay.frame(replay.span, maps_for=[1])["maps"]["1"] == live
    assert not ReplayState(tl).frame(t, maps_for=[1])["maps_available"]  # needs the mission


# ---------------------------------------------------------------------------- the browser

def _browser(playwright, tmp: Path):
    """Debian's chromium, never Playwright's own download."""
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make setup` installs Debian's chromium")
    return playwright.chromium.launch_persistent_context(
        str(tmp), executable_path=CHROMIUM, headless=True, args=FLAGS[1:],
        viewport={"width": 1280, "height": 820})


def _start(cmd: list[str], log: Path) -> tuple[subprocess.Popen, str]:
    """Start a gcs-planner command; return it and the view's URL it prints."""
    err = open(log, "w+")
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=err, text=True)
    deadline = time.time() + 20
    while time.time() < deadline:
        err.seek(0)
        for line in err.read().splitlines():
            if line.startswith("view: "):
                return proc, line.split()[1]
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    proc.kill()
    err.seek(0)
    raise AssertionError(f"no view URL from {cmd}:\n{err.read()}")


def _drawn(page) -> dict[int, tuple[float, float, str]]:
    return {int(g.get_attribute("data-id")): (float(g.get_attribute("data-x")),
                                              float(g.get_attribute("data-y")),
                                              g.get_attribute("data-state"))
            for g in page.query_selector_all("g.uav")}


def _stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout: float = 15) -> int:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise


def test_view_in_a_real_browser(tmp_path):
    from playwright.sync_api import sync_playwright

    out = tmp_path / "demo"
    cmd = [sys.executable, "-m", "gcs_planner.cli", "demo", "missions/small.yaml", "--steps",
           "14", "--speedup", "30", "--seed", "2", "--out", str(out), "--view", "127.0.0.1:0"]
    demo, url = _start(cmd, tmp_path / "demo.err")
    replay = None
    profile = Path(tempfile.mkdtemp(prefix="view-chromium-"))
    try:
        with sync_playwright() as p:
            browser = _browser(p, profile)
            page = browser.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(url)
            page.wait_for_function("window.gcsView.frame && window.gcsView.frame.vehicles"
                                   ".filter(v => v.state === 'searching').length === 3",
                                   timeout=30000)
            # at least two frames a second
            n0 = page.evaluate("window.gcsView.frames")
            time.sleep(2.0)
            assert page.evaluate("window.gcsView.frames") - n0 >= 4
            # every vehicle drawn where the planner has it: the frame's clock against the
            # positions the planner had received by then, from its own tlog (read later)
            seen = []
            for _ in range(3):
                snap = page.evaluate("""() => { const f = window.gcsView.frame;
                    return {clock: f.clock, coverage: f.coverage, drawn:
                      [...document.querySelectorAll('g.uav')].map(g =>
                        [+g.dataset.id, +g.dataset.x, +g.dataset.y])}; }""")
                seen.append(snap)
                time.sleep(0.4)
            # one UAV's maps as a heat map
            page.select_option("#layer", "1:tpm")
            page.wait_for_function("window.gcsView.frame.maps['1'] !== undefined",
                                   timeout=5000)
            # a late page gets the whole picture in its first frame
            late = browser.new_page()
            late.goto(url)
            late.wait_for_function("window.gcsView.frames > 0", timeout=5000)
            first = late.evaluate("window.gcsView.frame")
            assert len(first["vehicles"]) == 3 and all(len(v["trail"]) > 3
                                                       for v in first["vehicles"])
            assert len(first["curve"]) >= 2 and first["coverage"] > 0
            assert len(late.query_selector_all("g.uav")) == 3
            late.close()  # going away: the run and the first page go on
            n1 = page.evaluate("window.gcsView.frames")
            page.screenshot(path=str(tmp_path / "view-live.png"))
            assert demo.wait(90) == 0, demo.stdout.read()
            page.wait_for_function("window.gcsView.frame.final !== null", timeout=5000)
            assert page.evaluate("window.gcsView.frames") > n1
            summary = json.loads((out / "summary.json").read_text())
            assert page.inner_text("#coverage") == f"{100 * summary['coverage']:.2f} %"
            assert page.evaluate("window.gcsView.frame.coverage") == summary["coverage"]
            page.wait_for_function("document.getElementById('conn').textContent"
                                   ".includes('run over')", timeout=5000)
            mission = load_mission(out / "mission.yaml")
            grid = GridFrame(mission.grid, mission.origin)
            tl = read_log(out / "mission.tlog")
            for snap in seen:
                for sysid, x, y in snap["drawn"]:
                    pts = [q for q in tl.tracks[sysid] if q[0] <= snap["clock"] + 1e-6]
                    ex, ey = _xy(grid, pts[-1][1], pts[-1][2])
                    assert abs(x - ex) < 0.011 and abs(y - ey) < 0.011, (sysid, snap)
            final_drawn = _drawn(page)
            assert {s for s, (_, _, st) in final_drawn.items() if st == "done"} == {1, 2, 3}
            page.screenshot(path=str(tmp_path / "view-end.png"))

            # the replay: the slider moves the vehicles to where the log has them
            replay, rurl = _start([sys.executable, "-m", "gcs_planner.cli", "replay",
                                   str(out / "mission.tlog"), "--mission",
                                   str(out / "mission.yaml"), "--view", "127.0.0.1:0"],
                                  tmp_path / "replay.err")
            page.goto(rurl)
            page.wait_for_function("window.gcsView.frame && "
                                   "window.gcsView.frame.kind === 'replay'", timeout=5000)
            span = page.evaluate("window.gcsView.frame.span")
            positions = []
            for share in (0.3, 0.6):
                page.fill("#slider", str(round(share * span, 1)))
                page.wait_for_function(f"Math.abs(window.gcsView.frame.t - {share * span})"
                                       " < 0.2", timeout=5000)
                page.wait_for_timeout(100)
                clock = page.evaluate("window.gcsView.frame.clock")
                drawn = _drawn(page)
                for sysid, (x, y, _) in drawn.items():
                    pts = [q for q in tl.tracks[sysid] if q[0] <= clock + 1e-6]
                    ex, ey = _xy(grid, pts[-1][1], pts[-1][2])
                    assert abs(x - ex) < 0.011 and abs(y - ey) < 0.011
                positions.append(drawn)
            moved = [s for s in positions[0] if positions[0][s][:2] != positions[1][s][:2]]
            assert len(moved) == 3, positions
            assert 0 < float(page.evaluate("window.gcsView.frame.coverage")) \
                <= summary["coverage"]
            page.select_option("#layer", "1:tpm")  # the re-run agents' maps
            page.wait_for_function("window.gcsView.frame.maps['1'] !== undefined",
                                   timeout=10000)
            page.click("#play")
            t0 = page.evaluate("window.gcsView.frame.t")
            page.wait_for_function(f"window.gcsView.frame.t > {t0} + 5", timeout=5000)
            page.evaluate("window.gcsView.ws.send('{not json'); "
                          "window.gcsView.ws.send(JSON.stringify({cmd: 'seek', value: 'x'}))")
            page.click("#play")  # pause (the garbage before it changed nothing)
            page.wait_for_function("!window.gcsView.frame.cursor.playing", timeout=5000)
            page.screenshot(path=str(tmp_path / "view-replay.png"))
            assert not errors, errors
            browser.close()
        assert _stop(replay) == 0
    except Exception as exc:  # say what the commands said: the browser's error alone is mute
        logs = "".join(f"\n--- {p.name} ---\n{p.read_text()[-3000:]}"
                       for p in sorted(tmp_path.glob("*.err")))
        raise AssertionError(f"{exc}{logs}") from exc
    finally:
        for proc in (demo, replay):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
        shutil.rmtree(profile, ignore_errors=True)
        if os.environ.get("VIEW_SHOTS"):
            for png in tmp_path.glob("*.png"):
                shutil.copy(png, os.environ["VIEW_SHOTS"])


def test_replay_view_stops_on_sigint_where_sigint_was_ignored(lockstep_run):
    """A background job of a non-interactive shell starts with SIGINT ignored (as `cmd &`
    in a script does); `replay --view` still stops on it, as run, demo and vehicle-sim do."""
    _, _, _, path = lockstep_run
    script = 'trap "" INT; exec "$0" -m gcs_planner.cli replay "$1" --view 127.0.0.1:0'
    proc = subprocess.Popen(["sh", "-c", script, sys.executable, str(path)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            cwd=ROOT)
    try:
        line = "-"
        while line and "view: http" not in line:
            line = proc.stderr.readline()
        assert "view: http" in line, proc.stderr.read()
        assert _stop(proc, timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()


def test_bad_or_busy_view_address_exits_2(lockstep_run, capsys):
    import socket

    from gcs_planner.cli import main
    from gcs_planner.view.server import ViewServer

    _, _, _, path = lockstep_run
    assert main(["replay", str(path), "--view", "localhost:http"]) == 2
    assert "--view 'localhost:http': the port must be a number" in capsys.readouterr().err
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ViewError, match=f"127.0.0.1:{port}: cannot serve there"):
            ViewServer("127.0.0.1", port).start()
