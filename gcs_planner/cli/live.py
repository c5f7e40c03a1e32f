"""`run` and `demo`: fly the mission over MAVLink (against vehicles, or against vehicle-sim
started on loopback UDP), with the status line and the report they end with."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from gcs_planner.cli.common import (
    EXIT_INCOMPLETE,
    EXPORT_HELP,
    METHOD_NOTE,
    SUMMARY_HELP,
    add_command,
    export_run,
    mission_args,
    mission_of,
    output_args,
    signing_args,
    write_json,
)
from gcs_planner.cli.view import live_view, view_args
from swarm_common.limits import printable
from swarm_common.mission import MissionError, check_budget

__all__ = ["MAKE_DEMO", "add_parsers", "cmd_demo", "cmd_run", "finish_live", "say_duration",
           "status_printer"]


def add_parsers(sub) -> None:
    """Add `run` and `demo` to the subparsers `sub`."""
    p = add_command(
        sub, "run", cmd_run,
        help="fly the mission over MAVLink, one agent per vehicle deciding every step; flies "
             + METHOD_NOTE,
        epilog="example: gcs-planner run missions/small.yaml --connect udpin:127.0.0.1:14550 "
               "--connect udpin:127.0.0.1:14551 --connect udpin:127.0.0.1:14552 "
               "--tlog small.tlog --json small.json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mission")
    p.add_argument("--connect", action="append", metavar="URL",
                   help="pymavlink connection string (udpin:, udpout:, tcp:, serial device); "
                        "repeat for more links; a link may carry several vehicles. Default: "
                        "udpin:127.0.0.1:P+k for the k-th UAV, which is where vehicle-sim "
                        "sends by default")
    p.add_argument("--port-base", type=int, default=14550, metavar="P",
                   help="first port of the default links (default 14550)")
    output_args(p, tlog="log every packet here (pymavlink tlog)", json=SUMMARY_HELP,
                plot="write the paths figure here")
    p.add_argument("--export", metavar="DIR", help=EXPORT_HELP)
    mission_args(p, seed_help="seed of the agents' tie-breaking")
    p.add_argument("--speedup", type=float, default=1.0,
                   help="the vehicles' clock runs up to this much faster than the wall (a "
                        "sped-up simulator; its time-outs count the vehicles' own time); 1 for "
                        "real vehicles")
    p.add_argument("--on-interrupt", choices=("RTL", "LOITER"),
                   help="safe mode on Ctrl-C (default: the mission's planner.interrupt_action)")
    signing_args(p, "MAVLink 2 signing with the key in FILE (64 hex digits, or a passphrase "
                    "hashed with SHA-256 as MAVProxy does): every packet is signed, unsigned "
                    "or badly signed ones are dropped and counted",
                 "first give each vehicle the key with SETUP_SIGNING")
    p.add_argument("--resume", metavar="LOG",
                   help="go on from where this run's tlog stops: agents rebuilt from it, the "
                        "vehicles taken where they are, the log appended to")
    view_args(p)

    p = add_command(
        sub, "demo", cmd_demo,
        help="start vehicle-sim on loopback UDP and fly the mission against it; flies "
             + METHOD_NOTE,
        epilog="example: gcs-planner demo missions/paper.yaml --scale 0.1 --speedup 40 "
               "--out demo-out")
    p.add_argument("mission", nargs="?",
                   help="a mission file or a shipped mission's name (see `gcs-planner "
                        "missions`); without one, what `make demo` flies: paper --scale 0.1 "
                        "--speedup 40 --seed 1")
    p.add_argument("--speedup", type=float,
                   help="the simulated vehicles' clock against the wall, at most (default 10, "
                        "40 without a mission; slower on a busy machine)")
    p.add_argument("--scale", type=float,
                   help="multiply every length of the mission (0.1: 100 m cells for the "
                        "paper; default 1, 0.1 without a mission)")
    p.add_argument("--out", default="demo-out", help="folder for the log, summary and figures")
    mission_args(p, seed_help="seed of the sensor noise and the agents' tie-breaking")
    p.add_argument("--json", help="also write the summary here")
    p.add_argument("--export", metavar="DIR",
                   help=EXPORT_HELP.replace("DIR", "DIR instead of the --out folder"))
    view_args(p)


def cmd_run(args) -> int:
    """Fly the mission over the links given (or the default ones) until every search ends."""
    mission = mission_of(args)  # fail before imports
    key = None
    if args.signing_key:
        from swarm_common.signing import load_key

        key = load_key(args.signing_key)
    elif args.setup_signing:
        raise MissionError("--setup-signing needs --signing-key FILE (the key to give)")
    prepare = None
    if args.resume:
        from gcs_planner.live.resume import check_log, resume
        from gcs_planner.offline.replay import read_log

        timeline = read_log(args.resume)
        seed = check_log(timeline, mission)
        if seed != args.seed:
            print(f"gcs-planner: resuming with the log's seed {seed}", file=sys.stderr)
        args.seed = seed
        args.tlog = args.tlog or args.resume

        def prepare(runtime):
            resume(runtime, timeline)
    from gcs_planner.live.run import run_live
    from gcs_planner.live.transport import open_link

    urls = args.connect or [f"udpin:127.0.0.1:{args.port_base + k}"
                            for k in range(len(mission.uavs))]
    links = []
    try:
        for url in urls:
            links.append(open_link(url))
            if url.startswith("udpin:") and url.endswith(":0") and links[-1].local_port:
                links[-1].name = f"{url[:-2]}:{links[-1].local_port}"  # the port it got
    except Exception:
        for link in links:
            link.close()
        raise
    print(f"listening/connecting on {', '.join(link.name for link in links)}", file=sys.stderr)
    if not args.resume:
        say_duration(mission, args.speedup)
    server = None
    try:
        server, view = live_view(args, mission)
        result = run_live(mission, links, seed=args.seed, tlog=args.tlog, truth=mission.truth,
                          speedup=args.speedup, interrupt_action=args.on_interrupt,
                          status=status_printer(), view=view, signing_key=key,
                          setup_signing=args.setup_signing, prepare=prepare,
                          append=bool(args.resume) and args.tlog == args.resume)
    finally:
        for link in links:
            link.close()
        if server is not None:
            server.close()
    return finish_live(args, mission, result)


def cmd_demo(args) -> int:
    """Start vehicle-sim on loopback UDP, fly the mission against it, write to --out."""
    from swarm_common.mission import scaled

    bare = args.mission is None
    for name, value in ({**MAKE_DEMO} if bare else {"scale": 1.0, "speedup": 10.0}).items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    if bare:
        print("demo: no mission given: flying what `make demo` flies (paper --scale 0.1 "
              "--speedup 40 --seed 1; `gcs-planner missions` lists the others)", flush=True)
    mission = mission_of(args)
    if mission.truth is None:
        raise MissionError(f"{args.mission}: truth: missing (the simulator needs it)")
    if args.scale != 1.0:
        mission = scaled(mission, args.scale)
        check_budget(mission, f"{args.mission} with --scale {args.scale:g}")
    from gcs_planner.live.demo import run_demo

    out = Path(args.out)
    print(f"demo: {printable(mission.name)}, {len(mission.uavs)} UAVs, {mission.steps} steps, "
          f"cells of {mission.grid.cell_size:g} m, vehicles at up to {args.speedup:g}x real time; "
          f"output in {out}/", flush=True)
    say_duration(mission, args.speedup, suggest_scale=args.scale == 1.0)
    server, view = live_view(args, mission)
    try:
        result, files = run_demo(mission, out_dir=out, seed=args.seed, speedup=args.speedup,
                                 status=status_printer(), view=view)
    finally:
        if server is not None:
            server.close()
    args.json = args.json or str(out / "summary.json")
    args.plot = str(out / "paths.png")
    args.export = args.export or str(out)
    return finish_live(args, mission, result, files)


LONG_S = 180.0  # a flight longer than this (wall time) is announced with its length
MAKE_DEMO = {"mission": "paper", "scale": 0.1, "speedup": 40.0}  # as the Makefile flies it


def _span(seconds: float) -> str:
    return f"{seconds / 60:.0f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"


def say_duration(mission, speedup: float, suggest_scale: bool = False) -> None:
    """Before a long flight (over LONG_S of wall time), say about how long it will take
    (`gcs_planner.live.duration`), and how long at --scale 0.1 when that is an option."""
    from gcs_planner.live.duration import flight_seconds
    from swarm_common.mission import scaled

    vehicle = flight_seconds(mission)
    wall = vehicle / speedup
    if wall <= LONG_S:
        return
    line = (f"this flight takes about {_span(wall)} of wall time ({_span(vehicle)} of the "
            f"vehicles' time at {speedup:g}x)")
    if suggest_scale and mission.grid.cell_size >= 200.0:
        short = flight_seconds(scaled(mission, 0.1)) / speedup
        line += (f"; --scale 0.1 flies the same search in cell units in about "
                 f"{_span(max(short, 60.0))}")
    print(line, flush=True)


def status_printer():
    """The live status line on stderr: redrawn on a terminal, every 10 s into a file; None
    under -q."""
    if logging.getLogger("gcs_planner").getEffectiveLevel() > logging.INFO:
        return None  # -q: no status line either
    tty = sys.stderr.isatty()
    state = {"last": 0.0}

    def show(line: str) -> None:
        import time

        if tty:
            sys.stderr.write("\r\033[K" + line[: 200])
            sys.stderr.flush()
        elif time.time() - state["last"] >= 10.0:
            state["last"] = time.time()
            print(line, file=sys.stderr, flush=True)

    return show


def finish_live(args, mission, result, extra_files=None) -> int:
    """Print and write a live run's report; the exit code from how it ended (0, 3, 130)."""
    from gcs_planner.report.summary import format_summary

    if sys.stderr.isatty():
        sys.stderr.write("\n")
    print(format_summary(result.summary))
    pace = getattr(result, "achieved_speedup", None)
    asked = getattr(args, "speedup", None)
    pace = "" if pace is None else f", {pace:.1f}x real time" + (
        f" of the {asked:g}x asked" if asked else "")
    print(f"flown in {result.wall_seconds:.1f} s of wall time "
          f"({result.sim_seconds:.0f} s of vehicle time{pace})")
    rt = result.runtime
    if getattr(rt, "refused_packets", 0) or getattr(rt, "second_sources", None):
        print(f"trust: {rt.refused_packets} packets dropped for signing, "
              f"{sum(rt.second_sources.values())} from a second source of a system id")
    for name, path in (extra_files or {}).items():
        print(f"{name}: {path}")
    if getattr(args, "tlog", None):
        print(f"tlog: {args.tlog}")
    if args.json:
        print(f"summary: {write_json(args.json, result.summary)}")
    if getattr(args, "plot", None):
        from gcs_planner.report.plots import write_figures

        for p in write_figures(args.plot, record=result.runtime.record, summary=result.summary,
                               truth=mission.truth):
            print(f"figure: {p}")
    if getattr(args, "export", None):
        export_run(args.export, result.runtime.record, result.summary, mission,
                   result.runtime.tracks)
    if result.interrupted:
        return 130
    outcomes = result.runtime.outcomes()
    short = {k: o for k, o in outcomes.items() if o != "completed"}
    if short:
        print("not completed: " + ", ".join(f"UAV {k} {o}" for k, o in sorted(short.items())))
        return EXIT_INCOMPLETE
    return 0
