"""Take the README's screenshot of the browser view during the paper demo.

    .venv/bin/python docs/view_screenshot.py [--step 100] [--out docs/view.png]
        [--spread out/bench.json] [--case 2]

Runs `gcs-planner demo missions/paper.yaml --scale 0.1 --speedup 40 --case 2 --view
127.0.0.1:0` (the paper's rules, Case 2; `--case 0` for the mission's own method)
(with `--spread` if given), opens the page in Debian's chromium (Playwright, headless),
shows UAV 1's target-probability map if asked (`--layer 1:tpm`), waits for the step, saves
the screenshot as a small palette PNG, and stops the demo.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=int, default=100)
    parser.add_argument("--out", default=str(ROOT / "docs" / "view.png"))
    parser.add_argument("--spread", help="bench JSON of the paper mission")
    parser.add_argument("--layer", default="", help="e.g. 1:tpm or 1:pheromone")
    parser.add_argument("--case", type=int, default=2, help="the paper's case; 0: the "
                                                            "mission's own method")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "gcs_planner.cli", "demo", "missions/paper.yaml",
               "--scale", "0.1", "--speedup", "40", "--seed", "1", "--out", tmp,
               "--view", "127.0.0.1:0"] + (["--spread", args.spread] if args.spread else []) \
            + (["--case", str(args.case)] if args.case else [])
        err = open(Path(tmp) / "demo.err", "w+")
        demo = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err, text=True)
        try:
            url = None
            while url is None and demo.poll() is None:
                time.sleep(0.2)
                err.seek(0)
                url = next((ln.split()[1] for ln in err.read().splitlines()
                            if ln.startswith("view: ")), None)
            with sync_playwright() as p:
                browser = p.chromium.launch_persistent_context(
                    str(Path(tmp) / "profile"), executable_path="/usr/bin/chromium",
                    headless=True, args=FLAGS, viewport={"width": 1280, "height": 800})
                page = browser.new_page()
                page.goto(url)
                if args.layer:
                    page.wait_for_function("window.gcsView.frames > 0")
                    page.select_option("#layer", args.layer)
                page.wait_for_function(f"window.gcsView.frame && window.gcsView.frame.step >= "
                                       f"{args.step}", timeout=600000)
                page.wait_for_timeout(300)
                shot = Path(tmp) / "shot.png"
                page.screenshot(path=str(shot))
                browser.close()
            from PIL import Image

            Image.open(shot).convert("RGB").quantize(colors=128).save(args.out, optimize=True)
            print(f"screenshot: {args.out}")
        finally:
            if demo.poll() is None:
                demo.send_signal(signal.SIGINT)
                try:
                    demo.wait(30)
                except subprocess.TimeoutExpired:
                    demo.kill()
                    demo.wait()


if __name__ == "__main__":
    main()
