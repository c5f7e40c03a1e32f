"""`simulate` and `bench`: headless runs against the mission's truth, one or many seeds."""

from __future__ import annotations

import argparse
from pathlib import Path

from gcs_planner.cli.common import (
    DEFAULT_METHOD,
    EXPORT_HELP,
    FIGURE_HELP,
    METHOD_NOTE,
    SUMMARY_HELP,
    add_command,
    export_run,
    mission_args,
    mission_of,
    output_args,
    write_json,
)

__all__ = ["add_parsers", "cmd_bench", "cmd_simulate"]


def add_parsers(sub) -> None:
    """Add `simulate` and `bench` to the subparsers `sub`."""
    p = add_command(sub, "simulate", cmd_simulate,
                    help="headless run against the mission's truth, no MAVLink; flies "
                         + METHOD_NOTE,
                    epilog="example: gcs-planner simulate missions/paper.yaml --case 2 "
                           "--seed 1 --json out.json --plot out.png")
    p.add_argument("mission")
    mission_args(p)
    output_args(p, json=SUMMARY_HELP, plot=FIGURE_HELP)
    p.add_argument("--export", metavar="DIR", help=EXPORT_HELP + " (tracks: the cell centres)")

    p = add_command(sub, "bench", cmd_bench,
                    help=f"Monte-Carlo over seeds: every method on the same worlds "
                         f"({DEFAULT_METHOD}, the default; the paper's ACOAPF Case 1 and 2; "
                         "the lawnmowers; a random walk)",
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


def cmd_simulate(args) -> int:
    """One headless run: print the summary, write the JSON and figures asked for."""
    from gcs_planner.offline.headless import simulate
    from gcs_planner.report.summary import format_summary

    mission = mission_of(args)
    result = simulate(mission, args.seed)
    print(format_summary(result.summary))
    if args.json:
        print(f"summary: {write_json(args.json, result.summary)}")
    if args.plot:
        from gcs_planner.report.plots import write_figures

        for p in write_figures(args.plot, record=result.record, summary=result.summary,
                               truth=mission.truth):
            print(f"figure: {p}")
    if args.export:
        export_run(args.export, result.record, result.summary, mission)
    return 0


def cmd_bench(args) -> int:
    """Every method over the seeds (and the sweep): print the tables, write what is asked."""
    import dataclasses

    from gcs_planner.offline.bench import (
        METHODS,
        load_missions,
        parse_sweep,
        print_progress,
        run_study,
        study_tables,
    )
    from swarm_common.mission import check_budget

    missions = load_missions(args.mission)
    if args.steps is not None:
        missions = [dataclasses.replace(m, steps=args.steps) for m in missions]
    for m in missions:  # every method of the bench flies each one
        check_budget(m, f"{m.name}" + (f" with --steps {args.steps}" if args.steps else ""),
                     methods=tuple(dict.fromkeys(meth.method for meth in METHODS)))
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
        title = f"{first}: every method's mean coverage over {args.seeds} seeds"
        print(f"figure: {bench_figure(args.plot, mine, title)}")
    if args.json:
        names = [m.name for m in missions]
        data = {"mission": names[0] if len(names) == 1 else names, "rows": rows}
        print(f"runs: {write_json(args.json, data)}")
    return 0
