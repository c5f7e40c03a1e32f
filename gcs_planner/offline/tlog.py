"""Telemetry logs (tlog): every MAVLink packet with its time, written as it happens.

The format is pymavlink's and QGroundControl's: an 8-byte big-endian microsecond Unix time,
then the raw packet. Writing goes through pymavlink's `mavlogfile` and is flushed packet by
packet, so a run that is killed leaves a log readable up to its last moments
(`mavlogdump.py --dialect acoapf LOG`).

Reading a big log goes through `TlogReader`, a frame-level scanner: pymavlink's own reader
feeds every byte through its Python parser (1-3 MB/s here), and its `mavmmaplog` index
checks no CRC, so a damaged region would give garbage frames. The scanner takes a record's
length from its MAVLink v1/v2 header, checks its CRC (with the message's CRC_EXTRA, from the
generated dialect) and its timestamp, and hands back only the records of the message types
asked for, still as raw frames: decoding them is pymavlink's (`MAVLink.decode`). A record
that fails is damage: the scanner looks for the next good record with `mmap.find` on the
two start-of-frame bytes, so a run of zeros (no such byte) is crossed at memory speed. Its
records are pymavlink `mavlogfile`'s, record for record (tests/test_replay.py): a frame of an
unknown message id is taken without a CRC check, as pymavlink does.
"""

from __future__ import annotations

import mmap
import os
import struct
from collections.abc import Callable, Collection, Iterator
from pathlib import Path
from typing import NamedTuple

from fastcrc import crc16

from swarm_common.dialect import mavlink

__all__ = ["PLAUSIBLE", "Record", "TlogReader", "TlogWriter"]

PLAUSIBLE = (315532800.0, 4102444800.0)  # timestamps from 1980 to 2100 are a record's
SNIFF_BYTES = 65536  # a file with no record in its first 64 KiB is no tlog
PROGRESS_BYTES = 8 * 1024 * 1024

# the 18 bytes at a record's start: time, then magic, length, and (v2) incompat flags,
# compat flags / v1 system id, v2 system id / v1 message id, v2 message id (3 bytes)
_HEAD = struct.Struct(">QBBBBxBxBBB")
_V2, _V1 = 0xFD, 0xFE
_SIGNED = 0x01


def _crc_extras() -> dict[int, bytes]:
    """Each known message id's CRC_EXTRA byte, from the generated dialect."""
    global _EXTRAS
    if _EXTRAS is None:
        _EXTRAS = {mid: bytes([cls.crc_extra]) for mid, cls in mavlink().mavlink_map.items()}
    return _EXTRAS


_EXTRAS: dict[int, bytes] | None = None


class Record(NamedTuple):
    """One good record: its number in the log (from 1), time (s), message id, sender and
    the raw MAVLink frame."""

    index: int
    time: float
    msgid: int
    srcsys: int
    frame: bytes


class TlogReader:
    """Iterate over the good records of a tlog; damage is counted, not raised.

    `types`: the message ids to hand back (None: all); the others are still checked and
    counted. `progress(bytes done, size)` is called every 8 MiB. After iterating:
    `records` (good records), `size`, `good_end` (the byte after the last good record),
    `damage` ([start, end) byte ranges between good records that were no record),
    `first_t` / `last_t`, and `sniffed_out` (True when the first 64 KiB held no record).
    """

    def __init__(self, path: str | Path, *, types: Collection[int] | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 sniff: int = SNIFF_BYTES):
        self.path = Path(path)
        self.types = None if types is None else frozenset(types)
        self.progress = progress
        self.sniff = sniff
        self.size = 0
        self.records = 0
        self.good_end = 0
        self.damage: list[tuple[int, int]] = []
        self.first_t: float | None = None
        self.last_t: float | None = None
        self.sniffed_out = False

    def __iter__(self) -> Iterator[Record]:
        with open(self.path, "rb") as f:
            self.size = size = os.fstat(f.fileno()).st_size
            if size == 0:
                return
            data = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            yield from self._scan(data, size)
        finally:
            data.close()

    def _scan(self, d, size: int) -> Iterator[Record]:
        # one loop, locals only: this runs once per record of logs of gigabytes
        extra = _crc_extras()
        crc = crc16.mcrf4xx
        unpack = _HEAD.unpack_from
        lo, hi = int(PLAUSIBLE[0] * 1e6), int(PLAUSIBLE[1] * 1e6)
        types, progress = self.types, self.progress
        next_progress = PROGRESS_BYTES if progress is not None else size + 1
        o = index = 0
        ts = first = last = 0
        bad_from = -1  # start of the damage being crossed, or -1
        beyond = size + 9  # "no such byte left"
        next_v2 = next_v1 = 0  # where the next start-of-frame bytes are, when crossing damage
        while o < size:
            if o >= next_progress:
                progress(o, size)
                next_progress = o + PROGRESS_BYTES
            end = 0
            if o + 18 <= size:
                ts, magic, n, b10, b11, b13, b15, b16, b17 = unpack(d, o)
                if magic == _V2:
                    if b10 == 0:
                        end, src, mid = o + 20 + n, b13, b15 | b16 << 8 | b17 << 16
                        crc_at = end - 2
                    elif b10 == _SIGNED:
                        end, src, mid = o + 33 + n, b13, b15 | b16 << 8 | b17 << 16
                        crc_at = end - 15
                elif magic == _V1:
                    end, src, mid = o + 16 + n, b11, b13
                    crc_at = end - 2
            elif o + 16 <= size and d[o + 8] == _V1:  # a short v1 record at the very end
                ts = int.from_bytes(d[o:o + 8], "big")
                end, src, mid = o + 16 + d[o + 9], d[o + 11], d[o + 13]
                crc_at = end - 2
            if 0 < end <= size and lo <= ts <= hi:
                x = extra.get(mid)
                if x is None or crc(d[o + 9:crc_at] + x) == d[crc_at] | d[crc_at + 1] << 8:
                    if bad_from >= 0:
                        self.damage.append((bad_from, o))
                        bad_from = -1
                    if not index:
                        first = ts
                    index += 1
                    last = ts
                    if types is None or mid in types:
                        yield Record(index, ts * 1.0e-6, mid, src, d[o + 8:end])
                    o = end
                    continue
            # no record at o: damage, up to the next good record
            if bad_from < 0:
                bad_from = o
            if not index and o > self.sniff:
                self.sniffed_out = True
                break
            q = o + 9  # a record starting after o has its magic at q or later
            if next_v2 < q:
                next_v2 = d.find(b"\xfd", q)
                next_v2 = beyond if next_v2 < 0 else next_v2
            if next_v1 < q:
                next_v1 = d.find(b"\xfe", q)
                next_v1 = beyond if next_v1 < 0 else next_v1
            o = min(next_v2, next_v1) - 8
            if o + 8 == beyond:
                break
        self.records = index
        if index:
            self.first_t, self.last_t = first * 1.0e-6, last * 1.0e-6
            self.good_end = o if bad_from < 0 else bad_from
        if progress is not None:
            progress(size, size)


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
