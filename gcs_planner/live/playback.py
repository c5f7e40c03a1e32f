"""Re-emit a log's vehicle traffic to a MAVLink endpoint at X times the recorded pace.

What pymavlink's mavplayback.py does, without its window: every packet that a vehicle sent
(not the ground station's own) goes out on the link when its turn comes, so MAVProxy or
QGroundControl listening there watches the mission again.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from gcs_planner.live.transport import open_link
from gcs_planner.offline.tlog import TlogReader
from swarm_common.ardupilot import GCS_SYSID

__all__ = ["play"]


def play(path: str | Path, url: str, speed: float = 1.0, *,
         clock: Callable[[], float] = time.monotonic,
         sleep: Callable[[float], None] = time.sleep,
         log: Callable[[str], None] = print) -> int:
    """Send the log's vehicle packets to `url`; return how many were sent."""
    link = open_link(url)
    sent = 0
    start_log = None
    start = clock()
    try:
        for rec in TlogReader(Path(path)):  # the good records; damage is skipped
            if rec.srcsys == GCS_SYSID:
                continue
            if start_log is None:
                start_log = rec.time
            wait = start + (rec.time - start_log) / speed - clock()
            if wait > 0:
                sleep(wait)
            link.send(rec.frame)
            sent += 1
    finally:
        link.close()
    log(f"sent {sent} packets to {url} in {clock() - start:.1f} s")
    return sent
