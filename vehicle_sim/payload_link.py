"""`vehicle-sim payload`: the search payload (`vehicle_sim.payload`) on real links.

    vehicle-sim payload MISSION --sysid N --autopilot tcp:127.0.0.1:5760 \
        --gcs udpout:127.0.0.1:14550 [--seed S] [--drop F] [--signing-key FILE]

The autopilot link and the GCS link are pymavlink connection strings (`tcp:`, `udpin:`,
`udpout:`, a serial device `/dev/ttyAMA0,921600` on a companion computer); pymavlink's own
transports move the bytes. The autopilot link is retried until it opens (SITL may still be
starting), and a TCP link that drops is reconnected. Runs until SIGINT or SIGTERM, then
prints what it forwarded and scanned and exits 0; bad usage, a bad mission or an unusable
key file exits 2. The wall clock is read here only: it drives the signing timestamps.
"""

from __future__ import annotations

import argparse
import select
import sys
import time
from collections.abc import Sequence

from swarm_common import SwarmError
from swarm_common.links import read_pending
from swarm_common.mission import load_mission
from vehicle_sim.cli import stop_on_signals

__all__ = ["main"]


class _Conn:
    """A pymavlink transport used for its bytes only."""

    def __init__(self, url: str, retry_s: float):
        from pymavlink import mavutil

        device, baud = url, 57600
        if "," in url and not url.startswith(("udp", "tcp")):
            device, _, rate = url.partition(",")
            baud = int(rate)
        deadline = time.monotonic() + retry_s
        while True:
            try:
                self.conn = mavutil.mavlink_connection(device, baud=baud, autoreconnect=True)
                break
            except Exception as exc:  # pymavlink raises OSError, ValueError, serial errors
                if time.monotonic() >= deadline:
                    raise OSError(f"cannot open {url!r}: {exc}") from None
                time.sleep(0.2)
        self.url = url

    def fileno(self) -> int | None:
        fd = getattr(self.conn, "fd", None)
        return fd if isinstance(fd, int) and fd >= 0 else None

    def recv(self) -> list[bytes]:
        return read_pending(self.conn)

    def send(self, data: bytes) -> None:
        try:
            self.conn.write(data)
        except OSError:
            pass  # a link that cannot take it now: like a radio, the peers retry

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="vehicle-sim payload",
        description="The search payload of one vehicle as a MAVLink camera component "
                    "(component 100) between its autopilot and the ground station: forwards "
                    "every packet both ways and adds SEARCH_SCAN / SEARCH_THREAT from the "
                    "vehicle's GLOBAL_POSITION_INT and the mission's truth.")
    p.add_argument("mission", help="mission file (YAML) with a truth section")
    p.add_argument("--sysid", type=int, required=True, help="the vehicle's system id")
    p.add_argument("--autopilot", required=True, metavar="URL",
                   help="the autopilot's link, e.g. tcp:127.0.0.1:5760 (SITL's SERIAL0)")
    p.add_argument("--gcs", required=True, metavar="URL",
                   help="the ground station's link, e.g. udpout:127.0.0.1:14550")
    p.add_argument("--seed", type=int, default=1, help="sensor noise seed (default 1)")
    p.add_argument("--drop", type=float, default=0.0, metavar="F",
                   help="lose this fraction of the scan report datagrams (seeded, resends "
                        "too), to test the planner")
    p.add_argument("--signing-key", metavar="FILE",
                   help="start with MAVLink 2 signing on, with the vehicle's key in FILE (a "
                        "provisioned payload); otherwise a SETUP_SIGNING for its system "
                        "turns it on")
    p.add_argument("--connect-timeout", type=float, default=60.0, metavar="S",
                   help="wall seconds to keep trying to open the autopilot link (default 60)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        mission = load_mission(args.mission)
        from vehicle_sim.payload import Payload

        key = None
        if args.signing_key:
            from swarm_common.signing import load_key

            key = load_key(args.signing_key)
        payload = Payload(mission, args.sysid, seed=args.seed, drop=args.drop, signing_key=key,
                          now=time.time())
    except SwarmError as exc:  # a bad mission or key file
        print(f"vehicle-sim payload: {exc}", file=sys.stderr)
        return 2
    with stop_on_signals() as stopped:
        try:
            gcs = _Conn(args.gcs, 0.0)
            autopilot = _Conn(args.autopilot, args.connect_timeout)
        except (OSError, ValueError) as exc:
            print(f"vehicle-sim payload: {exc}", file=sys.stderr)
            return 1
        print(f"vehicle-sim payload: sysid {args.sysid} component {payload.compid}: "
              f"autopilot {args.autopilot} <-> gcs {args.gcs}", flush=True)
        while not stopped():
            fds = [fd for fd in (autopilot.fileno(), gcs.fileno()) if fd is not None]
            if fds:
                select.select(fds, [], [], 0.01)
            else:
                time.sleep(0.005)
            payload.touch(time.time())
            for data in autopilot.recv():
                payload.from_autopilot(data)
            for data in gcs.recv():
                payload.from_gcs(data)
            to_gcs, to_autopilot = payload.outgoing()
            for data in to_gcs:
                gcs.send(data)
            for data in to_autopilot:
                autopilot.send(data)
        autopilot.close()
        gcs.close()
    print(f"vehicle-sim payload: stopped; {payload.forwarded['to_gcs']} packets to the gcs, "
          f"{payload.forwarded['to_autopilot']} to the autopilot, {payload.scans_taken} scans "
          f"({payload.resends} resent, {payload.reports_dropped} report datagrams dropped), "
          f"{payload.refused_unsigned} packets refused for signing, {payload.junk_bytes} "
          "bytes of non-MAVLink",
          flush=True)
    return 0
