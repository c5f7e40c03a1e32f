"""The ground station's core: links in, vehicles and agents in the middle, links out.

Sans-IO and clock-free: `receive(link_id, data, now)` takes bytes that arrived on a link,
`tick(now)` runs everything time-driven, `outgoing()` drains the bytes to send, each tagged
with its link. `now` is the planner's clock; both also take `wall`, the wall clock (default
`now`), and the vehicles' own time comes with their messages: every time-out counts in the
one it means (`protocol/clocks.py`). `gcs_planner.live.run` wires it to sockets and the wall clock,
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

`Runtime` joins its parts, each one job with its inputs passed in (the clock as a function
of the runtime's `now`):

- `links.Links`: codecs, counters, one sequence for what is sent, the vehicles' bindings;
- `dispatch.Dispatch`: the gate: signing, second sources, strangers, other ground stations;
- `vehicles.Vehicles`: per vehicle its `VehicleLink`, scans in parts, scan source, track;
- `search.Search`: the decision rounds;
- `fencing.Fencing`: each vehicle's geofence and the threats it is built from;
- `status.Reporting`: the operator's lines, the decision journal, the status line.

What it routes where is the table in `_dispatch`.
"""

from __future__ import annotations

from collections.abc import Callable

from gcs_planner.live.dispatch import Dispatch
from gcs_planner.live.fencing import FENCE_REPLIES, Fencing
from gcs_planner.live.links import Links
from gcs_planner.live.protocol.clocks import STARTUP_WALL_S
from gcs_planner.live.protocol.vehicle import FINAL, State
from gcs_planner.live.search import Outputs, Search, Slot
from gcs_planner.live.status import Reporting, achieved, outcomes, pace_note, status_line
from gcs_planner.live.vehicles import Vehicles
from gcs_planner.methods.registry import make_agents
from gcs_planner.report.record import MissionRecord
from swarm_common.ardupilot import GCS_COMPID, GCS_SYSID
from swarm_common.dialect import mavlink
from swarm_common.geo import LatLon
from swarm_common.grid import Cell, GridFrame
from swarm_common.mission import Mission

__all__ = ["GCS_COMPID", "GCS_SYSID", "Runtime"]

ML = mavlink()
HINT_AFTER_S = 5.0  # wall seconds before saying which vehicles are still unheard
HINT_EVERY_S = 30.0


# messages taken from any component of a mission vehicle: on a real vehicle the search
# sensor is a payload or companion computer with its own component id
_ANY_COMPONENT = {"STATUSTEXT", "SEARCH_SCAN", "SEARCH_THREAT"}


class Runtime:
    """Every vehicle of one mission, their agents, and the decision loop between them."""

    def __init__(self, mission: Mission, seed: int, *, log: Callable[[str], None],
                 on_traffic: Callable[[float, bytes], None] | None = None,
                 signing_key: bytes | None = None, setup_signing: bool = False,
                 signing_clock: Callable[[], float] | None = None):
        """`signing_key`: sign every packet and drop (and count) unsigned or badly signed
        ones; with `setup_signing` each vehicle is first given the key with SETUP_SIGNING
        (its unsigned heartbeats are then used only to find it until it signs);
        `signing_clock`: Unix time now for the signing timestamps (the edge's wall clock),
        else the runtime's `now`."""
        self.signing_key = signing_key
        self.setup_signing = setup_signing and signing_key is not None
        if mission.truth is not None:
            mission = mission.without_truth()  # the planner never sees the ground truth
        self.mission = mission
        self.seed = seed
        self.log = log
        self.grid = GridFrame(mission.grid, mission.origin)
        self.record = MissionRecord.for_mission(mission, seed)
        self.now = 0.0
        self._started_at: tuple[float, float] = (0.0, 0.0)  # the first tick: planner, wall
        self._hint_at: float | None = None  # when next (wall) to say who is still unheard
        self.wall = 0.0
        self.interrupted: str | None = None
        self.net = Links(clock=self._clock, log=log, on_traffic=on_traffic,
                         signing_key=signing_key, setup_signing=self.setup_signing,
                         signing_clock=signing_clock)
        self.per_vehicle = Vehicles(mission=mission, grid=self.grid, net=self.net, log=log)
        self.dispatch = Dispatch(vehicles=self.vehicles, net=self.net, clock=self._clock,
                                 log=log, heartbeat_timeout=mission.planner.heartbeat_timeout_s,
                                 signing_key=signing_key, setup_signing=self.setup_signing)
        self.reporting = Reporting(mission=mission, seed=seed, vehicles=self.vehicles,
                                   net=self.net, log=log)
        r = self.reporting
        agents = {a.sysid: a for a in make_agents(mission, seed)}
        self.search = Search(mission=mission, grid=self.grid, record=self.record,
                             out=Outputs(fly_to=self._fly_to,
                                         trigger_scan=self.per_vehicle.trigger_scan,
                                         request_scan=self.per_vehicle.request_scan,
                                         journal=r.journal, confirmed=r.confirmed, end=r.end,
                                         log=log))
        for u in sorted(mission.uavs, key=lambda u: u.sysid):
            launch = None if u.home is None else self.grid.xy_of_latlon(
                LatLon(u.home.lat, u.home.lon))
            self.search.add(Slot(sysid=u.sysid, agent=agents[u.sysid],
                                 link=self.vehicles[u.sysid], cell=u.cell, target=u.cell,
                                 home=u.cell, launch_xy=launch))
        p = mission.planner
        self.fencing = Fencing(grid=self.grid, vehicles=self.vehicles, net=self.net, log=log,
                               say=r.say, upload=p.upload_fence, timeout=p.command_timeout_s,
                               retries=p.command_retries)

    def _clock(self) -> float:
        return self.now

    # ------------------------------------------------------------------ the parts' state
    # (links, vehicles, tracks, fences...: see _PARTS_STATE at the end of this module)
    @property
    def on_traffic(self) -> Callable[[float, bytes], None] | None:
        """Told of every packet in and out (the tlog); never of the signing key."""
        return self.net.on_traffic

    @on_traffic.setter
    def on_traffic(self, value: Callable[[float, bytes], None] | None) -> None:
        self.net.on_traffic = value

    # ------------------------------------------------------------------ links
    def add_link(self, ident: int, name: str, datagram: bool = True) -> None:
        """A link; `datagram` for UDP-like links whose every read is whole packets."""
        self.net.add_link(ident, name, datagram)

    def outgoing(self) -> list[tuple[int, bytes]]:
        """(link id, bytes) to send; see `outgoing_addressed` for listening links."""
        return [(k, data) for k, data, _ in self.outgoing_addressed()]

    def outgoing_addressed(self) -> list[tuple[int, bytes, object]]:
        """(link id, bytes, destination): the destination is the address the vehicle's
        traffic comes from on a listening UDP link, None where the link has one peer."""
        return self.net.outgoing_addressed()

    # ------------------------------------------------------------------ receiving
    def receive(self, link_id: int, data: bytes, now: float, source: object = None,
                wall: float | None = None) -> None:
        """Bytes that arrived on a link (from `source`, the sender's address on a listening
        UDP link) at `now` and `wall` (default `now`). Never raises on what the network
        sends."""
        self.now = now
        self.wall = now if wall is None else wall
        self.net.receive(link_id, data, now, source, self._dispatch)

    def _dispatch(self, link_id: int, msg, source: object = None) -> None:
        v = self.dispatch.admit(link_id, msg, source)
        if v is None:
            return
        src = msg.get_srcSystem()
        mtype = msg.get_type()
        if not self.per_vehicle.scan_source_ok(src, msg, link_id, source):
            # a scan from a second source: reported once, counted with the others, ignored
            self.second_sources[src] = self.second_sources.get(src, 0) + 1
            return
        if msg.get_srcComponent() != v.compid and mtype not in _ANY_COMPONENT:
            return  # another component of that vehicle (camera, gimbal ...)
        if mtype == "HEARTBEAT":
            if msg.type == ML.MAV_TYPE_GCS:
                return
            self.net.bind(src, link_id, source)
            self.net.announce(link_id, self.reporting.mission_message, source)
            self.fencing.heard(src, self.now)
        elif mtype == "GLOBAL_POSITION_INT" and (msg.lat or msg.lon):  # 0, 0: no fix yet
            self.per_vehicle.track(src, msg, self.now)
        elif mtype == "SEARCH_SCAN":
            scan = self.per_vehicle.scan_part(src, msg)
            if scan is not None:
                self.search.scan_complete(src, scan)
            return
        elif mtype == "SEARCH_THREAT":
            threat = self.per_vehicle.threat_part(src, msg)
            self.fencing.threat(src, msg, threat, self.now)
            return
        elif mtype in FENCE_REPLIES:
            self.fencing.reply(src, msg, self.now)
            return
        v.handle(msg, self.now, self.wall)

    # ------------------------------------------------------------------ search outputs
    def _fly_to(self, sysid: int, cell: Cell, altitude: float) -> None:
        slot = self.search.slots[sysid]
        north, east = slot.target_local  # the cell's centre (or the launch point) in its frame
        self.vehicles[sysid].fly_to(north, east, -altitude)

    def _trigger_scan(self, sysid: int, identity: int = 0) -> None:
        """DIGICAM_CONTROL shoot to the component that reports this vehicle's scans."""
        self.per_vehicle.trigger_scan(sysid, identity)

    def _request_scan(self, sysid: int) -> bool:
        """Ask again for this vehicle's latest scan; False while no link to it is known."""
        return self.per_vehicle.request_scan(sysid)

    # ------------------------------------------------------------------ time
    def tick(self, now: float, wall: float | None = None) -> None:
        """Everything time-driven, at `now` (the planner's clock) and `wall` (default `now`)."""
        self.now = now
        self.wall = now if wall is None else wall
        self.net.heartbeats(now)  # a cadence in the planner's clock: 1 Hz at the asked pace
        self._waiting_hint(now, self.wall)
        for v in self.vehicles.values():
            v.tick(now, self.wall)
            self.reporting.takeover(v, self.dispatch.other_gcs)
        self.fencing.tick(now)
        if self.interrupted is None:
            self.search.tick(now, self.wall)
        self.per_vehicle.send_outboxes()

    def _waiting_hint(self, now: float, wall: float) -> None:
        """While some vehicle has never been heard: what the planner waits for, where, and
        when it gives up on it (the CONNECTING step's time-out: planner.startup_timeout_s of
        the planner's clock, a vehicle's time being unknown, and at least min(that,
        STARTUP_WALL_S) of wall time; the vehicle is then failed), a few wall seconds in and
        every 30 s after."""
        limit = self.mission.planner.startup_timeout_s
        if self._hint_at is None:
            self._started_at = (now, wall)
            self._hint_at = wall + min(HINT_AFTER_S, limit / 2)
        if wall < self._hint_at:
            return
        self._hint_at = wall + HINT_EVERY_S
        unheard = [s for s, v in sorted(self.vehicles.items())
                   if v.state is State.CONNECTING and v.last_heartbeat is None]
        if not unheard:
            return
        where = ", ".join(link.name for link in self.net.links.values()) or "no link"
        floor = min(limit, STARTUP_WALL_S)
        waited = wall - self._started_at[1]
        ids = ", ".join(map(str, unheard))
        self.log(f"waiting for UAV {ids}: no heartbeat from system id"
                 f"{'s' if len(unheard) > 1 else ''} {ids} on {where} in {waited:.1f} s; "
                 f"{'they are' if len(unheard) > 1 else 'it is'} given up after "
                 f"planner.startup_timeout_s = {limit:g} s of the planner's clock"
                 + (f" ({now - self._started_at[0]:.1f} s so far)"
                    if abs(now - self._started_at[0] - waited) > 0.5 else "")
                 + f" and at least {floor:g} s of wall time")

    def interrupt(self, action: str) -> None:
        """Ctrl-C: every vehicle still up goes to `action` (RTL or LOITER); the search stops."""
        self.interrupted = action
        self.log(f"interrupted: sending every flying vehicle to {action}")
        self.reporting.say(f"interrupted: every vehicle to {action}", ML.MAV_SEVERITY_WARNING)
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
        return outcomes(self.vehicles, self.search)

    @property
    def completed(self) -> bool:
        """Every vehicle completed its search: the only outcome that exits 0."""
        return all(o == "completed" for o in self.outcomes().values())

    # ------------------------------------------------------------------ status
    def status(self, asked: float | None = None) -> str:
        """The round, coverage, targets confirmed and each vehicle's state (and step); with
        `asked` (the speed-up asked for), the vehicles' own pace when they fall behind it."""
        line = status_line(self.mission, self.vehicles, self.search, self.record)
        behind = pace_note(self.vehicles, self.wall, asked)
        return f"{line}  |  {behind}" if behind else line

    def achieved_speedup(self) -> float | None:
        """The vehicles' real-time factor over the run: their own time (`time_boot_ms`)
        against the wall clock, the slowest vehicle's; None before any has shown its time."""
        return achieved(self.vehicles)

    def tracks_xy(self) -> dict[int, list[tuple[float, float, float, float]]]:
        """Reported positions in mission-frame metres: (t, x, y, height)."""
        return self.per_vehicle.tracks_xy()

    def all_safe(self) -> bool:
        """After an interrupt: every vehicle done or shown in its safe mode."""
        return all(v.safe for v in self.vehicles.values())


# The parts' own state under the names the runtime always had: read-only attributes that
# are the part's dicts themselves, so writes land in the part. name: (part, what it is)
_PARTS_STATE = {
    "links": ("net", "Every link by id, with its counters."),
    "vehicle_where": ("net", "Where each vehicle is heard: (link id, address or None)."),
    "vehicle_link": ("net", "The link each vehicle is heard on."),
    "refused_packets": ("net", "Packets dropped for signing (unsigned, badly signed, "
                               "replayed), every link."),
    "vehicles": ("per_vehicle", "Each mission vehicle's link state, by system id."),
    "tracks": ("per_vehicle", "Each vehicle's reported positions, (t, lat, lon, height) as "
                              "the tlog stores them."),
    "scan_source": ("per_vehicle", "Per UAV, the component that reports its scans and the "
                                   "link it was heard on."),
    "scan_dest": ("per_vehicle", "... and its address on a listening link."),
    "signed": ("dispatch", "Vehicles heard signing with our key."),
    "second_sources": ("dispatch", "Per system id, the packets from a second source."),
    "other_gcs": ("dispatch", "Other ground stations heard (system id -> link name)."),
    "threats_seen": ("fencing", "Every threat reported, by id: (lat_e7, lon_e7, radius)."),
    "fences": ("fencing", "Each vehicle's fence upload (none when the mission uploads none)."),
}


def _forward(part: str, name: str, doc: str) -> property:
    return property(lambda self: getattr(getattr(self, part), name), doc=doc)


for _name, (_part, _doc) in _PARTS_STATE.items():
    setattr(Runtime, _name, _forward(_part, _name, _doc))
