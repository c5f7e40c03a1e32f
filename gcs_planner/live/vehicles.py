"""What the runtime keeps per mission vehicle: its `VehicleLink` (the conversation with its
autopilot), the parts of its multi-part scans until they are whole, the component (and link
and address) that reports its scans, where scan triggers go, and its reported track.

A vehicle's scans are bound to their source as its autopilot is to its own: the component,
link and address its first scan (or its camera's first heartbeat) came from. SEARCH_SCAN
and SEARCH_THREAT from anywhere else (another address, another link, another component of
that system id: a forger, or a second payload) are reported once and ignored. The binding
moves only with the vehicle itself: when the autopilot has been bound anew to another link
or address (after its silence, see `Dispatch`), scans from there are taken.

Sans-IO: packets go out through `Links`, the time comes in with each call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from gcs_planner.live.links import Links
from gcs_planner.live.protocol.vehicle import VehicleLink
from gcs_planner.live.search import CompletedScan
from gcs_planner.methods.acoapf.agent import KnownThreat
from gcs_planner.methods.reports import threat_from_report
from swarm_common.dialect import mavlink
from swarm_common.geo import LatLon
from swarm_common.grid import Cell, GridFrame
from swarm_common.mission import Mission

__all__ = ["Vehicles"]

ML = mavlink()


@dataclass
class _Parts:
    msgs: dict[int, object] = field(default_factory=dict)
    threats: dict[int, object] = field(default_factory=dict)


class Vehicles:
    """Every mission vehicle's link state, scans in the making, scan source and track."""

    def __init__(self, *, mission: Mission, grid: GridFrame, net: Links,
                 log: Callable[[str], None]):
        """One `VehicleLink` per mission UAV, in system-id order; `net` sends (and names
        the links in the log)."""
        self.grid = grid
        self.net = net
        self.log = log
        self.vehicles: dict[int, VehicleLink] = {}
        self._parts: dict[int, dict[int, _Parts]] = {}
        # per UAV, the component that reports its scans and the link it was heard on: scan
        # triggers go there (a payload's camera component, or the autopilot in vehicle-sim)
        self.scan_source: dict[int, tuple[int, int]] = {}
        self.scan_dest: dict[int, object] = {}  # ... and its address on a listening link
        self._told: set[tuple] = set()
        # each vehicle's reported positions, (t, lat, lon, height) as the tlog stores them
        self.tracks: dict[int, list[tuple[float, float, float, float]]] = {}
        for u in sorted(mission.uavs, key=lambda u: u.sysid):
            self.vehicles[u.sysid] = VehicleLink(sysid=u.sysid, mission=mission, log=log,
                                                 end_action=mission.planner.end_action)
            self._parts[u.sysid] = {}

    # ------------------------------------------------------------------ what comes in
    def scan_source_ok(self, src: int, msg, link_id: int, source: object) -> bool:
        """Whether `msg` (from `source` on `link_id`) may go on: False only for a scan or a
        threat of `src` from a second source (reported once). The first scan, or a camera's
        first heartbeat, binds its component, link and address as `src`'s scan source."""
        mtype = msg.get_type()
        scan = mtype in ("SEARCH_SCAN", "SEARCH_THREAT")
        camera = mtype == "HEARTBEAT" and msg.type == ML.MAV_TYPE_CAMERA
        if not (scan or camera):
            return True
        comp = msg.get_srcComponent()
        bound = self.scan_source.get(src)
        if bound is None:
            self._bind_scans(src, comp, link_id, source)
            return True
        here, there = (comp, link_id, source), (*bound, self.scan_dest.get(src))
        if here == there:
            return True
        vehicle_at = self.net.vehicle_where.get(src)
        if vehicle_at == (link_id, source) and vehicle_at != there[1:]:
            # the vehicle itself was bound anew there (restarted, another port): its scans
            # come with it
            self._bind_scans(src, comp, link_id, source)
            return True
        if not scan:
            return True  # another camera's heartbeat: it binds nothing, and goes nowhere
        key = ("scans", src, here)
        if key not in self._told:
            self._told.add(key)
            self.log(f"UAV {src}: {mtype} from a second source, component {comp} on link "
                     f"{self.net.links[link_id].name}{f' from {source}' if source else ''} "
                     f"(its scans come from component {there[0]} on link "
                     f"{self.net.links[there[1]].name}"
                     f"{f' from {there[2]}' if there[2] else ''}): a forger or a second "
                     "payload; ignored")
        return False

    def _bind_scans(self, src: int, comp: int, link_id: int, source: object) -> None:
        self.log(f"UAV {src}: scans from component {comp} on link "
                 f"{self.net.links[link_id].name}; scan triggers go there")
        self.scan_source[src] = (comp, link_id)
        self.scan_dest[src] = source

    def track(self, src: int, msg, now: float) -> None:
        """A GLOBAL_POSITION_INT with a fix, added to `src`'s track."""
        t = round(now * 1e6) / 1e6  # the tlog's microseconds
        self.tracks.setdefault(src, []).append(
            (t, msg.lat * 1e-7, msg.lon * 1e-7, msg.relative_alt / 1000.0))

    def threat_part(self, sysid: int, msg) -> KnownThreat:
        """A SEARCH_THREAT, kept with the parts of its scan; the threat it reports."""
        if not (msg.radius > 0 and math.isfinite(msg.radius)):
            raise ValueError(f"threat radius {msg.radius}")
        t = threat_from_report(self.grid, msg.threat_id, msg.lat, msg.lon, msg.radius)
        self._pending(sysid, msg.scan_seq).threats[msg.threat_id] = t
        return t

    def _pending(self, sysid: int, seq: int) -> _Parts:
        parts = self._parts[sysid]
        if seq not in parts:
            parts[seq] = _Parts()
            for old in [s for s in parts if (seq - s) % 65536 > 16 and s != seq]:
                del parts[old]
        return parts[seq]

    def scan_part(self, sysid: int, msg) -> CompletedScan | None:
        """A SEARCH_SCAN part; the whole scan once every part and threat is in, else None."""
        radius_cells = msg.radius / self.grid.cell_size
        if not (math.isfinite(msg.radius) and 0 < radius_cells <= 127):
            raise ValueError(f"scan radius {msg.radius}")
        if not self.grid.contains((msg.cell_x, msg.cell_y)):
            raise ValueError(f"scan cell ({msg.cell_x}, {msg.cell_y}) outside the grid")
        if not (msg.parts >= 1 and msg.part < msg.parts and msg.det_count <= 40):
            raise ValueError(f"scan part {msg.part}/{msg.parts}, {msg.det_count} detections")
        pending = self._pending(sysid, msg.scan_seq)
        pending.msgs[msg.part] = msg
        if len(pending.msgs) < msg.parts or len(pending.threats) < getattr(msg, "threats", 0):
            return None  # not whole yet: a lost part or threat is asked for again (search.py)
        detections: list[Cell] = []
        for part in pending.msgs.values():
            for dx, dy in zip(part.det_dx[: part.det_count], part.det_dy[: part.det_count],
                              strict=True):
                if dx * dx + dy * dy > radius_cells * radius_cells + 1e-6:
                    raise ValueError(f"detection offset ({dx}, {dy}) beyond the radius")
                cell = (msg.cell_x + dx, msg.cell_y + dy)
                if self.grid.contains(cell):
                    detections.append(cell)
        threats = tuple(pending.threats[k] for k in sorted(pending.threats))
        del self._parts[sysid][msg.scan_seq]
        return CompletedScan(
            seq=msg.scan_seq, cell=(msg.cell_x, msg.cell_y), radius=float(msg.radius),
            detections=tuple(detections), threats=threats)

    # ------------------------------------------------------------------ what goes out
    def trigger_scan(self, sysid: int, identity: int = 0) -> None:
        """DIGICAM_CONTROL shoot, with its command identity (param6), to the component that
        reports this vehicle's scans."""
        v = self.vehicles[sysid]
        comp, link_id = self.scan_source.get(sysid, (v.compid, self.net.vehicle_link.get(sysid)))
        if link_id is not None:
            where = self.net.vehicle_where.get(sysid)
            dest = self.scan_dest.get(sysid, where[1] if where else None)
            self.net.send(link_id, ML.MAVLink_command_long_message(
                sysid, comp, ML.MAV_CMD_DO_DIGICAM_CONTROL, 0, 0, 0, 0, 0, 1, identity, 0),
                dest)

    def request_scan(self, sysid: int) -> bool:
        """Ask the component that reports this vehicle's scans (the autopilot in vehicle-sim,
        a payload's camera component) for its latest scan again: REQUEST_MESSAGE
        SEARCH_SCAN, param2 -1. False while no link to it is known."""
        v = self.vehicles[sysid]
        comp, link_id = self.scan_source.get(sysid, (v.compid, self.net.vehicle_link.get(sysid)))
        if link_id is None:
            return False
        if comp == v.compid:
            v.command_once(ML.MAV_CMD_REQUEST_MESSAGE, ML.MAVLINK_MSG_ID_SEARCH_SCAN, -1)
            return True
        where = self.net.vehicle_where.get(sysid)
        self.net.send(link_id, ML.MAVLink_command_long_message(
            sysid, comp, ML.MAV_CMD_REQUEST_MESSAGE, 0, ML.MAVLINK_MSG_ID_SEARCH_SCAN, -1, 0, 0,
            0, 0, 0), self.scan_dest.get(sysid, where[1] if where else None))
        return True

    def send_outboxes(self) -> None:
        """What each vehicle's link state queued, to where that vehicle is heard."""
        for sysid, v in self.vehicles.items():
            if v.outbox:
                msgs, v.outbox = v.outbox, []
                for msg in msgs:
                    self.net.send_to(sysid, msg)

    def tracks_xy(self) -> dict[int, list[tuple[float, float, float, float]]]:
        """Reported positions in mission-frame metres: (t, x, y, height)."""
        return {s: [(t, *self.grid.xy_of_latlon(LatLon(lat, lon)), alt)
                    for t, lat, lon, alt in pts] for s, pts in self.tracks.items()}
