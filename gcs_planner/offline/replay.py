"""Replay a mission log: rebuild what happened and score it (`redecide` re-decides it).

`read_log(path)` reads a tlog into a `Timeline` (records found by `tlog.TlogReader`, the
ones replay uses decoded by pymavlink): per vehicle its track, mode changes, scans and the
targets it was sent, plus the planner's decision journal (SEARCH_DECISION), confirmations
(SEARCH_TARGET) and mission header (SEARCH_MISSION). Times are the log's own timestamps.

`record_of(timeline)` turns the journal back into the `MissionRecord` the live run built, so
`summary.summarize` gives the live run's summary, field for field. A log without a journal
(recorded by another tool, or a planner that is not ours) still gives tracks and coverage:
each vehicle's scans are taken as its steps, in order.

A log cut short replays up to its last whole record, with a warning saying where; a file
that holds no MAVLink packets with plausible timestamps is rejected (`LogError`).

One log, one run: two logs joined end to end (`cat a.tlog b.tlog`) would otherwise replay
as one. A second run starts where a vehicle boots again (its `time_boot_ms` goes back) or
where the planner's journal starts again (a UAV's decision step goes back); the first run
is replayed, and a warning says where the next begins (`Timeline.second_run`). The log's
own timestamps going back do not split it: a planner resumed (`run --resume`) after a
sped-up run appends timestamps behind the old ones, and its vehicles' clocks go on.
"""

from __future__ import annotations

import os
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from gcs_planner.methods.acoapf.agent import Rule
from gcs_planner.methods.reports import threat_from_report
from gcs_planner.offline.tlog import SNIFF_BYTES, TlogReader
from gcs_planner.report.record import MissionRecord, ScanRecord, VehicleRecord
from swarm_common import SwarmError
from swarm_common.ardupilot import COPTER_MODES, GCS_SYSID
from swarm_common.dialect import mavlink
from swarm_common.geo import LatLon
from swarm_common.grid import Cell, GridFrame
from swarm_common.mission import METHOD_IDS, Grid, Mission, Origin

__all__ = ["LogError", "Timeline", "read_log", "record_of"]

ML = mavlink()


class LogError(SwarmError):
    """The file is not a readable MAVLink tlog."""

_METHOD_NAMES = {v: k for k, v in METHOD_IDS.items()}


@dataclass
class Header:
    """What SEARCH_MISSION (or a mission file) says about the mission flown."""

    name: str
    cols: int
    rows: int
    cell_size: float
    sensor_radius: float
    d_min: float
    steps: int
    seed: int
    case: int
    origin: LatLon
    mission_hash: int | None = None
    method: str = "acoapf"


@dataclass
class Scan:
    t: float
    sysid: int
    seq: int
    cell: Cell
    radius: float
    detections: tuple[Cell, ...]
    threats: tuple  # (ident, lat_e7, lon_e7, radius)


@dataclass
class Timeline:
    path: str
    header: Header | None = None
    first_t: float | None = None
    last_t: float | None = None
    messages: int = 0
    damage: list[tuple[int, int]] = field(default_factory=list)  # [start, end) bytes
    warnings: list[str] = field(default_factory=list)
    origins: dict[int, LatLon] = field(default_factory=dict)
    tracks: dict[int, list[tuple[float, float, float, float]]] = field(
        default_factory=lambda: defaultdict(list))  # t, lat, lon, relative alt
    modes: dict[int, list[tuple[float, str, bool]]] = field(
        default_factory=lambda: defaultdict(list))
    scans: dict[tuple[int, int], Scan] = field(default_factory=dict)
    scan_order: list[tuple[int, int]] = field(default_factory=list)
    # entries below carry the message's index in the log, so "sent after" is exact
    targets: dict[int, list[tuple[int, float, float, float]]] = field(
        default_factory=lambda: defaultdict(list))  # index, north, east, down
    journal: list[tuple[int, object]] = field(default_factory=list)
    confirmations: list[tuple[int, int, Cell, float]] = field(default_factory=list)
    vehicles: set[int] = field(default_factory=set)
    # where a second run joined on starts (record index) and why; None: one run
    second_run: tuple[int, str] | None = None


# ---------------------------------------------------------------------------- reading

def _open(path: Path):
    """pymavlink's own tlog reader with our codec: what `TlogReader` is tested against."""
    from pymavlink import mavutil

    log = mavutil.mavlogfile(str(path), robust_parsing=True)
    log.first_byte = False  # do not let pymavlink swap our codec for its default dialect
    codec = ML.MAVLink(log, srcSystem=GCS_SYSID, srcComponent=0)
    codec.robust_parsing = True
    log.mav = codec
    return log


# what replay reads: the ground station's journal, header, confirmations and targets, the
# vehicles' heartbeats, positions, origins and scans; every other record is only counted
_FROM_GCS = {ML.MAVLINK_MSG_ID_SEARCH_MISSION, ML.MAVLINK_MSG_ID_SEARCH_DECISION,
             ML.MAVLINK_MSG_ID_SEARCH_TARGET, ML.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED}
_FROM_VEHICLES = {ML.MAVLINK_MSG_ID_HEARTBEAT, ML.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                  ML.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, ML.MAVLINK_MSG_ID_SEARCH_THREAT,
                  ML.MAVLINK_MSG_ID_SEARCH_SCAN}
_HEARTBEAT = ML.MAVLINK_MSG_ID_HEARTBEAT


def read_log(path: str | Path,
             progress: Callable[[int, int], None] | None = None) -> Timeline:
    """Read a tlog into a Timeline. Raises LogError if it is not one.

    Damaged regions (bytes that are no record) are reported in `warnings` with their place,
    their size and how many records they took; runs of zeros are skipped fast; `progress`
    (bytes read, size) is called every few megabytes. The records are found by
    `tlog.TlogReader` and only those replay uses are decoded, by pymavlink."""
    path = Path(path)
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if size == 0:
        raise LogError(f"{path}: empty file, not a tlog")
    tl = Timeline(path=str(path))
    pending: dict[tuple[int, int], dict] = {}
    threats: dict[tuple[int, int], dict[int, tuple]] = defaultdict(dict)
    last_mode: dict[int, tuple[int, bool]] = {}
    last_beat: dict[int, bytes] = {}  # each sender's last heartbeat frame, less seq and CRC
    codec = ML.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=0)
    reader = TlogReader(path, types=_FROM_GCS | _FROM_VEHICLES, progress=progress)
    runs = _Runs()
    last_t = None
    try:
        for rec in reader:
            if tl.second_run is not None:
                continue  # the rest is another run's: counted by the reader, not replayed
            mid, src, frame = rec.msgid, rec.srcsys, rec.frame
            if src == GCS_SYSID:
                if mid not in _FROM_GCS:
                    continue
            elif mid not in _FROM_VEHICLES:
                continue
            if mid == _HEARTBEAT:
                if src == GCS_SYSID:
                    continue
                # the same heartbeat again (nearly all of them) says nothing new
                beat = frame[5:-2] if frame[0] == 0xFD else frame[3:-2]
                if last_beat.get(src) == beat:
                    continue
                last_beat[src] = beat
            try:
                msg = codec.decode(bytearray(frame))
            except ML.MAVError:  # the CRC was good; a frame pymavlink still refuses
                continue
            msg._timestamp = rec.time  # as pymavlink's log reader sets it
            why = runs.new_run(msg)
            if why is not None:
                tl.second_run = (rec.index, why)
                continue
            tl.messages = rec.index
            last_t = rec.time
            _take(tl, msg, rec.time, pending, threats, last_mode)
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror or exc}") from None
    tl.first_t, tl.last_t = reader.first_t, reader.last_t
    tl.messages = reader.records
    if tl.second_run is not None:
        index, why = tl.second_run
        tl.messages, tl.last_t = index - 1, last_t if last_t is not None else tl.first_t
        tl.warnings.append(f"{path}: a second run starts at record {index} of "
                           f"{reader.records} ({why}): two logs joined end to end? Replayed "
                           "the first run only")
    tl.damage = list(reader.damage)
    good_end = reader.good_end
    damaged = sum(end - start for start, end in reader.damage)
    per_record = max(1.0, (good_end - damaged) / max(1, tl.messages))
    for start, end in reader.damage:
        tl.warnings.append(f"{path}: damaged from byte {start} to {end}: {end - start} "
                           f"bytes skipped, about {round((end - start) / per_record)} "
                           f"records lost (at {per_record:.0f} bytes a record)")
    if tl.messages == 0:
        raise LogError(f"{path}: not a MAVLink tlog (no packet with a plausible timestamp in "
                       f"{min(size, max(good_end, SNIFF_BYTES))} bytes)")
    if size - good_end > 0:
        tl.warnings.append(f"{path}: the log ends {size - good_end} bytes after its last whole "
                           f"record (byte {good_end}, t = {tl.last_t - tl.first_t:.1f} s); "
                           "replayed up to there")
    return tl


class _Runs:
    """Tells where a second run starts in a log: a vehicle booted again, or the planner's
    journal started again."""

    BOOT_SLACK_MS = 1000  # a packet a second out of order is not a new boot

    def __init__(self) -> None:
        self.boot_ms: dict[int, int] = {}  # each vehicle's last time_boot_ms
        self.step: dict[int, int] = {}  # each UAV's last journaled step

    def new_run(self, msg) -> str | None:
        """Why `msg` belongs to another run than the ones before it; None if it does not."""
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT" and msg.get_srcSystem() != GCS_SYSID:
            src, now = msg.get_srcSystem(), msg.time_boot_ms
            before = self.boot_ms.get(src)
            self.boot_ms[src] = now
            if before is not None and now + self.BOOT_SLACK_MS < before:
                return (f"UAV {src} booted again: its clock went from {before / 1000:.1f} s "
                        f"back to {now / 1000:.1f} s")
        elif kind == "SEARCH_DECISION" and msg.get_srcSystem() == GCS_SYSID:
            uav, step = msg.uav_sysid, msg.step
            before = self.step.get(uav)
            self.step[uav] = step
            # steps are uint16: one that wrapped round goes on
            if before is not None and 0 < (before - step) % 65536 < 32768:
                return (f"the planner's journal starts again: UAV {uav} decides step {step} "
                        f"after step {before}")
        return None


def _take(tl: Timeline, msg, t: float, pending, threats, last_mode) -> None:
    src = msg.get_srcSystem()
    kind = msg.get_type()
    if src == GCS_SYSID:
        if kind == "SEARCH_MISSION" and tl.header is None:
            name = msg.name if isinstance(msg.name, str) else msg.name.decode(errors="replace")
            tl.header = Header(name=name.rstrip("\x00"), cols=msg.cols, rows=msg.rows,
                               cell_size=msg.cell_size, sensor_radius=msg.sensor_radius,
                               d_min=msg.d_min, steps=msg.steps, seed=msg.seed,
                               case=msg.search_case,
                               origin=LatLon(msg.origin_lat * 1e-7, msg.origin_lon * 1e-7),
                               mission_hash=msg.mission_hash,
                               method=_METHOD_NAMES.get(getattr(msg, "method", 0), "acoapf"))
        elif kind == "SEARCH_DECISION":
            tl.journal.append((tl.messages, msg))
        elif kind == "SEARCH_TARGET":
            tl.confirmations.append((msg.step, msg.uav_sysid, (msg.cell_x, msg.cell_y),
                                     msg.probability))
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            tl.targets[msg.target_system].append((tl.messages, msg.x, msg.y, msg.z))
        return
    if kind == "HEARTBEAT":
        if msg.type == ML.MAV_TYPE_GCS:
            return
        tl.vehicles.add(src)
        armed = bool(msg.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED)
        if last_mode.get(src) != (msg.custom_mode, armed):
            last_mode[src] = (msg.custom_mode, armed)
            tl.modes[src].append((t, COPTER_MODES.get(msg.custom_mode, str(msg.custom_mode)),
                                  armed))
    elif kind == "GLOBAL_POSITION_INT" and (msg.lat or msg.lon):  # 0, 0: no fix yet
        tl.tracks[src].append((t, msg.lat * 1e-7, msg.lon * 1e-7, msg.relative_alt / 1000.0))
    elif kind == "GPS_GLOBAL_ORIGIN":
        tl.origins[src] = LatLon(msg.latitude * 1e-7, msg.longitude * 1e-7)
    elif kind == "SEARCH_THREAT":
        threats[(src, msg.scan_seq)][msg.threat_id] = (msg.threat_id, msg.lat, msg.lon,
                                                       msg.radius)
    elif kind == "SEARCH_SCAN":
        key = (src, msg.scan_seq)
        if key in tl.scans or not (msg.parts >= 1 and msg.part < msg.parts):
            return
        parts = pending.setdefault(key, {})
        parts[msg.part] = msg
        if len(parts) < msg.parts:
            return
        del pending[key]
        dets = []
        for p in parts.values():
            n = min(p.det_count, 40)
            dets += [(msg.cell_x + dx, msg.cell_y + dy)
                     for dx, dy in zip(p.det_dx[:n], p.det_dy[:n], strict=True)]
        found = threats.pop(key, {})
        tl.scans[key] = Scan(t=t, sysid=src, seq=msg.scan_seq, cell=(msg.cell_x, msg.cell_y),
                             radius=float(msg.radius), detections=tuple(dets),
                             threats=tuple(found[k] for k in sorted(found)))
        tl.scan_order.append(key)


# ---------------------------------------------------------------------------- the record

def header_of(mission: Mission, seed: int | None = None, case: int | None = None,
              method: str | None = None) -> Header:
    return Header(name=mission.name, cols=mission.grid.cols, rows=mission.grid.rows,
                  cell_size=mission.grid.cell_size, sensor_radius=mission.sensor.radius,
                  d_min=mission.acoapf.d_min, steps=mission.steps,
                  seed=seed if seed is not None else 0,
                  case=case if case is not None else mission.case,
                  origin=LatLon(mission.origin.lat, mission.origin.lon),
                  method=method if method is not None else mission.method)


def grid_of(h: Header) -> GridFrame:
    return GridFrame(Grid(cols=h.cols, rows=h.rows, cell_size=h.cell_size),
                     Origin(lat=h.origin.lat, lon=h.origin.lon, alt=0.0))


def effective_header(tl: Timeline, mission: Mission | None) -> Header:
    if mission is not None:
        logged = tl.header
        return header_of(mission, seed=logged.seed if logged else 0,
                         case=logged.case if logged else mission.case,
                         method=logged.method if logged else mission.method)
    if tl.header is None:
        raise LogError(f"{tl.path}: the log has no SEARCH_MISSION record; give --mission to "
                       "say which grid it flew")
    return tl.header


def record_of(tl: Timeline, mission: Mission | None = None) -> MissionRecord:
    """The live run's MissionRecord, rebuilt from the log."""
    h = effective_header(tl, mission)
    rec = MissionRecord(name=h.name, cols=h.cols, rows=h.rows, cell_size=h.cell_size,
                        d_min=h.d_min, steps=h.steps, seed=h.seed, case=h.case,
                        method=h.method)
    headings = {}
    if mission is not None:
        rec.theta_max = mission.acoapf.theta_max
        headings = {u.sysid: u.heading for u in mission.uavs}
    sysids = sorted({u.sysid for u in mission.uavs} if mission is not None else
                    tl.vehicles | {m.uav_sysid for _, m in tl.journal})
    for s in sysids:
        rec.vehicles[s] = VehicleRecord(sysid=s, heading=headings.get(s))
    grid = grid_of(h)
    if tl.journal:
        used: set[tuple[int, int]] = set()  # a decision made without a fresh scan repeats one
        for _, m in tl.journal:
            v = rec.vehicles.setdefault(m.uav_sysid, VehicleRecord(sysid=m.uav_sysid))
            if m.rule == Rule.LOST:
                v.lost_step = m.step
                continue
            key = (m.uav_sysid, m.scan_seq)
            scan = tl.scans.get(key)
            cell = (m.from_x, m.from_y)
            v.path.append(cell)
            radius = scan.radius if scan is not None else h.sensor_radius
            rec.scans.append(ScanRecord(m.step, m.uav_sysid, cell, radius,
                                        *_said(grid, None if key in used else scan),
                                        getattr(m, "_timestamp", None)))
            used.add(key)
            if m.rule != Rule.END:
                v.rules.append(int(m.rule))
        rec.confirmations = [(step, s, cell) for step, s, cell, _ in tl.confirmations]
    else:
        # no journal: every scan is a step of its vehicle, in the order they were taken
        count: dict[int, int] = defaultdict(int)
        for key in tl.scan_order:
            scan = tl.scans[key]
            v = rec.vehicles.setdefault(scan.sysid, VehicleRecord(sysid=scan.sysid))
            step = count[scan.sysid]
            count[scan.sysid] += 1
            if step > h.steps:
                continue
            v.path.append(scan.cell)
            rec.scans.append(ScanRecord(step, scan.sysid, scan.cell, scan.radius,
                                        *_said(grid, scan), scan.t))
    return rec


def _said(grid: GridFrame, scan: Scan | None) -> tuple[tuple[Cell, ...] | None, tuple]:
    """A logged scan's detections and threats as the record keeps them (None, () without)."""
    if scan is None:
        return None, ()
    return scan.detections, tuple(threat_from_report(grid, *th) for th in scan.threats)


def tracks_xy(tl: Timeline, mission: Mission | None = None) -> dict[int, list[tuple]]:
    """Each vehicle's flown track in mission-frame metres: (t, x, y, alt)."""
    grid = grid_of(effective_header(tl, mission))
    return {s: [(t, *grid.xy_of_latlon(LatLon(lat, lon)), alt) for t, lat, lon, alt in pts]
            for s, pts in tl.tracks.items()}
