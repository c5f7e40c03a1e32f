"""gcs-planner: the ground station's command line. Thin: parse, build, run, exit code.

One module per command or group of commands, each adding its own subparsers
(`add_parsers`) and holding its `cmd_*` bodies: `simulate` (simulate, bench), `live` (run,
demo), `replay`, `sitl`, `info` (dialect, missions); `common` and `view` hold what they share.

Exit codes: 0 success (for run and demo: every vehicle completed its search), 1 a check
failed (e.g. replay --redecide found a divergence), 2 bad usage or bad input (mission file,
log file), 3 the mission ended but not every vehicle completed its search (one was lost,
taken over by another hand, or failed), 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys

from gcs_planner.cli import info, live, replay, simulate, sitl
from gcs_planner.cli.common import (
    DEFAULT_METHOD,
    EXIT_INCOMPLETE,
    add_logging_args,
    setup_logging,
    version,
)
from swarm_common import SwarmError
from swarm_common.limits import printable

__all__ = ["EXIT_INCOMPLETE", "build_parser", "main", "setup_logging"]

COMMANDS = (simulate, live, replay, sitl, info)  # in the order `--help` lists them

EXAMPLES = """\
examples:
  gcs-planner demo      # what `make demo` flies: paper --scale 0.1 --speedup 40 --seed 1
  gcs-planner simulate paper --seed 1 --export out   # target list, tracks, QGC plan in out/
  gcs-planner simulate missions/paper.yaml --case 2 --seed 1 --json out.json --plot out.png
  gcs-planner bench missions/paper.yaml --seeds 20 --json bench.json
  gcs-planner demo missions/paper.yaml --scale 0.1 --speedup 40 --out demo-out --view 8080
      # then open http://127.0.0.1:8080/ to watch
  vehicle-sim missions/small.yaml &   # vehicle k sends to udp 127.0.0.1:14550+k
  gcs-planner run missions/small.yaml --connect udpin:127.0.0.1:14550 \\
      --connect udpin:127.0.0.1:14551 --connect udpin:127.0.0.1:14552 --tlog small.tlog
"""


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser; each command module adds its own subparsers."""
    parser = argparse.ArgumentParser(
        prog="gcs-planner",
        description="Ground station for a UAV swarm's cooperative search: every UAV's agent "
                    f"decides its next cell each step. Default method: {DEFAULT_METHOD} "
                    "(ours); --case 1|2 flies the paper's ACOAPF rules, --method a baseline.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    add_logging_args(parser, top=True)
    sub = parser.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        module.add_parsers(sub)
    for p in sub.choices.values():
        add_logging_args(p, top=False)  # last, so that they close every command's --help
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse `argv`, set up logging, run the command; its exit code (2 for bad usage)."""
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
        print(f"gcs-planner: error: {printable(str(exc), 2000)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gcs-planner: interrupted", file=sys.stderr)
        return 130
