"""`vehicle-sim`: start every UAV of a mission as a simulated ArduCopter on UDP.

Thin: parse the arguments, load the mission, build the fleet and its links, run until
SIGINT or SIGTERM, close everything, exit 0. A bad mission or bad usage exits 2.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence

from swarm_common import SwarmError
from swarm_common.limits import printable
from swarm_common.mission import MissionError, load_mission
from vehicle_sim import SimError

__all__ = ["build_parser", "main", "stop_on_signals"]

EXAMPLES = """\
examples:
  vehicle-sim missions/paper.yaml --speedup 10
      vehicle k (in system-id order) sends to udpout:127.0.0.1:14550+k; the ground station
      listens there: gcs-planner run missions/paper.yaml, or one MAVProxy per vehicle:
      mavproxy.py --master=udp:127.0.0.1:14550
  vehicle-sim missions/paper.yaml --out udpout:127.0.0.1:14550
      every vehicle on one shared link (a mesh radio), told apart by system id
  vehicle-sim missions/paper.yaml --out udpin:127.0.0.1:14560 --out udpin:127.0.0.1:14561
      one listening link per vehicle (give --out once per UAV)
  vehicle-sim missions/sitl.yaml --tcp
      like SITL: vehicle k listens for TCP clients on 127.0.0.1:5760+10k;
      gcs-planner run missions/sitl.yaml --connect tcp:127.0.0.1:5760 --connect ...
  vehicle-sim payload missions/sitl.yaml --sysid 1 --autopilot tcp:127.0.0.1:5760 \\
      --gcs udpout:127.0.0.1:14550
      the search payload alone, between a real autopilot (or SITL) and the ground station
"""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="vehicle-sim",
        description="Simulated ArduCopter-like UAVs with the mission's search sensor, "
                    "speaking MAVLink over UDP. Runs until interrupted (Ctrl-C / SIGTERM).",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mission", help="mission file (YAML) with a truth section")
    p.add_argument("--seed", type=int, default=1,
                   help="seed of the sensor noise (same seed, same detections; default 1)")
    p.add_argument("--speedup", type=float, default=1.0,
                   help="simulated seconds per wall-clock second (default 1)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="start with MAVLink 2 signing on, with the key in FILE (as a vehicle "
                        "provisioned before); otherwise SETUP_SIGNING turns it on")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--port-base", type=int, default=14550, metavar="P",
                       help="vehicle k sends to udpout:127.0.0.1:P+k (default 14550)")
    where.add_argument("--tcp", action="store_true",
                       help="SITL's layout: vehicle k listens for TCP clients on "
                            "127.0.0.1:5760+10k (tcp:127.0.0.1:5760 for the first)")
    where.add_argument("--out", action="append", metavar="URL",
                       help="udpout:HOST:PORT or udpin:HOST:PORT; once for one shared link, "
                            "or once per vehicle")
    return p


@contextlib.contextmanager
def stop_on_signals() -> Iterator[Callable[[], bool]]:
    """While the block runs, SIGINT and SIGTERM only raise a flag; yields the test of it.

    A command that runs until interrupted polls the test between steps and winds down
    cleanly (closes its links, prints its counts, exits 0); the previous handlers come back
    when the block ends. `vehicle-sim` and `vehicle-sim payload` both run this way.
    """
    stop = {"signal": None}

    def on_signal(signum: int, frame: object) -> None:
        stop["signal"] = signum

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield lambda: stop["signal"] is not None
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["payload"]:  # `vehicle-sim payload ...`: the search payload on its own
        from vehicle_sim.payload_link import main as payload_main

        return payload_main(argv[1:])
    args = build_parser().parse_args(argv)
    if not args.speedup > 0:
        print(f"vehicle-sim: --speedup must be > 0, got {args.speedup}", file=sys.stderr)
        return 2
    try:
        mission = load_mission(args.mission)
        # imported here: building the dialect is not needed for --help or a bad mission
        from vehicle_sim.fleet import Fleet
        from vehicle_sim.server import Runner, links_for

        key = None
        if args.signing_key:
            from swarm_common.signing import load_key

            key = load_key(args.signing_key)
        # signing timestamps are MAVLink's time now (10 us since 2015), so the wall clock:
        # sim time here starts at 0 (1970) and runs at --speedup
        fleet = Fleet(mission, seed=args.seed, signing_key=key, signing_clock=time.time)
        from vehicle_sim.server import sitl_tcp_urls

        outs = sitl_tcp_urls(len(fleet.vehicles)) if args.tcp else args.out
        links = links_for(fleet, outs, args.port_base)
    except (MissionError, SimError, SwarmError) as exc:
        print(f"vehicle-sim: {printable(str(exc), 2000)}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"vehicle-sim: cannot open a link: {exc}", file=sys.stderr)
        return 1

    with stop_on_signals() as stopped:
        runner = Runner(fleet, links, speedup=args.speedup)
        wall0 = time.monotonic()
        try:
            for link in links:
                host, port = link.local_address
                verb = "sends to" if link.endpoint.kind == "udpout" else "listens on"
                shared = ", shared by all vehicles" if link.shared else ""
                for v in link.vehicles:
                    print(f"vehicle-sim: sysid {v.sysid} {verb} {link.endpoint} "
                          f"(local {host}:{port}{shared})", flush=True)
            print(f"vehicle-sim: mission {printable(mission.name)!r}, seed {args.seed}, "
                  f"{args.speedup:g}x real time; Ctrl-C to stop", flush=True)
            runner.run(stopped, report=lambda line: print(f"vehicle-sim: {line}", flush=True))
        finally:
            runner.close()
    wall_s = time.monotonic() - wall0
    sim_s = runner.sim_done() - runner.start_sim
    pace = runner.pace_line(wall_s, sim_s, runner.held_s, runner.slow_s)
    print(f"vehicle-sim: stopped after {sim_s:.1f} s of simulated time in {wall_s:.1f} s "
          f"({pace}; {runner.datagrams_in} datagrams in, {runner.packets_out} packets out)",
          flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
