"""`replay`: rebuild, score, re-decide, re-play or view a mission log."""

from __future__ import annotations

import argparse
import sys

from gcs_planner.cli.common import (
    DEFAULT_METHOD,
    EXPORT_HELP,
    FIGURE_HELP,
    SUMMARY_HELP,
    add_command,
    export_run,
    output_args,
    write_json,
)
from gcs_planner.cli.view import spread, view_args
from swarm_common.mission import MissionError, load_mission

__all__ = ["add_parsers", "cmd_replay"]


def add_parsers(sub) -> None:
    """Add `replay` to the subparsers `sub`."""
    p = add_command(
        sub, "replay", cmd_replay,
        help="rebuild, score, re-decide or re-play a mission log; --redecide uses the "
             "method the log says it flew (its SEARCH_MISSION record: "
             f"{DEFAULT_METHOD} for a mission that names none)",
        epilog="examples: gcs-planner replay demo-out/mission.tlog --mission "
               "demo-out/mission.yaml --json replay.json --redecide\n"
               "          gcs-planner replay demo-out/mission.tlog --out "
               "udpout:127.0.0.1:14550 --speed 10",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", help="a tlog (ours, MAVProxy's or any pymavlink mavlogfile)")
    p.add_argument("--mission", help="the mission file: parameters for --redecide, and its "
                                     "truth (if any) to score targets and incursions; one "
                                     "the log did not fly (another fingerprint) exits 2")
    p.add_argument("--force", action="store_true",
                   help="score against --mission even when the log flew another mission "
                        "(a warning instead of exit 2)")
    output_args(p, json=SUMMARY_HELP, plot=FIGURE_HELP)
    p.add_argument("--export", metavar="DIR",
                   help=EXPORT_HELP + "; needs --mission (its P_D, P_F and homes)")
    p.add_argument("--redecide", action="store_true",
                   help="re-decide every logged step with fresh agents; exit 1 on divergence")
    p.add_argument("--out", metavar="URL", help="re-emit the vehicles' traffic to this link")
    p.add_argument("--speed", type=float, default=1.0, help="times the recorded pace")
    view_args(p, replay=True)


def cmd_replay(args) -> int:
    """Read the log, print its summary and mode changes, then what the options ask for; exit
    1 if --redecide finds a divergence."""
    from gcs_planner.offline.redecide import redecide
    from gcs_planner.offline.replay import read_log, record_of, tracks_xy
    from gcs_planner.report.summary import format_summary, summarize

    mission = load_mission(args.mission) if args.mission else None
    if args.export and mission is None:
        raise MissionError("--export needs --mission (its P_D and P_F fuse the logged scans, "
                           "its homes are the rally points)")
    timeline = read_log(args.log, progress=_log_progress(args.log))
    for w in timeline.warnings:
        print(f"gcs-planner: warning: {w}", file=sys.stderr)
    if mission is not None and timeline.header is not None and timeline.header.mission_hash \
            not in (None, mission.without_truth().fingerprint()):
        what = (f"{args.mission} is not the mission this log flew (its fingerprint is "
                f"{mission.without_truth().fingerprint():08x}, the log's "
                f"{timeline.header.mission_hash:08x})")
        if not args.force:
            raise MissionError(f"{what}; --force scores against it anyway")
        print(f"gcs-planner: warning: {what}; scored against it (--force)", file=sys.stderr)
    record = record_of(timeline, mission)
    truth = mission.truth if mission is not None else None
    summary = summarize(record, truth, tracks=tracks_xy(timeline, mission),
                        events=mission.events if mission is not None else ())
    print(format_summary(summary))
    span = (timeline.last_t or 0) - (timeline.first_t or 0)
    print(f"log: {timeline.messages} packets over {span:.1f} s of log time, "
          f"{len(timeline.vehicles)} vehicles" + (", no decision journal (tracks and "
                                                  "coverage from the scans)"
                                                  if not timeline.journal else ""))
    for sysid in sorted(timeline.modes):
        changes = ", ".join(f"{t - timeline.first_t:.0f} s {m}{' armed' if a else ''}"
                            for t, m, a in timeline.modes[sysid][:12])
        print(f"  UAV {sysid}: {changes}")
    if args.json:
        print(f"summary: {write_json(args.json, summary)}")
    if args.plot:
        from gcs_planner.report.plots import write_figures

        for p in write_figures(args.plot, record=record, summary=summary, truth=truth):
            print(f"figure: {p}")
    if args.export:
        export_run(args.export, record, summary, mission, timeline.tracks)
    code = 0
    if args.redecide:
        if mission is None:
            raise MissionError("--redecide needs --mission (the agents' parameters)")
        result = redecide(timeline, mission)
        if result.divergence is None:
            print(f"redecide: all {result.decisions} decisions agree with the log")
        else:
            print(f"redecide: {result.divergence} (after {result.decisions - 1} agreeing)")
            code = 1
    if args.out:
        from gcs_planner.live.playback import play

        play(args.log, args.out, args.speed)
    if args.view:
        _serve_replay(args, timeline, mission)
    return code


def _serve_replay(args, timeline, mission) -> None:
    """Serve the log's view until Ctrl-C (or SIGTERM)."""
    import signal
    import time

    from gcs_planner.view.server import ViewServer, parse_address
    from gcs_planner.view.state import ReplayState

    behind = spread(args, mission) if mission is not None else None
    host, port = parse_address(args.view)
    server = ViewServer(host, port, replay=ReplayState(timeline, mission, spread=behind))

    def stop(signum, frame):
        raise KeyboardInterrupt

    # both, explicitly, as run and vehicle-sim do (a background job of a script starts with
    # SIGINT ignored, and Python then leaves it so), and before the address is printed, so
    # that whoever waits for it can stop the view at once
    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        url = server.start()
        print(f"view: {url} (Ctrl-C to stop)", file=sys.stderr, flush=True)
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        server.close(timeout=1.0)


def _log_progress(path: str):
    """A progress bar on stderr for logs over 32 MiB (None for smaller ones)."""
    import os

    try:
        if os.path.getsize(path) < 32 * 1024 * 1024:
            return None
    except OSError:
        return None

    def show(done: int, size: int) -> None:
        bar = int(30 * done / max(size, 1))
        end = "\n" if done >= size else ""
        sys.stderr.write(f"\rreading {path}: [{'#' * bar}{'.' * (30 - bar)}] "
                         f"{100 * done / max(size, 1):5.1f} % of {size / 2**20:.0f} MiB{end}")
        sys.stderr.flush()

    return show
