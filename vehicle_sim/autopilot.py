"""`SimVehicle`: one simulated vehicle's MAVLink behaviour, sans-IO.

Bytes in through `receive(data, now)`, packets out through `outgoing()`, time through
`step(now)` (seconds of simulated time; the vehicle integrates at a fixed internal tick of
`TICK` seconds, however `step` is called, so a run does not depend on the caller's step
size). No sockets, no clock, no global randomness: the sensor draws from
`sensor_rng(seed, sysid)`.

How it works: every tick the vehicle flies (`Vehicle.tick`), checks threat discs and the
scan rule (`sensor.py`), runs ArduCopter's GCS failsafe, and sends what is due (HEARTBEAT
and the telemetry streams, `telemetry.py`). Incoming packets are parsed with one
pymavlink codec per link (`link` tells them apart) and dispatched through the tables of
`handlers.MavlinkHandlers`. Packets addressed to another system
or component are ignored without an answer, as ArduPilot's routing does; unknown commands
get MAV_RESULT_UNSUPPORTED; garbage is counted in `bad_packets` and dropped.
"""

from __future__ import annotations

import collections
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any

from swarm_common import signing
from swarm_common.dialect import mavlink, new_codec
from swarm_common.events import lost_step
from swarm_common.geo import LatLon, latlon_to_ne
from swarm_common.grid import VehicleFrame
from swarm_common.mission import Mission, Uav
from swarm_common.signing import timestamp_of
from swarm_common.world import World, sensor_rng
from vehicle_sim.fence import ALT_MAX, CIRCLE, POLYGON
from vehicle_sim.handlers import COMPID, Command, MavlinkHandlers
from vehicle_sim.mission_protocol import MissionHandlers
from vehicle_sim.params import ParamStore, vehicle_params
from vehicle_sim.sensor import Scan, SearchSensor
from vehicle_sim.telemetry import Streams, Telemetry
from vehicle_sim.vehicle import Mode, Vehicle

__all__ = ["COMPID", "OWN_LINK", "SHARED_LINK", "TICK", "Command", "Incursion", "SimVehicle"]

TICK = 0.05       # seconds of simulated time per internal step
OWN_LINK = "own"        # the vehicle's own link (default)
KEPT_SCANS = 16         # scans whose reports are kept to be resent when asked for again
SHARED_LINK = "shared"  # the link all vehicles share
INFO, WARNING, CRITICAL = 6, 4, 2
_m = mavlink()


@dataclass(frozen=True)
class Incursion:
    """The vehicle entered threat `threat` (index in truth.threats) at sim time `time`."""

    time: float
    threat: int
    x: float
    y: float


class SimVehicle(MissionHandlers, MavlinkHandlers):
    """One vehicle: ArduCopter-like autopilot, kinematics and search sensor."""

    def __init__(self, mission: Mission, uav: Uav, world: World, *, seed: int = 1,
                 boot_time: float = 0.0, signing_key: bytes | None = None,
                 builtin_sensor: bool = True,
                 signing_clock: Callable[[], float] | None = None):
        """`builtin_sensor` False: no search sensor of its own, as ArduCopter (the scans then
        come from a payload, `vehicle_sim.payload`; DIGICAM_CONTROL is ACCEPTED and does
        nothing, REQUEST_MESSAGE(SEARCH_SCAN) FAILED). `signing_clock`: the Unix time now
        (the wall clock, given by the edge) for the signing timestamps, as ArduPilot takes
        them from GPS time; without it the vehicle's own time (`boot_time` + time since
        boot), which is Unix time only when `boot_time` is."""
        self.mission = mission
        self.builtin_sensor = builtin_sensor
        self.uav = uav
        self.sysid = uav.sysid
        self.world = world
        grid = world.grid
        # first home: the launch cell's centre, held as ArduPilot holds a Location (1e-7
        # degree integers); the EKF origin is that point too unless the mission says
        # otherwise, so GPS_GLOBAL_ORIGIN is the frame's exact origin
        # (or the mission's geodetic home of this UAV, inside that cell)
        centre = (LatLon(uav.home.lat, uav.home.lon) if uav.home is not None
                  else grid.latlon_of_cell(uav.cell))
        self.launch = LatLon(round(centre.lat * 1e7) / 1e7, round(centre.lon * 1e7) / 1e7)
        self.ground_alt = grid.origin_alt
        if mission.vehicle.ekf_origin == "mission":  # one origin for the fleet
            o = mission.origin
            self.origin = LatLon(round(o.lat * 1e7) / 1e7, round(o.lon * 1e7) / 1e7)
        else:
            self.origin = self.launch
        self.frame = VehicleFrame(grid, self.origin)
        self.params: ParamStore = vehicle_params(mission, uav)
        # the vehicle's own clock is time since boot (as on an autopilot): a fleet that
        # starts at 1.8e9 s behaves exactly like one that starts at 0
        self.vehicle = Vehicle(self.params, boot_time=0.0,
                               ekf_ready_s=mission.vehicle.ekf_ready_s, heading_deg=uav.heading,
                               arm_ready_s=mission.vehicle.arm_ready_s)
        self.boot_time = boot_time
        self.codec = new_codec(self.sysid, COMPID)
        self.vehicle.place(*latlon_to_ne(self.origin, self.launch))
        self.telemetry = Telemetry(self.codec, self.vehicle, self.origin, self.ground_alt,
                                   self.sysid)
        self.telemetry.epoch = boot_time
        self.streams = Streams(0.0)
        self.sensor = SearchSensor(mission, world, sensor_rng(seed, self.sysid))
        if uav.home is not None:
            self.sensor.launch_at(uav.cell, *grid.xy_of_latlon(self.launch))
        self.incursions: list[Incursion] = []
        self.scans: list[Scan] = []
        # the reports of the last KEPT_SCANS scans by scan_seq, to resend the same scan when
        # it is asked for again (a lost datagram must not cost a new sensor draw)
        self.kept_scans: collections.OrderedDict[int, list[Any]] = collections.OrderedDict()
        self.shots: dict[tuple[int, int], tuple[int, int]] = {}  # source -> (identity, seq)
        self.bad_packets = 0
        self.destroyed = False
        self._alive = True
        self._parsers: dict[Hashable, Any] = {}
        self._out: list[bytes] = []
        self._after_ack: list[Any] = []
        self._k = 0
        self._t = 0.0          # seconds since boot at the last tick
        self._booted = False
        self._ekf_announced = False
        self._gcs_seen: float | None = None
        self._inside: tuple[int, ...] = ()
        self._last_pose: tuple[float, float, float, bool] | None = None
        self._handlers, self._commands = self._tables()
        # MAVLink 2 signing (swarm_common.signing): off until a key is set, by the caller
        # (a vehicle provisioned before) or by SETUP_SIGNING
        self.signing_key: bytes | None = None
        self.refused_unsigned = 0  # packets refused: unsigned, badly signed or replayed
        self.signing_clock = signing_clock
        if signing_key is not None:
            self._set_signing(signing_key, timestamp_of(self._signing_time()))
        # a `lost` event of the mission: silent for good on the first position target after
        # its scan of the step before (it never reaches that step's cell)
        self._lost_at = lost_step(mission.events, self.sysid)
        self._mission_init()   # missions, fences, rally points (mission_protocol.py)
        more_handlers, more_commands = self._mission_tables()
        self._handlers.update(more_handlers)
        self._commands.update(more_commands)
        self.fence_breaches = 0
        self.telemetry.fence_status = lambda: (int(self.params["FENCE_TYPE"]) != 0,
                                               bool(self.params["FENCE_ENABLE"]),
                                               self.fence_breaches != 0)

    # ------------------------------------------------------------------ public API
    @property
    def alive(self) -> bool:
        """False once killed or destroyed: the vehicle never speaks or listens again."""
        return self._alive

    @property
    def mode(self) -> Mode:
        return self.vehicle.mode

    @property
    def armed(self) -> bool:
        return self.vehicle.armed

    @property
    def position_ned(self) -> tuple[float, float, float]:
        """Local NED position (metres from this vehicle's EKF origin, its launch point)."""
        b = self.vehicle.body
        return b.n, b.e, b.d

    @property
    def position_xy(self) -> tuple[float, float]:
        """Mission-frame (x east, y north) metres of the vehicle's actual position."""
        b = self.vehicle.body
        return self.frame.xy_of_local(b.n, b.e)

    @property
    def ekf_ready(self) -> bool:
        """The EKF has a horizontal position (and the origin and home are set)."""
        return self.vehicle.position_ok(self._t)

    @property
    def time(self) -> float:
        """Sim time of the last internal tick."""
        return self.boot_time + self._t

    @property
    def gcs_watched(self) -> tuple[float, float] | None:
        """(sim time its ground station's heartbeat was last heard, FS_GCS_TIMEOUT) while its
        GCS failsafe watches one (FS_GCS_ENABLE on, a GCS heard); else None. The runner
        keeps the clock from running far past a silent GCS with it (`server.Runner`)."""
        if not self._alive or self._gcs_seen is None or not int(self.params["FS_GCS_ENABLE"]):
            return None
        return self.boot_time + self._gcs_seen, float(self.params["FS_GCS_TIMEOUT"])

    def kill(self) -> None:
        """Fall silent for good (a lost vehicle); anything not yet drained is dropped."""
        self._alive = False
        self._out.clear()

    def outgoing(self) -> list[bytes]:
        """The MAVLink packets produced since the last call, oldest first."""
        out, self._out = self._out, []
        return out

    def step(self, now: float) -> None:
        """Advance physics, timers and telemetry to sim time `now`."""
        while self._alive:
            since_boot = self._k * TICK
            if self.boot_time + since_boot > now + 1e-6:
                return
            self._tick(since_boot)
            self._k += 1

    def receive(self, data: bytes, now: float, link: Hashable = OWN_LINK) -> None:
        """Bytes arriving at sim time `now` on link `link` (each link has its own parser)."""
        if not self._alive:
            return
        self.step(now)
        if not self._booted or not self._alive:
            return
        parser = self._parsers.get(link)
        if parser is None:
            parser = self._parsers[link] = new_codec(self.sysid, COMPID)
            if self.signing_key is not None:
                signing.enable(parser, self.signing_key, link_id=0, now=0.0)
        if self.signing_key is not None:
            # the link's timestamp is the vehicle's (ArduPilot moves every channel's with GPS
            # time): a new stream is taken only if at most a minute behind it
            parser.signing.timestamp = max(parser.signing.timestamp,
                                           self.codec.signing.timestamp,
                                           timestamp_of(self._signing_time()))
        try:
            msgs = parser.parse_buffer(data) or []
        except _m.MAVError:
            self.bad_packets += 1
            return
        for msg in msgs:
            mtype = msg.get_type()
            handler = self._handlers.get(mtype)
            if handler is not None:
                handler(msg)
            if (self._lost_at is not None and self.sensor.seq >= self._lost_at
                    and mtype.startswith("SET_POSITION_TARGET")
                    and msg.target_system == self.sysid):
                self.kill()  # the mission's `lost` event
            if not self._alive:
                return

    # ------------------------------------------------------------------ ticking
    def _tick(self, t: float) -> None:
        """One internal tick at `t` seconds since boot."""
        self._t = t
        v = self.vehicle
        if not self._booted:
            self._booted = True
            self._text(INFO, "vehicle-sim 0.1.0 (ArduCopter-like)")
            self._text(INFO, "Frame: QUAD/X")
        if not self._ekf_announced and v.position_ok(t):
            self._ekf_ready(t)
        v.tick(t, TICK)
        b = v.body
        pose = (b.n, b.e, b.d, v.flying)
        if pose != self._last_pose:
            self._last_pose = pose
            self._check_world(t)
            if not self._alive:
                return
        self._failsafe_check(t)
        self._fence_check(t)
        self._mission_tick(t)
        self._flush_texts()
        if v.mode_changed:
            v.mode_changed = False
            self._send(self.telemetry.heartbeat(t))
        if v.home_changed:
            v.home_changed = False
            self._send(self.telemetry.home_position(t))
        for msgid in self.streams.due(t):
            msg = self.telemetry.build(msgid, t)
            if msg is not None:
                self._send(msg)

    def _ekf_ready(self, t: float) -> None:
        v = self.vehicle
        self._ekf_announced = True
        v.home_set = True
        v.home = (v.body.n, v.body.e)
        self._text(INFO, "EKF3 IMU0 origin set")
        self._text(INFO, "EKF3 IMU0 is using GPS")
        self._send(self.telemetry.gps_global_origin(t))
        self._send(self.telemetry.home_position(t))

    def _check_world(self, t: float) -> None:
        """Threat discs and the scan rule at the vehicle's actual position."""
        v = self.vehicle
        b = v.body
        if not v.flying and b.on_ground:
            self._inside = ()
            self.sensor.tick(0.0, 0.0, 0.0, False)
            return
        x, y = self.frame.xy_of_local(b.n, b.e)
        inside = self.world.threats_at(x, y)
        if inside != self._inside:
            for k in inside:
                if k not in self._inside:
                    self.incursions.append(Incursion(time=self.boot_time + t, threat=k,
                                                     x=x, y=y))
                    if self.mission.truth is not None and self.mission.truth.lethal:
                        self.destroyed = True
                        self._alive = False
                        return
            self._inside = inside
        cell = self.sensor.tick(x, y, b.alt, v.flying) if self.builtin_sensor else None
        if cell is not None:
            self._scan(cell, t, x, y)

    def _scan(self, cell: tuple[int, int], t: float, x: float, y: float) -> None:
        scan = self.sensor.take(cell, self.boot_time + t)
        self.scans.append(scan)
        for msg in self._scan_reports(scan, t, x, y):
            self._send(msg)

    def _scan_reports(self, scan: Scan, t: float, x: float, y: float) -> list[Any]:
        """The scan's SEARCH_THREAT / SEARCH_SCAN messages, kept to be resent on request."""
        ll = self.frame.grid.latlon_of_xy(x, y)
        msgs = self.sensor.messages(self.codec, scan, self.telemetry._ms(t),
                                    int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7)))
        self.kept_scans[scan.seq & 0xFFFF] = msgs
        while len(self.kept_scans) > KEPT_SCANS:
            self.kept_scans.popitem(last=False)
        return msgs

    def _failsafe_check(self, t: float) -> None:
        """ArduCopter's `failsafe_gcs_check`: only once a GCS has been heard."""
        v = self.vehicle
        action = int(self.params["FS_GCS_ENABLE"])
        if action == 0 or self._gcs_seen is None:
            return
        elapsed = t - self._gcs_seen
        timeout = self.params["FS_GCS_TIMEOUT"]
        if elapsed < timeout and v.failsafe_gcs:
            v.failsafe_gcs = False
            self._text(WARNING, "GCS Failsafe Cleared")
        elif elapsed > timeout and not v.failsafe_gcs:
            v.failsafe_gcs = True
            self._failsafe_on(action, t)

    def _fence_check(self, t: float) -> None:
        """ArduCopter's `Copter::fence_check`: with FENCE_ENABLE, a new breach of a FENCE_TYPE
        fence while armed and flying takes FENCE_ACTION (0 report only, 1 RTL or LAND,
        2 LAND, 3 and 5 SmartRTL (not simulated) or RTL or LAND, 4 BRAKE or LAND); landed,
        the vehicle disarms. A breach clears once the vehicle is back inside."""
        v = self.vehicle
        p = self.params
        if not p["FENCE_ENABLE"]:
            self.fence_breaches = 0
            return
        b = v.body
        now = self.fence.breaches(int(p["FENCE_TYPE"]), b.n, b.e, b.alt, v.home,
                                  p["FENCE_ALT_MAX"], p["FENCE_RADIUS"])
        new = now & ~self.fence_breaches
        self.fence_breaches = now
        if not new or not v.armed:
            return
        names = [name for bit, name in ((ALT_MAX, "Max alt"), (CIRCLE, "Circle"),
                                         (POLYGON, "Polygon")) if new & bit]
        self._text(CRITICAL, f"{', '.join(names)} fence breached")
        action = int(p["FENCE_ACTION"])
        if action == 0:
            return
        if v.landed:
            v.disarm(t, by_gcs=False)
            return
        if action == 2:
            v.set_mode(Mode.LAND, t)
        elif action == 4:
            if not v.set_mode(Mode.BRAKE, t):
                v.set_mode(Mode.LAND, t)
        elif not v.set_mode(Mode.RTL, t):
            v.set_mode(Mode.LAND, t)
        self._flush_texts()

    def _failsafe_on(self, action: int, t: float) -> None:
        v = self.vehicle
        if not v.armed:
            self._text(WARNING, "GCS Failsafe")
            return
        if v.landed:
            v.disarm(t, by_gcs=False)
            self._flush_texts()
            self._text(WARNING, "GCS Failsafe - Disarming")
            return
        self._text(WARNING, "GCS Failsafe")
        if action in (3, 4):                      # SmartRTL is not simulated
            v.set_mode(21, t, failsafe=True)      # "No such mode 21", as a build without it
            fallback = "RTL" if action == 3 else "Land"
            self._flush_texts()
            self._text(WARNING, f"SmartRTL Unavailable, Using {fallback} Mode")
            if action == 4:
                v.set_mode(Mode.LAND, t, failsafe=True)
                return
        elif action == 5:
            v.set_mode(Mode.LAND, t, failsafe=True)
            return
        elif action == 7:
            if v.set_mode(Mode.BRAKE, t, failsafe=True):
                return
            v.set_mode(Mode.LAND, t, failsafe=True)
            return
        if not v.set_mode(Mode.RTL, t, failsafe=True):
            v.set_mode(Mode.LAND, t, failsafe=True)

    # ------------------------------------------------------------------ sending
    def _send(self, msg: Any) -> None:
        """Queue one packet. `msg.pack` leaves the codec's sequence number alone, so it is
        advanced here, packet by packet, as `MAVLink.send` would: a vehicle speaks on one
        link, so this is that link's sequence and a GCS (MAVProxy `link`, mavloss) sees no
        loss on a clean link."""
        if msg is not None and self._alive:
            if self.signing_key is not None:
                signing.touch(self.codec, self._signing_time())
                # never behind a timestamp it accepted (each link's parser keeps the latest):
                # MAVLink's rule, and ArduPilot's, whose channel signs with what it receives
                for parser in self._parsers.values():
                    if parser.signing.timestamp > self.codec.signing.timestamp:
                        self.codec.signing.timestamp = parser.signing.timestamp
            self._out.append(msg.pack(self.codec))
            self.codec.seq = (self.codec.seq + 1) % 256

    def _signing_time(self) -> float:
        """Unix time for the signing timestamps: the clock given, else the vehicle's own."""
        if self.signing_clock is not None:
            return self.signing_clock()
        return self.boot_time + self._t

    def _set_signing(self, key: bytes | None, timestamp: int) -> None:
        """Sign everything sent, refuse unsigned input but RADIO_STATUS / RADIO (ArduPilot);
        None (an all-zero key) turns signing off."""
        self.signing_key = key
        for codec in (self.codec, *self._parsers.values()):
            if key is None:
                signing.disable(codec)
            else:
                signing.enable(codec, key, link_id=0, now=0.0)
                codec.signing.timestamp = max(codec.signing.timestamp, timestamp)

    def _text(self, severity: int, text: str) -> None:
        self._send(self.codec.statustext_encode(severity, text.encode()[:50]))

    def _flush_texts(self) -> None:
        texts = self.vehicle.texts
        if texts:
            for severity, text in texts:
                self._text(severity, text)
            texts.clear()

    def _ack(self, command: int, result: int, src: tuple[int, int]) -> None:
        self._flush_texts()
        self._send(self.codec.command_ack_encode(command, result, 0, 0, src[0], src[1]))

    def _for_me(self, msg: Any, component: bool = True) -> bool:
        if msg.target_system not in (0, self.sysid):
            return False
        return not component or msg.target_component in (0, COMPID)
