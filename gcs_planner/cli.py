"""gcs-planner: the ground station's command line. Thin: parse, build, run, exit code.

Exit codes: 0 success, 1 a check failed (e.g. replay --redecide found a divergence),
2 bad usage or bad input (mission file, log file), 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from swarm_common import SwarmError
from swarm_common.mission import Mission, MissionError, load_mission

__all__ = ["main"]

EXAMPLES = """\
examples:
  gcs-planner simulate missions/paper.yaml --case 2 --seed 1 --json out.json --plot out.png
  gcs-planner bench missions/paper.yaml --seeds 20 --json bench.json
"""


def _write_json(path: str | Path, data) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def _mission(path: str, case: int | None = None, steps: int | None = None) -> Mission:
    import dataclasses

    m = load_mission(path)
    if case is not None:
        m = dataclasses.replace(m, case=case)
    if steps is not None:
        m = dataclasses.replace(m, steps=steps)
    return m


def cmd_simulate(args) -> int:
    from gcs_planner.headless import simulate
    from gcs_planner.summary import format_summary

    mission = _mission(args.mission, args.case, args.steps)
    result = simulate(mission, args.seed, method=args.method)
    print(format_summary(result.summary))
    if args.json:
        print(f"summary: {_write_json(args.json, result.summary)}")
    if args.plot:
        from gcs_planner.plots import write_figures

        for p in write_figures(args.plot, record=result.record, summary=result.summary,
                               truth=mission.truth):
            print(f"figure: {p}")
    return 0


def cmd_bench(args) -> int:
    from gcs_planner.bench import markdown_table, print_progress, run_bench

    mission = _mission(args.mission, None, args.steps)
    if mission.truth is None:
        raise MissionError(f"{args.mission}: truth: missing (the benchmark scores against it)")
    rows = run_bench(mission, args.seeds, workers=args.workers, progress=print_progress)
    table = markdown_table(rows, mission.steps)
    print(table)
    if args.json:
        print(f"runs: {_write_json(args.json, {'mission': mission.name, 'rows': rows})}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gcs-planner", description="ACOAPF cooperative-search ground station",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="headless run against the mission's truth, no MAVLink",
                       epilog="example: gcs-planner simulate missions/paper.yaml --case 2 "
                              "--seed 1 --json out.json --plot out.png")
    p.add_argument("mission")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--case", type=int, choices=(1, 2))
    p.add_argument("--steps", type=int)
    p.add_argument("--method", choices=("acoapf", "lawnmower", "random"), default="acoapf",
                   help="acoapf (default) or a baseline")
    p.add_argument("--json", help="write the summary here")
    p.add_argument("--plot", help="write the paths figure here (and <stem>_coverage.png)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("bench", help="Monte-Carlo: Case 1, Case 2 and baselines over seeds",
                       epilog="example: gcs-planner bench missions/paper.yaml --seeds 20")
    p.add_argument("mission")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--steps", type=int)
    p.add_argument("--workers", type=int, help="processes (default: the machine's cores)")
    p.add_argument("--json", help="write every run's figures here")
    p.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    for name in ("seeds", "steps"):
        value = getattr(args, name, None)
        if value is not None and value < 1:
            parser.error(f"--{name} must be >= 1")
    try:
        return args.func(args)
    except SwarmError as exc:
        print(f"gcs-planner: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gcs-planner: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
