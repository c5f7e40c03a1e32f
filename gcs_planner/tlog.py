"""Telemetry logs (tlog): every MAVLink packet with its time, written as it happens.

The format is pymavlink's and QGroundControl's: an 8-byte big-endian microsecond Unix time,
then the raw packet. Writing goes through pymavlink's `mavlogfile` and is flushed packet by
packet, so a run that is killed leaves a log readable up to its last moments
(`mavlogdump.py --dialect acoapf LOG`).
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

__all__ = ["TlogWriter"]


class TlogWriter:
    def __init__(self, path: str | Path, append: bool = False):
        """`append`: go on at the end of an existing log (a resumed run)."""
        from pymavlink import mavutil

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._log = mavutil.mavlogfile(str(self.path), write=True, append=append)
        self.packets = 0

    def write(self, now: float, data: bytes) -> None:
        """One packet at time `now` (seconds since the Unix epoch)."""
        self._log.write(struct.pack(">Q", int(round(now * 1e6))) + data)
        self._log.f.flush()
        self.packets += 1

    def close(self) -> None:
        f = self._log.f
        if not f.closed:
            f.flush()
            os.fsync(f.fileno())
            self._log.close()
