"""`run` and `demo`: fly the mission over MAVLink (against vehicles, or against vehicle-sim
started on loopback UDP), with the status line and the report they end with."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from gcs_planner.cli.common import (
    EXIT_INCOMPLETE,
    SUMMARY_HELP,
    add_command,
    mission_args,
    mission_of,
    output_args,
    signing_args,
    write_json,
)
from gcs_planner.cli.view import live_view, view_args
from swarm_common.mission import MissionError, check_budget

__all__ = ["add_parsers", "cmd_demo", "cmd_run", "finish_live", "status_printer"]


def add_parsers(sub) -> None:
    """Add `run` and `demo` to the subparsers `sub`."""
    p = add_command(
        sub, "run", cmd_run, help="fly the mission: one ACOAPF loop per vehicle over MAVLink",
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
        help="start vehicle-sim on loopback UDP and fly the mission against it",
        epilog="example: gcs-planner demo missions/paper.yaml --scale 0.1 --speedup 40 "
               "--out demo-out")
    p.add_argument("mission", nargs="?", default="paper",
                   help="a mission file or a shipped mission's name (default: paper; see "
                        "`gcs-planner missions`)")
    p.add_argument("--speedup", type=float, default=10.0,
                   help="the simulated vehicles' clock against the wall, at most (default "
                        "10; slower on a busy machine)")
    p.add_argument("--scale", type=float, default=1.0,
                   help="multiply every length of the mission (0.1: 100 m cells for the paper)")
    p.add_argument("--out", default="demo-out", help="folder for the log, summary and figures")
    mission_args(p, seed_help="seed of the sensor noise and the agents' tie-breaking")
    p.add_argument("--json", help="also write the summary here")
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
    except Exception:
        for link in links:
            link.close()
        raise
    print(f"listening/connecting on {', '.join(urls)}", file=sys.stderr)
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

    mission = mission_of(args)
    if mission.truth is None:
        raise MissionError(f"{args.mission}: truth: missing (the simulator needs it)")
    if args.scale != 1.0:
        mission = scaled(mission, args.scale)
        check_budget(mission, f"{args.mission} with --scale {args.scale:g}")
    from gcs_planner.live.demo import run_demo

    out = Path(args.out)
    print(f"demo: {mission.name}, {len(mission.uavs)} UAVs, {mission.steps} steps, "
          f"cells of {mission.grid.cell_size:g} m, vehicles at up to {args.speedup:g}x real time; "
          f"output in {out}/", flush=True)
    server, view = live_view(args, mission)
    try:
        result, files = run_demo(mission, out_dir=out, seed=args.seed, speedup=args.speedup,
                                 status=status_printer(), view=view)
    finally:
        if server is not None:
            server.close()
    args.json = args.json or str(out / "summary.json")
    args.plot = str(out / "paths.png")
    return finish_live(args, mission, result, files)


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
    if result.interrupted:
        return 130
    outcomes = result.runtime.outcomes()
    short = {k: o for k, o in outcomes.items() if o != "completed"}
    if short:
        print("not completed: " + ", ".join(f"UAV {k} {o}" for k, o in sorted(short.items())))
        return EXIT_INCOMPLETE
    return 0
