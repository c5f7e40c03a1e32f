"""Benchmark: 100 simulated vehicles at 10x real time over loopback UDP, heartbeats on time?

Starts `vehicle-sim` on a generated 100-UAV mission in its default layout (vehicle k sends
to 127.0.0.1:P+k), listens on those 100 ports as a ground station would, and flies the
whole fleet: GCS heartbeats at 1 Hz, then GUIDED, arm, take off and a long leg across the
area, so the vehicles are moving (and scanning) for most of the run. It counts every
vehicle's heartbeats and reports:

- achieved speedup: simulated seconds the fleet was stepped through / wall seconds;
- CPU use of the simulator process (user + system CPU time / wall time);
- heartbeat timing in simulated seconds: the largest gap between two consecutive
  heartbeats of any vehicle, and how many arrived more than 0.5 s late (gap > 1.5 s).

    .venv/bin/python benchmarks/bench_sim_fleet.py [--vehicles 100] [--speedup 10]
                                                    [--seconds 20] [--profile FILE]

Exits 1 if any heartbeat was late. Loopback only; every socket and the process are closed.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import selectors
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from swarm_common.dialect import mavlink, new_codec  # noqa: E402

LATE = 1.5  # a heartbeat more than 0.5 s after its 1 Hz slot


def mission(n: int) -> dict:
    cols = 2 * n
    return {
        "name": f"bench{n}",
        "grid": {"cols": cols, "rows": 40, "cell_size": 100.0},
        "sensor": {"radius": 300.0, "p_detect": 0.9, "p_false": 0.1},
        "uavs": {"count": n},
        "flight": {"altitude": 30.0},
        "vehicle": {"speed": 15.0, "ekf_ready_s": 5.0},
        "truth": {"targets": [{"x": 100.0 * k + 50, "y": 1250.0} for k in range(0, cols, 7)],
                  "threats": [{"x": 100.0 * k + 50, "y": 2500.0, "radius": 150.0}
                              for k in range(3, cols, 20)]},
    }


def free_port_block(n: int) -> list[socket.socket]:
    """n sockets bound to consecutive loopback ports (found by trying)."""
    for _ in range(200):
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", 0))
        base = probe.getsockname()[1]
        probe.close()
        if base + n > 65535:
            continue
        socks = []
        try:
            for k in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", base + k))
            return socks
        except OSError:
            for s in socks:
                s.close()
    raise SystemExit(f"no block of {n} free consecutive ports on 127.0.0.1")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicles", type=int, default=100)
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--seconds", type=float, default=20.0, help="wall seconds to run")
    ap.add_argument("--profile", metavar="FILE",
                    help="run the simulator under cProfile and write its stats to FILE")
    args = ap.parse_args()
    n, speedup = args.vehicles, args.speedup
    m = mavlink()
    socks = free_port_block(n)
    base = socks[0].getsockname()[1]
    sel = selectors.DefaultSelector()
    for k, s in enumerate(socks):
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ, k)
    tmp = tempfile.TemporaryDirectory()
    path = Path(tmp.name) / "bench.yaml"
    path.write_text(yaml.safe_dump(mission(n)))
    prof = ["-m", "cProfile", "-o", args.profile] if args.profile else []
    proc = subprocess.Popen([sys.executable, *prof, "-m", "vehicle_sim.cli", str(path),
                             "--speedup", str(speedup), "--port-base", str(base)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    gcs = new_codec(255, 190)
    beats: list[list[float]] = [[] for _ in range(n)]
    peers: list[tuple[str, int] | None] = [None] * n
    stage = [0] * n          # 0 waiting, 1 commanded, 2 flying
    packets = 0
    scans = 0
    parsers = [new_codec(255, 190) for _ in range(n)]
    last_hb: list = [None] * n
    SCAN_ID = (43000).to_bytes(3, "little")
    hb_gcs = gcs.heartbeat_encode(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 4).pack(gcs)
    t0 = time.monotonic()
    next_hb = t0
    cpu0 = resource.getrusage(resource.RUSAGE_SELF)
    try:
        while time.monotonic() - t0 < args.seconds:
            for key, _ in sel.select(0.05):
                k, s = key.data, key.fileobj
                for _ in range(200):
                    try:
                        data, addr = s.recvfrom(65535)
                    except BlockingIOError:
                        break
                    packets += 1
                    peers[k] = addr
                    # MAVLink 2 header: magic, len, incompat, compat, seq, sysid, compid, msgid
                    if len(data) >= 10 and data[0] == 0xFD and data[7:10] == b"\0\0\0":
                        beats[k].append(time.monotonic())
                        last_hb[k] = (parsers[k].parse_buffer(data) or [None])[-1]
                    elif data[7:10] == SCAN_ID:
                        scans += 1
            now = time.monotonic()
            if now >= next_hb:
                next_hb += 1.0 / speedup     # GCS heartbeat: 1 Hz of sim time
                for k, s in enumerate(socks):
                    if peers[k] is not None:
                        s.sendto(hb_gcs, peers[k])
            for k, s in enumerate(socks):
                if peers[k] is None or not beats[k]:
                    continue
                sim = (now - beats[k][0]) * speedup   # the first heartbeat is sent at boot
                sysid = k + 1
                if stage[k] == 0 and sim > 8.0:          # EKF ready after 5 s
                    for msg in (gcs.command_long_encode(sysid, 1, 176, 0, 1, 4, 0, 0, 0, 0, 0),
                                gcs.command_long_encode(sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                                gcs.command_long_encode(sysid, 1, 22, 0, 0, 0, 0, 0, 0, 0, 30)):
                        s.sendto(msg.pack(gcs), peers[k])
                    stage[k] = 1
                elif stage[k] == 1 and sim > 30.0:       # a 3 km leg north-east
                    s.sendto(gcs.set_position_target_local_ned_encode(
                        0, sysid, 1, 1, 0x0DF8, 2500.0, 1500.0, -30.0, 0, 0, 0, 0, 0, 0, 0,
                        0).pack(gcs), peers[k])
                    stage[k] = 2
        wall_gcs = time.monotonic() - t0
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
        sel.close()
        for s in socks:
            s.close()
        tmp.cleanup()
    cpu1 = resource.getrusage(resource.RUSAGE_SELF)
    child = resource.getrusage(resource.RUSAGE_CHILDREN)
    match = re.search(r"stopped after ([\d.]+) s of simulated time in ([\d.]+) s", out)
    if proc.returncode != 0 or not match:
        print(out, err, file=sys.stderr)
        print(f"vehicle-sim exited {proc.returncode}", file=sys.stderr)
        return 1
    sim_s, wall_s = float(match.group(1)), float(match.group(2))
    gaps = [(b - a) * speedup for bs in beats for a, b in zip(bs, bs[1:], strict=False)]
    late = sum(g > LATE for g in gaps)
    flying = sum(1 for h in last_hb if h is not None and h.system_status == 4
                 and h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
    sim_cpu = child.ru_utime + child.ru_stime
    gcs_cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    print(f"vehicles: {n} ({flying} armed and flying at the end, {scans} SEARCH_SCAN "
          f"received), speedup asked {speedup:g}x, {wall_gcs:.1f} s of wall time")
    print(f"achieved speedup: {sim_s / wall_s:.2f}x ({sim_s:.1f} sim s in {wall_s:.1f} wall s)")
    print(f"simulator CPU: {sim_cpu / wall_s:.0%} of one core ({sim_cpu:.1f} s); "
          f"listener CPU: {gcs_cpu / wall_gcs:.0%}")
    print(f"packets received: {packets} ({packets / wall_gcs:.0f}/s)")
    print(f"heartbeats: {sum(map(len, beats))}, fewest from one vehicle: "
          f"{min(map(len, beats))}; max gap {max(gaps, default=float('nan')):.2f} sim s; "
          f"late (> 0.5 s): {late} of {len(gaps)}")
    silent = [k + 1 for k, bs in enumerate(beats) if not bs]
    if silent:
        print(f"silent vehicles: {silent}")
    ok = late == 0 and not silent
    print("every heartbeat on time" if ok else "LATE HEARTBEATS")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
