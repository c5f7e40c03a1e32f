"""The decision loop's latency with and without the browser view attached, 100 vehicles.

    .venv/bin/python benchmarks/bench_view.py [--steps 10] [--pages 1]

The planner's runtime and 100 simulated vehicles (the mission of bench_gcs_fleet.py: a
200 x 200 grid of 50 m cells) in lockstep over the whole MAVLink protocol
(`swarm_loopback.lockstep`, 0.2 s ticks), so that the wall clock and the other processes on
the machine cannot change which decisions are made, three times: without a view; with the
view served but no page open; with the view and PAGES real pages watching (Debian's
chromium, headless, driven by Playwright in a process of its own, the first page showing
UAV 1's target-probability map). Printed per run: the decision latency (one round's batch:
100 scans taken in and shared, 100 decisions, their targets queued; mean, 99th percentile
and maximum), the runtime's work per tick (receiving and ticking), the time the view's feed
took in the loop's thread per call (4 a second: taking the state in, and building a frame
when a page watches) and as a share of the wall time, the frames sent, and
the coverage (the same in every run: the view changes nothing the planner decides).

The timings come from wrapping `Runtime.receive`, `Runtime.tick` and `Search._batch` with a
counter here, in the benchmark only.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_gcs_fleet import fleet_mission  # noqa: E402

from gcs_planner.live.runtime import Runtime  # noqa: E402
from gcs_planner.live.search import Search  # noqa: E402
from gcs_planner.view.server import LiveView, ViewServer  # noqa: E402
from gcs_planner.view.state import LiveState  # noqa: E402
from swarm_loopback import run_lockstep  # noqa: E402

FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


class Timer:
    """Durations of every call of one method, collected while `on`."""

    def __init__(self, cls, name: str, size=None):
        self.samples: list[float] = []
        self.sizes: list[int] = []
        self.cls, self.name = cls, name
        self.real = getattr(cls, name)
        real, samples, sizes = self.real, self.samples, self.sizes

        def timed(*args, **kwargs):
            t = time.perf_counter()
            try:
                return real(*args, **kwargs)
            finally:
                samples.append(time.perf_counter() - t)
                sizes.append(size(args) if size else 1)

        setattr(cls, name, timed)

    def restore(self) -> None:
        setattr(self.cls, self.name, self.real)


def pages_main(url: str, count: int) -> None:
    """Hold `count` pages open on `url` until SIGTERM (the first showing UAV 1's map)."""
    from playwright.sync_api import sync_playwright

    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        browser = p.chromium.launch_persistent_context(
            profile, executable_path="/usr/bin/chromium", headless=True, args=FLAGS,
            viewport={"width": 1280, "height": 820})
        pages = []
        for k in range(count):
            page = browser.new_page()
            page.goto(url)
            if k == 0:
                page.select_option("#layer", "1:tpm")
            pages.append(page)
        while not stop["now"]:
            pages[0].wait_for_timeout(200)
        frames = [pg.evaluate("window.gcsView.frames") for pg in pages]
        print(f"pages drew {frames} frames", file=sys.stderr)
        browser.close()


def one(mode: str, steps: int, pages: int) -> dict:
    mission = dataclasses.replace(fleet_mission(), steps=steps)
    server = feed = browser = None
    if mode != "no view":
        server = ViewServer("127.0.0.1", 0)
        url = server.start()
        feed = LiveView(server, LiveState(mission))
        if mode == "page":
            browser = subprocess.Popen([sys.executable, __file__, "--page-process", url,
                                        "--pages", str(pages)])
            while server.pages < pages:  # measure with the page(s) already watching
                time.sleep(0.1)
    timers = [Timer(Runtime, "receive"), Timer(Runtime, "tick"),
              Timer(Search, "_batch", size=lambda a: len(a[1]))]
    wall0 = time.perf_counter()
    try:
        result = run_lockstep(mission, seed=1, dt=0.2, view=feed)
    finally:
        wall = time.perf_counter() - wall0
        for t in timers:
            t.restore()
        if browser is not None:
            browser.send_signal(signal.SIGTERM)
            browser.wait(timeout=60)
        if server is not None:
            server.close()
    receive, tick, batch = (np.array(t.samples) for t in timers)
    rounds = batch[np.array(timers[2].sizes) >= 50]  # whole rounds, not a late UAV alone
    turns = len(tick)
    return {
        "mode": mode, "rounds": len(result.runtime.search.round_times), "wall_s": wall,
        "batch_ms": 1e3 * rounds.mean(), "batch_p99_ms": 1e3 * np.percentile(rounds, 99),
        "batch_max_ms": 1e3 * rounds.max(),
        "turn_ms": 1e3 * (tick.sum() + receive.sum()) / turns,
        "tick_p99_ms": 1e3 * np.percentile(tick, 99),
        "view_ms": 1e3 * feed.seconds / max(feed.calls, 1) if feed else float("nan"),
        "view_share": (feed.seconds / wall) if feed else 0.0,
        "frames": server.frames_sent if server else 0,
        "coverage": result.summary["coverage"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--pages", type=int, default=1)
    parser.add_argument("--page-process", metavar="URL", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.page_process:
        pages_main(args.page_process, args.pages)
        return
    rows = []
    for mode in ("no view", "view, no page", "page"):
        print(f"{mode}: 100 UAVs in lockstep, {args.steps} steps ...", file=sys.stderr,
              flush=True)
        rows.append(one(mode, args.steps, args.pages))
    print("| view | rounds | wall s | decision round ms (mean / p99 / max) | runtime work per "
          "tick ms | tick p99 ms | view feed ms per call (4 Hz) | view share of wall | frames sent "
          "| coverage |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        label = f"{args.pages} page(s)" if r["mode"] == "page" else r["mode"]
        print(f"| {label} | {r['rounds']} | {r['wall_s']:.1f} | {r['batch_ms']:.1f} / "
              f"{r['batch_p99_ms']:.1f} / {r['batch_max_ms']:.1f} | {r['turn_ms']:.2f} | "
              f"{r['tick_p99_ms']:.2f} | {r['view_ms']:.2f} | {100 * r['view_share']:.1f} % | "
              f"{r['frames']} | {100 * r['coverage']:.2f} % |")


if __name__ == "__main__":
    main()
