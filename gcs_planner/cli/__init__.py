"""gcs-planner: the ground station's command line. Thin: parse, build, run, exit code.

Exit codes: 0 success (for run and demo: every vehicle completed its search), 1 a check
failed (e.g. replay --redecide found a divergence), 2 bad usage or bad input (mission file,
log file), 3 the mission ended but not every vehicle completed its search (one was lost,
taken over by another hand, or failed), 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from swarm_common import SwarmError
from swarm_common.mission import METHODS, Mission, MissionError, check_budget, load_mission

__all__ = ["EXIT_INCOMPLETE", "main"]

EXIT_INCOMPLETE = 3  # a vehicle was lost, taken over or failed: not every search completed

EXAMPLES = """\
examples:
  gcs-planner simulate missions/paper.yaml --case 2 --seed 1 --json out.json --plot out.png
  gcs-planner bench missions/paper.yaml --seeds 20 --json bench.json
  gcs-planner demo missions/paper.yaml --scale 0.1 --speedup 40 --out demo-out --view 8080
      # then open http://127.0.0.1:8080/ to watch
  vehicle-sim missions/small.yaml &   # vehicle k sends to udp 127.0.0.1:14550+k
  gcs-planner run missions/small.yaml --connect udpin:127.0.0.1:14550 \\
      --connect udpin:127.0.0.1:14551 --connect udpin:127.0.0.1:14552 --tlog small.tlog
"""


def _write_json(path: str | Path, data) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def _mission(path: str, case: int | None = None, steps: int | None = None,
             method: str | None = None) -> Mission:
    """The mission file with the command line's overrides: `--case` means the paper's rules."""
    import dataclasses

    m = load_mission(path)
    if case is not None:
        m = dataclasses.replace(m, case=case, method="acoapf")
    if method is not None:
        m = dataclasses.replace(m, method=method)
    if steps is not None:
        m = dataclasses.replace(m, steps=steps)
        check_budget(m, f"{path} with --steps {steps}")
    return m


def cmd_simulate(args) -> int:
    from gcs_planner.offline.headless import simulate
    from gcs_planner.report.summary import format_summary

    mission = _mission(args.mission, args.case, args.steps, args.method)
    result = simulate(mission, args.seed)
    print(format_summary(result.summary))
    if args.json:
        print(f"summary: {_write_json(args.json, result.summary)}")
    if args.plot:
        from gcs_planner.report.plots import write_figures

        for p in write_figures(args.plot, record=result.record, summary=result.summary,
                               truth=mission.truth):
            print(f"figure: {p}")
    return 0


def cmd_bench(args) -> int:
    import dataclasses

    from gcs_planner.offline.bench import (
        load_missions,
        parse_sweep,
        print_progress,
        run_study,
        study_tables,
    )

    missions = load_missions(args.mission)
    if args.steps is not None:
        missions = [dataclasses.replace(m, steps=args.steps) for m in missions]
    sweep = parse_sweep(args.sweep) if args.sweep else None
    rows = run_study(missions, args.seeds, sweep=sweep, workers=args.workers,
                     scheduler=args.scheduler, progress=print_progress)
    text = study_tables(rows, missions)
    print(text)
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n", encoding="utf-8")
        print(f"tables: {out}")
    if args.plot:
        from gcs_planner.offline.bench import bench_figure

        first = rows[0]["mission"]
        mine = [r for r in rows if r["mission"] == first]
        print(f"figure: {bench_figure(args.plot, mine, f'{first}: {args.seeds} seeds')}")
    if args.json:
        names = [m.name for m in missions]
        data = {"mission": names[0] if len(names) == 1 else names, "rows": rows}
        print(f"runs: {_write_json(args.json, data)}")
    return 0


def _status_printer():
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


def _spread(args, mission) -> dict | None:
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


def _live_view(args, mission):
    """(server, feed for run_live) for --view, or (None, None)."""
    if not getattr(args, "view", None):
        return None, None
    from gcs_planner.view.server import LiveView, ViewServer, parse_address
    from gcs_planner.view.state import LiveState

    spread = _spread(args, mission)
    host, port = parse_address(args.view)
    server = ViewServer(host, port)
    url = server.start()
    print(f"view: {url}", file=sys.stderr, flush=True)
    return server, LiveView(server, LiveState(mission, truth=mission.truth, spread=spread))


def _finish_live(args, mission, result, extra_files=None) -> int:
    from gcs_planner.report.summary import format_summary

    if sys.stderr.isatty():
        sys.stderr.write("\n")
    print(format_summary(result.summary))
    print(f"flown in {result.wall_seconds:.1f} s of wall time "
          f"({result.sim_seconds:.0f} s of vehicle time)")
    rt = result.runtime
    if getattr(rt, "refused_packets", 0) or getattr(rt, "second_sources", None):
        print(f"trust: {rt.refused_packets} packets dropped for signing, "
              f"{sum(rt.second_sources.values())} from a second source of a system id")
    for name, path in (extra_files or {}).items():
        print(f"{name}: {path}")
    if getattr(args, "tlog", None):
        print(f"tlog: {args.tlog}")
    if args.json:
        print(f"summary: {_write_json(args.json, result.summary)}")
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


def cmd_sitl(args) -> int:
    from gcs_planner.live.sitl import find_arducopter, fly_fleet

    binary = find_arducopter(args.arducopter)
    if binary is None:
        raise MissionError(f"{args.arducopter or 'ArduCopter SITL'}: no such executable (give "
                           "--arducopter PATH or set $ARDUCOPTER_SITL)")
    if not args.speedup > 0:
        raise MissionError(f"--speedup: must be > 0, got {args.speedup}")
    run_args = [a for opt in ("tlog", "json", "plot") if getattr(args, opt)
                for a in (f"--{opt}", str(Path(getattr(args, opt)).resolve()))]
    if args.signing_key:
        from swarm_common.signing import load_key

        load_key(args.signing_key)  # a bad key file: exit 2 before anything starts
        # SITL starts wiped, with no key: the planner gives it (and the payload) the key
        run_args += ["--signing-key", str(Path(args.signing_key).resolve()), "--setup-signing"]
    return fly_fleet(args.mission, binary=binary, speedup=args.speedup, seed=args.seed,
                     drop=args.drop, run_args=run_args,
                     keep=str(Path(args.keep).resolve()) if args.keep else None)


def cmd_run(args) -> int:
    mission = _mission(args.mission, args.case, args.steps, args.method)  # fail before imports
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
        server, view = _live_view(args, mission)
        result = run_live(mission, links, seed=args.seed, tlog=args.tlog, truth=mission.truth,
                          speedup=args.speedup, interrupt_action=args.on_interrupt,
                          status=_status_printer(), view=view, signing_key=key,
                          setup_signing=args.setup_signing, prepare=prepare,
                          append=bool(args.resume) and args.tlog == args.resume)
    finally:
        for link in links:
            link.close()
        if server is not None:
            server.close()
    return _finish_live(args, mission, result)


def cmd_demo(args) -> int:
    from swarm_common.mission import scaled

    mission = _mission(args.mission, args.case, args.steps, args.method)
    if mission.truth is None:
        raise MissionError(f"{args.mission}: truth: missing (the simulator needs it)")
    if args.scale != 1.0:
        mission = scaled(mission, args.scale)
        check_budget(mission, f"{args.mission} with --scale {args.scale:g}")
    from gcs_planner.live.demo import run_demo

    out = Path(args.out)
    print(f"demo: {mission.name}, {len(mission.uavs)} UAVs, {mission.steps} steps, "
          f"cells of {mission.grid.cell_size:g} m, vehicles at {args.speedup:g}x real time; "
          f"output in {out}/", flush=True)
    server, view = _live_view(args, mission)
    try:
        result, files = run_demo(mission, out_dir=out, seed=args.seed, speedup=args.speedup,
                                 status=_status_printer(), view=view)
    finally:
        if server is not None:
            server.close()
    args.json = args.json or str(out / "summary.json")
    args.plot = str(out / "paths.png")
    return _finish_live(args, mission, result, files)


def cmd_replay(args) -> int:
    from gcs_planner.offline.replay import read_log, record_of, redecide, tracks_xy
    from gcs_planner.report.summary import format_summary, summarize

    mission = load_mission(args.mission) if args.mission else None
    timeline = read_log(args.log, progress=_log_progress(args.log))
    for w in timeline.warnings:
        print(f"gcs-planner: warning: {w}", file=sys.stderr)
    if mission is not None and timeline.header is not None and timeline.header.mission_hash \
            not in (None, mission.without_truth().fingerprint()):
        print(f"gcs-planner: warning: {args.mission} is not the mission this log flew "
              "(fingerprints differ)", file=sys.stderr)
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
        print(f"summary: {_write_json(args.json, summary)}")
    if args.plot:
        from gcs_planner.report.plots import write_figures

        for p in write_figures(args.plot, record=record, summary=summary, truth=truth):
            print(f"figure: {p}")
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


def cmd_missions(args) -> int:
    from swarm_common.mission import packaged_missions

    for name, path in packaged_missions().items():
        m = load_mission(path)
        g = m.grid
        print(f"{name:<8} {len(m.uavs)} UAVs, {g.cols} x {g.rows} cells of {g.cell_size:g} m, "
              f"{m.steps} steps  {path}")
    return 0


def _serve_replay(args, timeline, mission) -> None:
    """Serve the log's view until Ctrl-C (or SIGTERM)."""
    import signal
    import time

    from gcs_planner.view.server import ViewServer, parse_address
    from gcs_planner.view.state import ReplayState

    spread = _spread(args, mission) if mission is not None else None
    host, port = parse_address(args.view)
    server = ViewServer(host, port, replay=ReplayState(timeline, mission, spread=spread))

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


def cmd_dialect(args) -> int:
    from swarm_common.dialect import XML_PATH, install, write_mdef

    if args.mdef:
        folder = write_mdef(args.mdef).parent
        print(f"message definitions: {folder}/v1.0 (acoapf.xml and what it includes)")
        print(f"for another pymavlink:  export MDEF={folder.resolve()} MAVLINK20=1")
        print("                        mavlogdump.py --dialect acoapf LOG")
        return 0
    print(f"dialect XML: {XML_PATH}")
    print(f"generated for this pymavlink: {install()}")
    print("its tools need MAVLink 2: export MAVLINK20=1; another pymavlink: "
          "gcs-planner dialect --mdef DIR")
    return 0


def _mission_args(p: argparse.ArgumentParser, *, seed_help: str = "run seed") -> None:
    """The arguments every flying command shares: the mission, its seed, case and length."""
    p.add_argument("--seed", type=int, default=1, help=seed_help)
    p.add_argument("--case", type=int, choices=(1, 2),
                   help="fly the paper's ACOAPF rules, Case 1 or 2 (default: the mission's "
                        "method and case)")
    p.add_argument("--method", choices=METHODS,
                   help="search method (default: the mission's `method`)")
    p.add_argument("--steps", type=int, help="decision steps (default: the mission's)")


def _signing_args(p: argparse.ArgumentParser, key_help: str, setup_help: str) -> None:
    p.add_argument("--signing-key", metavar="FILE", help=key_help)
    p.add_argument("--setup-signing", action="store_true", help=setup_help)


def _view_args(p: argparse.ArgumentParser, replay: bool = False) -> None:
    p.add_argument("--view", metavar="[HOST:]PORT",
                   help="serve a live view of the search in the browser at http://HOST:PORT/ "
                        "(host 127.0.0.1 unless given; port 0 picks a free one)"
                        + ("; the log with play, pause, speed and a time slider, served "
                           "until Ctrl-C" if replay else ""))
    p.add_argument("--spread", metavar="BENCH.json",
                   help="with --view: draw this headless spread (from `gcs-planner bench "
                        "--json`) behind the coverage curve")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gcs-planner", description="ACOAPF cooperative-search ground station",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    _add_logging_args(parser, top=True)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="headless run against the mission's truth, no MAVLink",
                       epilog="example: gcs-planner simulate missions/paper.yaml --case 2 "
                              "--seed 1 --json out.json --plot out.png")
    p.add_argument("mission")
    _mission_args(p)
    p.add_argument("--json", help="write the summary here")
    p.add_argument("--plot", help="write the paths figure here (and <stem>_coverage.png)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("bench", help="Monte-Carlo: Case 1, Case 2 and baselines over seeds",
                       epilog="examples: gcs-planner bench missions/paper.yaml --seeds 20\n"
                              "          gcs-planner bench missions/bench --seeds 10 --out "
                              "bench.md\n"
                              "          gcs-planner bench missions/small.yaml --seeds 5 "
                              "--sweep acoapf.omega=0,0.2 --scheduler tcp://127.0.0.1:8786",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mission", help="a mission file, or a folder: every *.yaml in it")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--steps", type=int)
    p.add_argument("--workers", type=int, help="processes (default: the machine's cores)")
    p.add_argument("--json", help="write every run's figures here")
    p.add_argument("--plot", help="write the mean coverage curves here (Fig. 4 over seeds; "
                                  "the first mission)")
    p.add_argument("--out", help="write the markdown tables here (one per mission)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this Dask distributed scheduler instead of local processes "
                        "(same figures, bit for bit)")
    p.add_argument("--sweep", metavar="NAME=v1,v2,...",
                   help="run every mission once per value of a mission field (dotted, e.g. "
                        "acoapf.omega=0,0.1,0.2 or steps=100,200)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser(
        "run", help="fly the mission: one ACOAPF loop per vehicle over MAVLink",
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
    p.add_argument("--tlog", help="log every packet here (pymavlink tlog)")
    p.add_argument("--json", help="write the summary here")
    p.add_argument("--plot", help="write the paths figure here")
    _mission_args(p, seed_help="seed of the agents' tie-breaking")
    p.add_argument("--speedup", type=float, default=1.0,
                   help="the vehicles' clock runs this much faster than the wall (a sped-up "
                        "simulator); 1 for real vehicles")
    p.add_argument("--on-interrupt", choices=("RTL", "LOITER"),
                   help="safe mode on Ctrl-C (default: the mission's planner.interrupt_action)")
    _signing_args(p, "MAVLink 2 signing with the key in FILE (64 hex digits, or a passphrase "
                     "hashed with SHA-256 as MAVProxy does): every packet is signed, unsigned "
                     "or badly signed ones are dropped and counted",
                  "first give each vehicle the key with SETUP_SIGNING")
    p.add_argument("--resume", metavar="LOG",
                   help="go on from where this run's tlog stops: agents rebuilt from it, the "
                        "vehicles taken where they are, the log appended to")
    _view_args(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "demo", help="start vehicle-sim on loopback UDP and fly the mission against it",
        epilog="example: gcs-planner demo missions/paper.yaml --scale 0.1 --speedup 40 "
               "--out demo-out")
    p.add_argument("mission", nargs="?", default="paper",
                   help="a mission file or a shipped mission's name (default: paper; see "
                        "`gcs-planner missions`)")
    p.add_argument("--speedup", type=float, default=10.0,
                   help="the simulated vehicles' clock against the wall (default 10)")
    p.add_argument("--scale", type=float, default=1.0,
                   help="multiply every length of the mission (0.1: 100 m cells for the paper)")
    p.add_argument("--out", default="demo-out", help="folder for the log, summary and figures")
    _mission_args(p, seed_help="seed of the sensor noise and the agents' tie-breaking")
    p.add_argument("--json", help="also write the summary here")
    _view_args(p)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser(
        "replay", help="rebuild, score, re-decide or re-play a mission log",
        epilog="examples: gcs-planner replay demo-out/mission.tlog --mission "
               "demo-out/mission.yaml --json replay.json --redecide\n"
               "          gcs-planner replay demo-out/mission.tlog --out "
               "udpout:127.0.0.1:14550 --speed 10",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", help="a tlog (ours, MAVProxy's or any pymavlink mavlogfile)")
    p.add_argument("--mission", help="the mission file: parameters for --redecide, and its "
                                     "truth (if any) to score targets and incursions")
    p.add_argument("--json", help="write the summary here")
    p.add_argument("--plot", help="write the paths figure here (and <stem>_coverage.png)")
    p.add_argument("--redecide", action="store_true",
                   help="re-decide every logged step with fresh agents; exit 1 on divergence")
    p.add_argument("--out", metavar="URL", help="re-emit the vehicles' traffic to this link")
    p.add_argument("--speed", type=float, default=1.0, help="times the recorded pace")
    _view_args(p, replay=True)
    p.set_defaults(func=cmd_replay)
    p = sub.add_parser(
        "sitl", help="fly the mission against ArduCopter SITL: one SITL and one search "
                     "payload per UAV in a private network namespace, then `run`",
        epilog="example: sudo gcs-planner sitl missions/sitl.yaml --tlog sitl.tlog "
               "(run's options after the mission are passed on: --tlog, --json, --plot)")
    p.add_argument("mission")
    p.add_argument("--arducopter", metavar="PATH",
                   help="the SITL binary (default $ARDUCOPTER_SITL, else "
                        "../shared/sitl/arducopter beside the repository)")
    p.add_argument("--speedup", type=float, default=10.0,
                   help="SITL's clock speed-up (default 10; three SITL keep up to ~20x on 2 cores)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--drop", type=float, default=0.0, metavar="F",
                   help="the payloads lose this fraction of their scan report datagrams, "
                        "resends too (to test the planner)")
    p.add_argument("--keep", metavar="DIR",
                   help="keep SITL's and the payloads' files and logs in DIR")
    p.add_argument("--tlog")
    p.add_argument("--json")
    p.add_argument("--plot")
    _signing_args(p, "fly signed (MAVLink 2): the planner first gives each SITL and its "
                     "payload the key in FILE with SETUP_SIGNING, then signs everything and "
                     "drops what is not signed",
                  "implied by --signing-key (SITL starts wiped, with no key)")
    p.set_defaults(func=cmd_sitl)

    p = sub.add_parser(
        "dialect", help="where the acoapf MAVLink dialect is; --mdef DIR writes it for another "
                        "pymavlink (MDEF=DIR)",
        epilog="example: gcs-planner dialect --mdef ~/acoapf-mdef && export "
               "MDEF=~/acoapf-mdef MAVLINK20=1 && mavlogdump.py --dialect acoapf LOG")
    p.add_argument("--mdef", metavar="DIR",
                   help="write DIR/v1.0/acoapf.xml and the XMLs it includes")
    p.set_defaults(func=cmd_dialect)

    p = sub.add_parser("missions", help="list the missions shipped with the package (any "
                                        "command takes one by name, e.g. `demo small`)")
    p.set_defaults(func=cmd_missions)
    for p in sub.choices.values():
        _add_logging_args(p, top=False)
    return parser


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("acoapf-swarm")
    except PackageNotFoundError:  # run from a checkout that was never installed
        return "unknown (not installed)"


def _add_logging_args(p: argparse.ArgumentParser, top: bool) -> None:
    """-v / -q / --log-file, before or after the command (`gcs-planner -v demo`, `demo -v`)."""
    kw = {} if top else {"default": argparse.SUPPRESS}
    p.add_argument("-v", "--verbose", action="count", help="more log detail (debug)",
                   **({"default": 0} if top else kw))
    p.add_argument("-q", "--quiet", action="store_true",
                   help="warnings and errors only, no status line", **kw)
    p.add_argument("--log-file", metavar="FILE",
                   help="also write the log here, with times and levels, at debug detail",
                   **kw)


def setup_logging(verbose: int = 0, quiet: bool = False, log_file: str | None = None) -> None:
    """The `gcs_planner` logger: stderr at INFO (-q WARNING, -v DEBUG), plus `log_file`."""
    log = logging.getLogger("gcs_planner")
    for h in list(log.handlers):
        log.removeHandler(h)
        h.close()
    level = logging.WARNING if quiet else logging.DEBUG if verbose else logging.INFO
    err = logging.StreamHandler(sys.stderr)
    err.setLevel(level)
    err.setFormatter(logging.Formatter("%(message)s"))
    log.addHandler(err)
    log.setLevel(min(level, logging.DEBUG if log_file else level))
    if log_file:
        Path(log_file).parent.mkdir(parents=True, exist_ok=True)
        fh = logging.FileHandler(log_file, encoding="utf-8")
        fh.setLevel(logging.DEBUG)
        fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        log.addHandler(fh)
    log.propagate = False


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        setup_logging(args.verbose or 0, args.quiet, args.log_file)
    except OSError as exc:
        print(f"gcs-planner: error: --log-file {args.log_file}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    for name in ("seeds", "steps"):
        value = getattr(args, name, None)
        if value is not None and value < 1:
            parser.error(f"--{name} must be >= 1")
    for name in ("speedup", "scale", "speed"):
        value = getattr(args, name, None)
        if value is not None and not value > 0:
            parser.error(f"--{name} must be > 0")
    try:
        return args.func(args)
    except SwarmError as exc:
        print(f"gcs-planner: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gcs-planner: interrupted", file=sys.stderr)
        return 130

