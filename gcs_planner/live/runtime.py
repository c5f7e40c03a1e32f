"""The ground station's core: links in, vehicles and agents in the middle, links out.

Sans-IO and clock-free: `receive(link_id, data, now)` takes bytes that arrived on a link,
`tick(now)` runs everything time-driven, `outgoing()` drains the bytes to send, each tagged
with its link. `gcs_planner.live.run` wires it to sockets and the wall clock,
`swarm_loopback.lockstep` to in-memory links and a fake clock. It works on a mission without
ground truth; it knows the world only through what arrives over MAVLink.

Dispatch is by source system id. A mission UAV is bound to the link its heartbeats come
in on (several UAVs may share one link), and on a listening UDP link to the address they
come from: everything for that UAV goes to that address only. A second source for a bound
system id (two vehicles with one id, or a forger) is reported and ignored while the first
is alive; a system id not in the mission is logged once and never commanded; another
ground station heard, or seen commanding our vehicles (its commands on a shared link, or
our vehicle's COMMAND_ACK addressed to it), is reported; garbage and malformed packets are
logged, never raised.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from gcs_planner.live.protocol.fence import FenceUpload, plan_fence
from gcs_planner.live.protocol.vehicle import FINAL, State, VehicleLink
from gcs_planner.live.search import CompletedScan, Outputs, Search, Slot
from gcs_planner.methods.registry import make_agents
from gcs_planner.methods.reports import threat_from_report
from gcs_planner.report.record import MissionRecord
from swarm_common import signing
from swarm_common.ardupilot import GCS_COMPID, GCS_SYSID
from swarm_common.dialect import mavlink, new_codec, reset_parser
from swarm_common.geo import LatLon
from swarm_common.grid import Cell, GridFrame
from swarm_common.mission import METHOD_IDS, Mission

__all__ = ["GCS_COMPID", "GCS_SYSID", "Runtime"]

ML = mavlink()


# messages taken from any component of a mission vehicle: on a real vehicle the search
# sensor is a payload or companion computer with its own component id
_ANY_COMPONENT = {"STATUSTEXT", "SEARCH_SCAN", "SEARCH_THREAT"}
# what another station sends to command a vehicle (seen on a shared link)
_COMMANDING = {"COMMAND_LONG", "COMMAND_INT", "SET_MODE", "SET_POSITION_TARGET_LOCAL_NED",
               "SET_POSITION_TARGET_GLOBAL_INT", "MISSION_ITEM_INT", "MISSION_COUNT"}
# the vehicle's side of a fence upload (gcs_planner/live/protocol/fence.py)
_FENCE_REPLIES = {"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"}


@dataclass
class _Link:
    ident: int
    name: str
    codec: object
    datagram: bool = True
    last_heartbeat: float | None = None
    announced: bool = False
    garbage: int = 0
    # counters for the live view: packets in and out, packets missing by MAVLink sequence
    rx: int = 0
    tx: int = 0
    lost: int = 0
    last_seq: dict[tuple[int, int], int] = field(default_factory=dict)
    refused: int = 0  # packets dropped for signing: unsigned, badly signed or replayed


@dataclass
class _Parts:
    msgs: dict[int, object] = field(default_factory=dict)
    threats: dict[int, object] = field(default_factory=dict)


def _count(link: _Link, msg) -> None:
    """One packet in; a gap in its sender's sequence counts the packets missing (as MAVProxy)."""
    link.rx += 1
    key = (msg.get_srcSystem(), msg.get_srcComponent())
    seq = msg.get_seq()
    last = link.last_seq.get(key)
    if last is not None:
        gap = (seq - last - 1) % 256
        if gap < 128:  # a larger "gap" is a duplicate or a reordering, not a loss
            link.lost += gap
    link.last_seq[key] = seq


class Runtime:
    """Every vehicle of one mission, their agents, and the decision loop between them."""

    def __init__(self, mission: Mission, seed: int, *, log: Callable[[str], None],
                 on_traffic: Callable[[float, bytes], None] | None = None,
                 signing_key: bytes | None = None, setup_signing: bool = False):
        """`signing_key`: sign every packet and drop (and count) unsigned or badly signed
        ones; with `setup_signing` each vehicle is first given the key with SETUP_SIGNING
        (its unsigned heartbeats are then used only to find it until it signs)."""
        self.signing_key = signing_key
        self.setup_signing = setup_signing and signing_key is not None
        self.signed: set[int] = set()  # vehicles heard signing with our key
        self._provisioned_at: dict[int, float] = {}
        self._provision_where: dict[int, tuple[int, object]] = {}  # first heard, per sysid
        if mission.truth is not None:
            mission = mission.without_truth()  # the planner never sees the ground truth
        self.mission = mission
        self.seed = seed
        self.log = log
        self.on_traffic = on_traffic
        self.grid = GridFrame(mission.grid, mission.origin)
        self.record = MissionRecord.for_mission(mission, seed)
        self.links: dict[int, _Link] = {}
        self._out: list[tuple[int, bytes, object]] = []
        # where each vehicle is heard: (link id, source address or None)
        self.vehicle_where: dict[int, tuple[int, object]] = {}
        self.second_sources: dict[int, int] = {}  # sysid -> packets from a second source
        self._told: set[tuple] = set()  # reports given once
        self._seq = 0
        self._unknown: set[int] = set()
        # other ground stations heard (system id -> link name): who may have taken a vehicle
        self.other_gcs: dict[int, str] = {}
        self._takeovers_told: set[int] = set()
        self.vehicles: dict[int, VehicleLink] = {}
        self.vehicle_link: dict[int, int] = {}
        self._parts: dict[int, dict[int, _Parts]] = {}
        # per UAV, the component that reports its scans and the link it was heard on: scan
        # triggers go there (a payload's camera component, or the autopilot in vehicle-sim)
        self.scan_source: dict[int, tuple[int, int]] = {}
        self.scan_dest: dict[int, object] = {}  # ... and its address on a listening link
        self.now = 0.0
        self.interrupted: str | None = None
        # each vehicle's reported positions, (t, lat, lon, height) as the tlog stores them
        self.tracks: dict[int, list[tuple[float, float, float, float]]] = {}
        agents = {a.sysid: a for a in make_agents(mission, seed)}
        self.search = Search(mission=mission, grid=self.grid, record=self.record,
                             out=Outputs(fly_to=self._fly_to, trigger_scan=self._trigger_scan,
                                         request_scan=self._request_scan,
                                         journal=self._journal, confirmed=self._confirmed,
                                         end=self._end, log=log))
        for u in sorted(mission.uavs, key=lambda u: u.sysid):
            v = VehicleLink(sysid=u.sysid, mission=mission, log=log,
                            end_action=mission.planner.end_action)
            self.vehicles[u.sysid] = v
            launch = None if u.home is None else self.grid.xy_of_latlon(
                LatLon(u.home.lat, u.home.lon))
            self.search.add(Slot(sysid=u.sysid, agent=agents[u.sysid], link=v, cell=u.cell,
                                 target=u.cell, home=u.cell, launch_xy=launch))
            self._parts[u.sysid] = {}
        # the plan as each vehicle's geofence (protocol/fence.py), and what was learned
        self.threats_seen: dict[int, tuple[int, int, float]] = {}
        self.fences: dict[int, FenceUpload] = {}
        if mission.planner.upload_fence:
            p = mission.planner
            for sysid, v in self.vehicles.items():
                self.fences[sysid] = FenceUpload(
                    sysid=sysid, compid=v.compid, timeout=p.command_timeout_s,
                    retries=p.command_retries, log=log, on_done=self._fence_done)

    # ------------------------------------------------------------------ links
    def add_link(self, ident: int, name: str, datagram: bool = True) -> None:
        """A link; `datagram` for UDP-like links whose every read is whole packets."""
        self.links[ident] = _Link(ident, name, new_codec(GCS_SYSID, GCS_COMPID), datagram)
        if self.signing_key is not None:
            heartbeat = ML.MAVLINK_MSG_ID_HEARTBEAT

            def accept(mav, msgid, provisioning=self.setup_signing):
                return msgid in signing.ACCEPT_UNSIGNED or (provisioning and msgid == heartbeat)

            signing.enable(self.links[ident].codec, self.signing_key, link_id=ident,
                           now=self.now, accept=accept)

    def _send(self, link_id: int, msg, dest: object = None) -> None:
        link = self.links[link_id]
        signing.touch(link.codec, self.now)
        # one sequence for the ground station whatever the link ("components increment
        # the value for each message sent"), so the tlog, which holds every link, shows
        # no loss in mavloss
        link.codec.seq = self._seq
        data = msg.pack(link.codec)
        self._seq = (self._seq + 1) % 256
        link.tx += 1
        self._out.append((link_id, data, dest))
        if self.on_traffic is not None and msg.get_type() != "SETUP_SIGNING":
            self.on_traffic(self.now, data)  # the key never goes to the log

    def _send_to(self, sysid: int, msg) -> None:
        where = self.vehicle_where.get(sysid)
        if where is not None:
            self._send(where[0], msg, where[1])

    def outgoing(self) -> list[tuple[int, bytes]]:
        """(link id, bytes) to send; see `outgoing_addressed` for listening links."""
        return [(k, data) for k, data, _ in self.outgoing_addressed()]

    def outgoing_addressed(self) -> list[tuple[int, bytes, object]]:
        """(link id, bytes, destination): the destination is the address the vehicle's
        traffic comes from on a listening UDP link, None where the link has one peer."""
        out, self._out = self._out, []
        return out

    def _signing_ok(self, link_id: int, msg, source: object) -> bool:
        """With a key: a vehicle's packet counts only when signed. An unsigned heartbeat (let
        through only while provisioning) finds the vehicle to give the key to."""
        src = msg.get_srcSystem()
        if msg.get_signed():
            if src not in self.signed:
                self.signed.add(src)
                self.log(f"UAV {src}: signing with our key")
            return True
        if msg.get_msgId() in signing.ACCEPT_UNSIGNED:
            return True
        link = self.links[link_id]
        if self.setup_signing and src not in self.signed:
            # the key goes only where this system id was first heard: a second claimant
            # (another address or link) never gets it. Provision over a link you trust.
            where = self._provision_where.setdefault(src, (link_id, source))
            if where != (link_id, source):
                link.refused += 1
                self._tell_once(("provision", src, link_id, source),
                                f"UAV {src}: unsigned packets from a second source on link "
                                f"{link.name}{f' from {source}' if source else ''} while it "
                                "is given the key; that source gets no key")
                return False
            last = self._provisioned_at.get(src)
            if last is None or self.now - last >= 1.0:
                self._provisioned_at[src] = self.now
                self.log(f"UAV {src}: giving it the signing key (SETUP_SIGNING)")
                self._send(link_id, ML.MAVLink_setup_signing_message(
                    src, 0, list(self.signing_key), signing.timestamp_of(self.now)), source)
            return False
        link.refused += 1
        self._tell_once(("unsigned", src), f"UAV {src}: dropping its unsigned packets (signing "
                                           "is on)")
        return False

    def _tell_once(self, key: tuple, line: str) -> None:
        if key not in self._told:
            self._told.add(key)
            self.log(line)

    # ------------------------------------------------------------------ receiving
    def receive(self, link_id: int, data: bytes, now: float, source: object = None) -> None:
        """Bytes that arrived on a link (from `source`, the sender's address on a listening
        UDP link). Never raises on what the network sends."""
        self.now = now
        link = self.links[link_id]
        try:
            msgs = link.codec.parse_buffer(data) or []
        except Exception as exc:  # malformed input must never stop the ground station
            link.garbage += 1
            self._garbage(link, f"undecodable packet ({exc.__class__.__name__}: {exc})")
            msgs = []
        if link.datagram:
            if link.codec.buf_len() > 0:
                link.garbage += 1
                self._garbage(link, f"{link.codec.buf_len()} bytes of a torn packet")
            reset_parser(link.codec)
        for msg in msgs:
            if msg.get_type() == "BAD_DATA" and "signature" in str(getattr(msg, "reason", "")):
                link.refused += 1
                if link.refused <= 3 or link.refused % 100 == 0:
                    self.log(f"link {link.name}: dropped a packet unsigned, badly signed or "
                             f"replayed (#{link.refused})")
                continue
            if msg.get_type() == "BAD_DATA":
                link.garbage += 1
                self._garbage(link, f"{len(msg.get_msgbuf())} bytes of bad data "
                                    f"({getattr(msg, 'reason', '')})")
                continue
            _count(link, msg)
            if self.on_traffic is not None:
                self.on_traffic(now, bytes(msg.get_msgbuf()))
            try:
                self._dispatch(link_id, msg, source)
            except (ValueError, TypeError, KeyError, OverflowError) as exc:
                self.log(f"link {link.name}: malformed {msg.get_type()} from system "
                         f"{msg.get_srcSystem()}: {exc}")

    def _garbage(self, link: _Link, what: str) -> None:
        if link.garbage <= 3 or link.garbage % 100 == 0:
            self.log(f"link {link.name}: ignoring {what} (#{link.garbage})")

    def _dispatch(self, link_id: int, msg, source: object = None) -> None:
        src = msg.get_srcSystem()
        v = self.vehicles.get(src)
        mtype = msg.get_type()
        name = self.links[link_id].name
        if v is None and mtype in _COMMANDING and getattr(msg, "target_system", 0) in \
                self.vehicles:
            self._tell_once(("commands", src, msg.target_system),
                            f"link {name}: system {src} is commanding UAV {msg.target_system}"
                            f" ({mtype}): another ground station")
        if v is not None and self.signing_key is not None and not self._signing_ok(
                link_id, msg, source):
            return
        if v is not None:
            where, bound = (link_id, source), self.vehicle_where.get(src)
            if bound is not None and bound != where and msg.get_srcComponent() == v.compid \
                    and not (
                    mtype == "HEARTBEAT" and msg.type != ML.MAV_TYPE_GCS
                    and v.state is not State.CONNECTING and v.last_heartbeat is not None
                    and self.now - v.last_heartbeat > self.mission.planner.heartbeat_timeout_s):
                self.second_sources[src] = self.second_sources.get(src, 0) + 1
                self._tell_once(("second", src, where),
                                f"UAV {src}: a second source for system id {src} on link "
                                f"{name}{f' from {source}' if source else ''} (it is heard "
                                f"on {self.links[bound[0]].name}"
                                f"{f' from {bound[1]}' if bound[1] else ''}): two vehicles "
                                "with one system id, or a forger; ignored")
                return
            if mtype == "COMMAND_ACK" and msg.target_system not in (0, GCS_SYSID):
                self._tell_once(("acked", src, msg.target_system),
                                f"UAV {src} acknowledged command {msg.command} of system "
                                f"{msg.target_system}: another ground station commands it")
        if mtype == "HEARTBEAT" and msg.type == ML.MAV_TYPE_GCS and src not in self.other_gcs:
            # our own heartbeats never come back to us: any GCS heard is another station
            self.other_gcs[src] = self.links[link_id].name
            if src == GCS_SYSID:
                self.log(f"link {self.links[link_id].name}: another ground station with our "
                         f"system id {GCS_SYSID} is on this link")
        if v is None:
            if src != GCS_SYSID and src not in self._unknown:
                self._unknown.add(src)
                kind = ("another ground station" if mtype == "HEARTBEAT"
                        and msg.type == ML.MAV_TYPE_GCS else "not in the mission")
                self.log(f"link {self.links[link_id].name}: system {src} is {kind}; "
                         "it is never commanded")
            return
        comp = msg.get_srcComponent()
        if mtype == "SEARCH_SCAN" or (mtype == "HEARTBEAT" and msg.type == ML.MAV_TYPE_CAMERA
                                      and src not in self.scan_source):
            if self.scan_source.get(src) != (comp, link_id):
                self.log(f"UAV {src}: scans from component {comp} on link "
                         f"{self.links[link_id].name}; scan triggers go there")
                self.scan_source[src] = (comp, link_id)
                self.scan_dest[src] = source
        if comp != v.compid and mtype not in _ANY_COMPONENT:
            return  # another component of that vehicle (camera, gimbal ...)
        if mtype == "HEARTBEAT":
            if msg.type == ML.MAV_TYPE_GCS:
                return
            if self.vehicle_where.get(src) != (link_id, source):
                if src in self.vehicle_where:
                    self.log(f"UAV {src}: now heard on link {self.links[link_id].name}"
                             + (f" from {source}" if source else ""))
                self.vehicle_link[src] = link_id
                self.vehicle_where[src] = (link_id, source)
            link = self.links[link_id]
            if not link.announced:
                link.announced = True
                self._send(link_id, self._mission_message(), source)
            fence = self.fences.get(src)
            if fence is not None and fence.stored is None and not fence.busy:
                fence.want(plan_fence(self.grid, self.threats_seen), self.now)
        elif mtype == "GLOBAL_POSITION_INT" and (msg.lat or msg.lon):  # 0, 0: no fix yet
            t = round(self.now * 1e6) / 1e6  # the tlog's microseconds
            self.tracks.setdefault(src, []).append(
                (t, msg.lat * 1e-7, msg.lon * 1e-7, msg.relative_alt / 1000.0))
        elif mtype == "SEARCH_SCAN":
            self._on_scan(src, msg)
            return
        elif mtype == "SEARCH_THREAT":
            self._on_threat(src, msg)
            return
        elif mtype in _FENCE_REPLIES:
            fence = self.fences.get(src)
            if fence is not None and msg.target_system in (0, GCS_SYSID):
                fence.handle(msg, self.now)
            return
        v.handle(msg, self.now)

    # ------------------------------------------------------------------ scans
    def _on_threat(self, sysid: int, msg) -> None:
        if not (msg.radius > 0 and math.isfinite(msg.radius)):
            raise ValueError(f"threat radius {msg.radius}")
        t = threat_from_report(self.grid, msg.threat_id, msg.lat, msg.lon, msg.radius)
        self._pending(sysid, msg.scan_seq).threats[msg.threat_id] = t
        if msg.threat_id not in self.threats_seen:
            self.threats_seen[msg.threat_id] = (int(msg.lat), int(msg.lon), float(msg.radius))
            self.log(f"UAV {sysid}: threat {msg.threat_id} at ({t.x:.0f}, {t.y:.0f}) m, "
                     f"radius {t.radius:.0f} m")
            self._say(f"threat at {t.x:.0f},{t.y:.0f} m r {t.radius:.0f} m (UAV {sysid})")
            items = plan_fence(self.grid, self.threats_seen)
            for fence in self.fences.values():
                if fence.stored is not None or fence.busy:
                    fence.want(items, self.now)

    def _pending(self, sysid: int, seq: int) -> _Parts:
        parts = self._parts[sysid]
        if seq not in parts:
            parts[seq] = _Parts()
            for old in [s for s in parts if (seq - s) % 65536 > 16 and s != seq]:
                del parts[old]
        return parts[seq]

    def _on_scan(self, sysid: int, msg) -> None:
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
            return  # not whole yet: a lost part or threat is asked for again (search.py)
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
        self.search.scan_complete(sysid, CompletedScan(
            seq=msg.scan_seq, cell=(msg.cell_x, msg.cell_y), radius=float(msg.radius),
            detections=tuple(detections), threats=threats))

    # ------------------------------------------------------------------ search outputs
    def _fly_to(self, sysid: int, cell: Cell, altitude: float) -> None:
        slot = self.search.slots[sysid]
        north, east = slot.target_local  # the cell's centre (or the launch point) in its frame
        self.vehicles[sysid].fly_to(north, east, -altitude)

    def _trigger_scan(self, sysid: int, identity: int = 0) -> None:
        """DIGICAM_CONTROL shoot, with its command identity (param6), to the component that
        reports this vehicle's scans."""
        v = self.vehicles[sysid]
        comp, link_id = self.scan_source.get(sysid, (v.compid, self.vehicle_link.get(sysid)))
        if link_id is not None:
            where = self.vehicle_where.get(sysid)
            dest = self.scan_dest.get(sysid, where[1] if where else None)
            self._send(link_id, ML.MAVLink_command_long_message(
                sysid, comp, ML.MAV_CMD_DO_DIGICAM_CONTROL, 0, 0, 0, 0, 0, 1, identity, 0),
                dest)

    def _request_scan(self, sysid: int) -> bool:
        """Ask the component that reports this vehicle's scans (the autopilot in vehicle-sim,
        a payload's camera component) for its latest scan again: REQUEST_MESSAGE
        SEARCH_SCAN, param2 -1. False while no link to it is known."""
        v = self.vehicles[sysid]
        comp, link_id = self.scan_source.get(sysid, (v.compid, self.vehicle_link.get(sysid)))
        if link_id is None:
            return False
        if comp == v.compid:
            v.command_once(ML.MAV_CMD_REQUEST_MESSAGE, ML.MAVLINK_MSG_ID_SEARCH_SCAN, -1)
            return True
        where = self.vehicle_where.get(sysid)
        self._send(link_id, ML.MAVLink_command_long_message(
            sysid, comp, ML.MAV_CMD_REQUEST_MESSAGE, 0, ML.MAVLINK_MSG_ID_SEARCH_SCAN, -1, 0, 0,
            0, 0, 0), self.scan_dest.get(sysid, where[1] if where else None))
        return True

    def _journal(self, sysid, batch, step, seq, frm, to, rule, coverage) -> None:
        self.vehicles[sysid].send(ML.MAVLink_search_decision_message(
            sysid, batch % 65536, step, seq % 65536, frm[0], frm[1], to[0], to[1], int(rule),
            float(coverage)))

    def _say(self, text: str, severity: int = ML.MAV_SEVERITY_INFO) -> None:
        """Tell the operator: STATUSTEXT on every link a vehicle was heard on, which is where
        ground stations (and anything relaying those links) show it."""
        msg = ML.MAVLink_statustext_message(severity, ("ACOAPF: " + text).encode()[:50], 0, 0)
        for link_id, dest in sorted(set(self.vehicle_where.values()), key=repr):
            self._send(link_id, msg, dest)

    def _fence_done(self, sysid: int, items) -> None:
        circles = len(items) - 4
        self.log(f"UAV {sysid}: fence stored (search area, {circles} threat circle(s))")
        self._say(f"fence to UAV {sysid}: area + {circles} threats")

    def _confirmed(self, sysid: int, step: int, cell: Cell, p: float) -> None:
        self.log(f"UAV {sysid}: target confirmed at cell {cell} (step {step}, p = {p:.5f})")
        self._say(f"target at cell {cell[0]},{cell[1]} (UAV {sysid})", ML.MAV_SEVERITY_NOTICE)
        self.vehicles[sysid].send(ML.MAVLink_search_target_message(sysid, step, cell[0], cell[1],
                                                                   p))

    def _end(self, sysid: int) -> None:
        self._say(f"UAV {sysid} search over, {self.mission.planner.end_action}")
        self.vehicles[sysid].end_search()

    def _mission_message(self):
        m = self.mission
        return ML.MAVLink_search_mission_message(
            m.fingerprint(), self.seed % 2**32, int(round(m.origin.lat * 1e7)),
            int(round(m.origin.lon * 1e7)), m.grid.cell_size, m.sensor.radius, m.acoapf.d_min,
            m.grid.cols,
            m.grid.rows, m.steps, len(m.uavs), m.case, m.name.encode()[:16],
            METHOD_IDS[m.method])

    # ------------------------------------------------------------------ time
    def tick(self, now: float) -> None:
        self.now = now
        for link in self.links.values():
            if link.last_heartbeat is None or now - link.last_heartbeat >= 1.0:
                link.last_heartbeat = now
                # one to each address our vehicles are heard from (None: the link's peer)
                dests = sorted({w[1] for w in self.vehicle_where.values()
                                if w[0] == link.ident}, key=repr) or [None]
                for dest in dests:
                    self._send(link.ident, ML.MAVLink_heartbeat_message(
                        ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, ML.MAV_STATE_ACTIVE,
                        3), dest)
        for v in self.vehicles.values():
            v.tick(now)
            if v.taken_over and v.sysid not in self._takeovers_told:
                self._takeovers_told.add(v.sysid)
                others = ", ".join(f"system {s} on {name}" for s, name in
                                   sorted(self.other_gcs.items()))
                self.log(f"UAV {v.sysid}: taken over ({v.taken_over}); "
                         + (f"other ground stations heard: {others}" if others else
                            "no other ground station heard: its pilot or a failsafe"))
        for sysid, fence in self.fences.items():
            fence.tick(now)
            if fence.outbox:
                msgs, fence.outbox = fence.outbox, []
                if not self.vehicles[sysid].taken_over:  # never commanded again
                    for msg in msgs:
                        self._send_to(sysid, msg)
        if self.interrupted is None:
            self.search.tick(now)
        for sysid, v in self.vehicles.items():
            if v.outbox:
                msgs, v.outbox = v.outbox, []
                for msg in msgs:
                    self._send_to(sysid, msg)

    def interrupt(self, action: str) -> None:
        """Ctrl-C: every vehicle still up goes to `action` (RTL or LOITER); the search stops."""
        self.interrupted = action
        self.log(f"interrupted: sending every flying vehicle to {action}")
        self._say(f"interrupted: every vehicle to {action}", ML.MAV_SEVERITY_WARNING)
        for v in self.vehicles.values():
            if v.state not in FINAL:
                v.end_search(action)

    @property
    def finished(self) -> bool:
        return all(v.state in FINAL for v in self.vehicles.values())

    def outcomes(self) -> dict[int, str]:
        """Each vehicle's end: 'completed' (its search done, landed and disarmed, or
        LOITER as asked), else its state ('lost', 'failed', 'taken-over', or where it
        stood when the run stopped)."""
        out = {}
        for sysid, v in self.vehicles.items():
            done = self.search.slots[sysid].done and v.state is State.DONE
            out[sysid] = "completed" if done else v.state.value
        return out

    @property
    def refused_packets(self) -> int:
        """Packets dropped for signing (unsigned, badly signed, replayed), every link."""
        return sum(link.refused for link in self.links.values())

    @property
    def completed(self) -> bool:
        """Every vehicle completed its search: the only outcome that exits 0."""
        return all(o == "completed" for o in self.outcomes().values())

    # ------------------------------------------------------------------ status
    def status(self) -> str:
        parts = []
        for sysid, v in self.vehicles.items():
            slot = self.search.slots[sysid]
            parts.append(f"{sysid}:{v.state.value}" + (f"@{slot.step}" if slot.step else ""))
        confirmed = {c for _, _, c in self.record.confirmations}
        return (f"round {self.search.round_step}/{self.mission.steps}  coverage "
                f"{100 * self.search.coverage():5.1f} %  confirmed {len(confirmed)}  |  "
                + " ".join(parts))

    def tracks_xy(self) -> dict[int, list[tuple[float, float, float, float]]]:
        """Reported positions in mission-frame metres: (t, x, y, height)."""
        from swarm_common.geo import LatLon

        return {s: [(t, *self.grid.xy_of_latlon(LatLon(lat, lon)), alt)
                    for t, lat, lon, alt in pts] for s, pts in self.tracks.items()}

    def all_safe(self) -> bool:
        """After an interrupt: every vehicle done or shown in its safe mode."""
        return all(v.safe for v in self.vehicles.values())
