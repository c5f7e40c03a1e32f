"""Replay's log read speed (issue 11 point 6: at least 20 MB/s), against the old path.

    .venv/bin/python benchmarks/bench_replay_read.py [--mb 256] [--old-mb 16] [--zeros-gib 2]

Builds a big tlog: the small mission flown in lockstep (every packet of the three vehicles
and the ground station, as `gcs-planner run` logs it), repeated with its timestamps moved on
so that it reads as one long run of `--mb` MB. Then times `replay.read_log` on it (the whole
replay read: frame scan, CRC checks, decoding what replay uses, the timeline), the bare
`tlog.TlogReader` scan, and the old path (pymavlink's `mavlogfile` parser feeding every
packet to the same timeline code, as read_log did before) on its first `--old-mb` MB, which
at that speed is enough for a steady figure.

A damaged variant: the same log with 4 KiB of noise every 16 MiB and `--zeros-gib` GiB of
zeros written after it (just written, so in the page cache; a sparse hole reads slower the
first time, about 300 MB/s here); it prints the damage found, the records lost against the
clean log, and the time for the whole file.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from gcs_planner.offline import replay  # noqa: E402
from gcs_planner.offline.tlog import PLAUSIBLE, TlogReader, TlogWriter  # noqa: E402
from swarm_common.mission import load_mission  # noqa: E402
from swarm_loopback import run_lockstep  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MB = 1e6


def base_log(path: Path) -> None:
    writer = TlogWriter(path)
    run_lockstep(load_mission(ROOT / "missions" / "small.yaml"), 2, on_traffic=writer.write)
    writer.close()


def big_log(base: Path, path: Path, size: float) -> int:
    """`base` repeated to `size` bytes, each copy's timestamps moved past the one before."""
    data = base.read_bytes()
    starts, o = [], 0
    for rec in TlogReader(base):
        starts.append(o)
        o += 8 + len(rec.frame)
    starts = np.asarray(starts)
    idx = starts[:, None] + np.arange(8)
    arr = np.frombuffer(data, dtype=np.uint8)
    stamps = arr[idx].copy().view(">u8").ravel()
    span = int(stamps[-1] - stamps[0]) + 1_000_000
    copies = max(1, int(size // len(data)))
    with open(path, "wb") as f:
        for k in range(copies):
            out = arr.copy()
            out[idx] = (stamps + k * span).astype(">u8").view(np.uint8).reshape(-1, 8)
            f.write(out.tobytes())
    return copies


def old_read(path: Path, limit: float) -> tuple[float, int]:
    """The old read_log loop: pymavlink's reader, every good packet to the timeline code;
    stops after `limit` bytes. Returns (bytes read, packets)."""
    tl = replay.Timeline(path=str(path))
    pending, threats, last_mode = {}, defaultdict(dict), {}
    log = replay._open(path)
    try:
        while log.f.tell() < limit:
            msg = log.recv_msg()
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA" or not PLAUSIBLE[0] <= msg._timestamp <= PLAUSIBLE[1]:
                continue
            tl.messages += 1
            replay._take(tl, msg, msg._timestamp, pending, threats, last_mode)
        return log.f.tell(), tl.messages
    finally:
        log.close()


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=float, default=256.0, help="size of the big log (MB)")
    ap.add_argument("--old-mb", type=float, default=16.0, help="MB read by the old path")
    ap.add_argument("--zeros-gib", type=float, default=2.0, help="GiB of zeros after the "
                    "damaged log")
    ap.add_argument("--dir", help="where to build the logs (default: a temporary folder)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        tmp = Path(tmp)
        base, big = tmp / "base.tlog", tmp / "big.tlog"
        base_log(base)
        copies = big_log(base, big, args.mb * MB)
        size = big.stat().st_size
        print(f"log: {size / MB:.1f} MB ({copies} copies of a {base.stat().st_size / MB:.2f} MB "
              "lockstep run of missions/small.yaml, 3 UAVs)")
        replay.read_log(base)  # imports and the dialect's tables, outside the timing
        dt, tl = timed(lambda: replay.read_log(big))
        new = size / dt / MB
        print(f"read_log (fast reader):  {new:7.1f} MB/s  {dt:6.2f} s  {tl.messages} records, "
              f"{sum(len(v) for v in tl.tracks.values())} track points, {len(tl.scans)} scans")
        reader = TlogReader(big, types=())  # every record found and checked, none handed back
        ds, _ = timed(lambda: sum(1 for _ in reader))
        print(f"TlogReader scan only:    {size / ds / MB:7.1f} MB/s  {ds:6.2f} s  "
              f"{reader.records} records")
        do, (done, packets) = timed(lambda: old_read(big, args.old_mb * MB))
        old = done / do / MB
        print(f"old path (pymavlink):    {old:7.1f} MB/s  {do:6.2f} s  for the first "
              f"{done / MB:.1f} MB ({packets} records)")
        print(f"ratio: {new / old:.1f} x the old path")

        damaged = tmp / "damaged.tlog"
        rng = np.random.default_rng(1)
        step = 16 * 2**20
        with open(big, "rb") as src, open(damaged, "wb") as out:
            while chunk := src.read(step):
                if len(chunk) == step:
                    at = int(rng.integers(0, step - 4096))
                    chunk = chunk[:at] + rng.bytes(4096) + chunk[at + 4096:]
                out.write(chunk)
            zeros = bytes(2**24)  # written, not a sparse hole: a disk's zeros
            for _ in range(int(args.zeros_gib * 2**30) // len(zeros)):
                out.write(zeros)
        dsize = damaged.stat().st_size
        dd, dtl = timed(lambda: replay.read_log(damaged))
        regions = [w for w in dtl.warnings if "damaged from" in w]
        said = sum(int(w.split("about ")[1].split(" records")[0]) for w in regions)
        print(f"damaged: {size / MB:.1f} MB log with {len(regions)} damaged regions of 4 KiB "
              f"and {args.zeros_gib:g} GiB of zeros after it: {dsize / MB:.0f} MB in {dd:.2f} s "
              f"({dsize / dd / MB:.0f} MB/s over the file)")
        print(f"  records lost: {tl.messages - dtl.messages} (the warnings say about {said}); "
              f"tail: {[w.split(': ', 1)[1] for w in dtl.warnings if 'ends' in w]}")
        os.remove(damaged)
    return 0


if __name__ == "__main__":
    sys.exit(main())
