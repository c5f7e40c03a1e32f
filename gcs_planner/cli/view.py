"""The browser view on the command line: --view and --spread, and the view a live run
feeds."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from swarm_common.mission import MissionError

__all__ = ["live_view", "spread", "view_args"]


def view_args(p: argparse.ArgumentParser, replay: bool = False) -> None:
    """--view [HOST:]PORT and --spread BENCH.json (`replay`: the log's view)."""
    p.add_argument("--view", metavar="[HOST:]PORT",
                   help="serve a live view of the search in the browser at http://HOST:PORT/ "
                        "(host 127.0.0.1 unless given; port 0 picks a free one)"
                        + ("; the log with play, pause, speed and a time slider, served "
                           "until Ctrl-C" if replay else ""))
    p.add_argument("--spread", metavar="BENCH.json",
                   help="with --view: draw this headless spread (from `gcs-planner bench "
                        "--json`) behind the coverage curve")


def spread(args, mission) -> dict | None:
    """The headless spread the view draws behind the run's coverage curve (--spread)."""
    if not getattr(args, "spread", None):
        return None
    from gcs_planner.view.state import spread_of_bench

    try:
        data = json.loads(Path(args.spread).read_text(encoding="utf-8"))
    except OSError as exc:
        raise MissionError(f"{args.spread}: cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise MissionError(f"{args.spread}: not JSON: {exc}") from None
    try:
        return spread_of_bench(data, mission, args.spread)
    except ValueError as exc:
        raise MissionError(str(exc)) from None


def live_view(args, mission):
    """(server, feed for run_live) for --view, or (None, None)."""
    if not getattr(args, "view", None):
        return None, None
    from gcs_planner.view.server import LiveView, ViewServer, parse_address
    from gcs_planner.view.state import LiveState

    behind = spread(args, mission)
    host, port = parse_address(args.view)
    server = ViewServer(host, port)
    url = server.start()
    print(f"view: {url}", file=sys.stderr, flush=True)
    return server, LiveView(server, LiveState(mission, truth=mission.truth, spread=behind))
