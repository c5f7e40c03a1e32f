"""`sitl`: fly the mission against ArduCopter SITL, one SITL and one search payload per UAV,
by starting `run` against them."""

from __future__ import annotations

from pathlib import Path

from gcs_planner.cli.common import METHOD_NOTE, add_command, output_args, signing_args
from swarm_common.mission import MissionError

__all__ = ["PASSED_ON", "add_parsers", "cmd_sitl"]

PASSED_ON = ("tlog", "json", "plot", "export")  # run's options that sitl hands to `run`
HELP = ("fly the mission against ArduCopter SITL: one SITL and one search payload per UAV in "
        "a private network namespace, then `run`; flies " + METHOD_NOTE)
EPILOG = ("example: sudo gcs-planner sitl missions/sitl.yaml --tlog sitl.tlog (run's options "
          "after the mission are passed on: --tlog, --json, --plot, --export)")


def add_parsers(sub) -> None:
    """Add `sitl` to the subparsers `sub`."""
    p = add_command(sub, "sitl", cmd_sitl, help=HELP, epilog=EPILOG)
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
    output_args(p, **dict.fromkeys(PASSED_ON))  # --export DIR: see `run --help`
    signing_args(p, "fly signed (MAVLink 2): the planner first gives each SITL and its "
                    "payload the key in FILE with SETUP_SIGNING, then signs everything and "
                    "drops what is not signed",
                 "implied by --signing-key (SITL starts wiped, with no key)")


def cmd_sitl(args) -> int:
    """Find the SITL binary, check the options, and fly the fleet (`run` in its namespace)."""
    from gcs_planner.live.sitl import find_arducopter, fly_fleet

    binary = find_arducopter(args.arducopter)
    if binary is None:
        raise MissionError(f"{args.arducopter or 'ArduCopter SITL'}: no such executable (give "
                           "--arducopter PATH or set $ARDUCOPTER_SITL)")
    if not args.speedup > 0:
        raise MissionError(f"--speedup: must be > 0, got {args.speedup}")
    run_args = [a for opt in PASSED_ON if getattr(args, opt)
                for a in (f"--{opt}", str(Path(getattr(args, opt)).resolve()))]
    if args.signing_key:
        from swarm_common.signing import load_key

        load_key(args.signing_key)  # a bad key file: exit 2 before anything starts
        # SITL starts wiped, with no key: the planner gives it (and the payload) the key
        run_args += ["--signing-key", str(Path(args.signing_key).resolve()), "--setup-signing"]
    return fly_fleet(args.mission, binary=binary, speedup=args.speedup, seed=args.seed,
                     drop=args.drop, run_args=run_args,
                     keep=str(Path(args.keep).resolve()) if args.keep else None)
