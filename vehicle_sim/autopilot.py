"""`SimVehicle`: one simulated vehicle's MAVLink behaviour, sans-IO.

Bytes in through `receive(data, now)`, packets out through `outgoing()`, time through
`step(now)` (seconds of simulated time; the vehicle integrates at a fixed internal tick of
`TICK` seconds, however `step` is called, so a run does not depend on the caller's step
size). No sockets, no clock, no global randomness: the sensor draws from
`sensor_rng(seed, sysid)`.

How it works: every tick the vehicle flies (`Vehicle.tick`), checks threat discs and the
scan rule (`sensor.py`), runs ArduCopter's GCS failsafe, and sends what is due (HEARTBEAT
and the telemetry streams, `telemetry.py`). Incoming packets are parsed with one
pymavlink codec per link (`link` tells them apart) and dispatched through the table
`self._handlers`; commands through `self._commands`. Packets addressed to another system
or component are ignored without an answer, as ArduPilot's routing does; unknown commands
get MAV_RESULT_UNSUPPORTED; garbage is counted in `bad_packets` and dropped.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any

from swarm_common.dialect import mavlink, new_codec
from swarm_common.geo import LatLon
from swarm_common.grid import VehicleFrame
from swarm_common.mission import Mission, Uav
from vehicle_sim.params import ParamStore, vehicle_params
from vehicle_sim.sensor import Scan, SearchSensor
from vehicle_sim.targets import from_global_int, from_local_ned
from vehicle_sim.telemetry import STREAMS, Streams, Telemetry
from vehicle_sim.vehicle import Mode, Vehicle
from vehicle_sim.world import World, sensor_rng

__all__ = ["COMPID", "OWN_LINK", "SHARED_LINK", "TICK", "Command", "Incursion", "SimVehicle"]

TICK = 0.05       # seconds of simulated time per internal step
COMPID = 1        # MAV_COMP_ID_AUTOPILOT1
OWN_LINK = "own"        # the vehicle's own link (default)
SHARED_LINK = "shared"  # the link all vehicles share
FORCE_ARM = 2989.0
FORCE_DISARM = 21196.0
INFO, WARNING = 6, 4
_m = mavlink()
ACCEPTED, TEMP_REJECTED, DENIED = (_m.MAV_RESULT_ACCEPTED, _m.MAV_RESULT_TEMPORARILY_REJECTED,
                                   _m.MAV_RESULT_DENIED)
UNSUPPORTED, FAILED = _m.MAV_RESULT_UNSUPPORTED, _m.MAV_RESULT_FAILED


@dataclass(frozen=True)
class Incursion:
    """The vehicle entered threat `threat` (index in truth.threats) at sim time `time`."""

    time: float
    threat: int
    x: float
    y: float


@dataclass(frozen=True)
class Command:
    """COMMAND_LONG or COMMAND_INT, normalised (x, y as sent: floats or ints)."""

    command: int
    p1: float
    p2: float
    p3: float
    p4: float
    x: float
    y: float
    z: float
    frame: int
    src: tuple[int, int]


def _as_int(value: float) -> int | None:
    return int(value) if math.isfinite(value) else None


class SimVehicle:
    """One vehicle: ArduCopter-like autopilot, kinematics and search sensor."""

    def __init__(self, mission: Mission, uav: Uav, world: World, *, seed: int = 1,
                 boot_time: float = 0.0):
        self.mission = mission
        self.uav = uav
        self.sysid = uav.sysid
        self.world = world
        grid = world.grid
        # EKF origin and first home: the launch cell's centre, held as ArduPilot holds a
        # Location (1e-7 degree integers), so GPS_GLOBAL_ORIGIN is the frame's exact origin
        centre = grid.latlon_of_cell(uav.cell)
        self.launch = LatLon(round(centre.lat * 1e7) / 1e7, round(centre.lon * 1e7) / 1e7)
        self.ground_alt = grid.origin_alt
        self.frame = VehicleFrame(grid, self.launch)
        self.params: ParamStore = vehicle_params(mission, uav)
        # the vehicle's own clock is time since boot (as on an autopilot): a fleet that
        # starts at 1.8e9 s behaves exactly like one that starts at 0
        self.vehicle = Vehicle(self.params, boot_time=0.0,
                               ekf_ready_s=mission.vehicle.ekf_ready_s, heading_deg=uav.heading)
        self.boot_time = boot_time
        self.codec = new_codec(self.sysid, COMPID)
        self.telemetry = Telemetry(self.codec, self.vehicle, self.launch, self.ground_alt,
                                   self.sysid)
        self.streams = Streams(0.0)
        self.sensor = SearchSensor(mission, world, sensor_rng(seed, self.sysid))
        self.incursions: list[Incursion] = []
        self.scans: list[Scan] = []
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
        self._handlers: dict[str, Callable[[Any], None]] = {
            "HEARTBEAT": self._on_heartbeat,
            "SET_MODE": self._on_set_mode,
            "COMMAND_LONG": self._on_command_long,
            "COMMAND_INT": self._on_command_int,
            "PARAM_REQUEST_LIST": self._on_param_request_list,
            "PARAM_REQUEST_READ": self._on_param_request_read,
            "PARAM_SET": self._on_param_set,
            "SET_POSITION_TARGET_LOCAL_NED": self._on_position_target_local,
            "SET_POSITION_TARGET_GLOBAL_INT": self._on_position_target_global,
            "REQUEST_DATA_STREAM": self._on_request_data_stream,
            # received and deliberately ignored: acks of our own, other vehicles' reports
            "COMMAND_ACK": _ignore, "SEARCH_SCAN": _ignore, "SEARCH_THREAT": _ignore,
            "SEARCH_MISSION": _ignore, "SEARCH_DECISION": _ignore, "SEARCH_TARGET": _ignore,
            "BAD_DATA": self._on_bad_data,
        }
        self._commands: dict[int, Callable[[Command], int]] = {
            _m.MAV_CMD_DO_SET_MODE: self._cmd_do_set_mode,
            _m.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            _m.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            _m.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda c: self._mode_result(Mode.RTL),
            _m.MAV_CMD_NAV_LAND: lambda c: self._mode_result(Mode.LAND),
            _m.MAV_CMD_NAV_LOITER_UNLIM: lambda c: self._mode_result(Mode.LOITER),
            _m.MAV_CMD_DO_CHANGE_SPEED: self._cmd_change_speed,
            _m.MAV_CMD_DO_DIGICAM_CONTROL: self._cmd_digicam,
            _m.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_message_interval,
            _m.MAV_CMD_GET_MESSAGE_INTERVAL: self._cmd_get_message_interval,
            _m.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            _m.MAV_CMD_GET_HOME_POSITION: self._cmd_get_home_position,
            _m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._cmd_request_capabilities,
        }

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
        try:
            msgs = parser.parse_buffer(data) or []
        except _m.MAVError:
            self.bad_packets += 1
            return
        for msg in msgs:
            handler = self._handlers.get(msg.get_type())
            if handler is not None:
                handler(msg)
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
        cell = self.sensor.tick(x, y, b.alt, v.flying)
        if cell is not None:
            self._scan(cell, t, x, y)

    def _scan(self, cell: tuple[int, int], t: float, x: float, y: float) -> None:
        scan = self.sensor.take(cell, self.boot_time + t)
        self.scans.append(scan)
        ll = self.frame.grid.latlon_of_xy(x, y)
        for msg in self.sensor.messages(self.codec, scan, self.telemetry._ms(t),
                                        int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7))):
            self._send(msg)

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
        if msg is not None and self._alive:
            self._out.append(msg.pack(self.codec))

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

    # ------------------------------------------------------------------ messages
    def _on_bad_data(self, msg: Any) -> None:
        self.bad_packets += 1

    def _on_heartbeat(self, msg: Any) -> None:
        if msg.get_srcSystem() == int(self.params["SYSID_MYGCS"]):
            self._gcs_seen = self._t

    def _on_set_mode(self, msg: Any) -> None:
        if not self._for_me(msg, component=False):
            return
        result = self._set_mode_common(msg.base_mode, msg.custom_mode)
        # ArduPilot acks SET_MODE with a COMMAND_ACK whose command is the message id (11)
        self._ack(_m.MAVLINK_MSG_ID_SET_MODE, result, (msg.get_srcSystem(),
                                                       msg.get_srcComponent()))

    def _set_mode_common(self, base_mode: int, custom_mode: int) -> int:
        if base_mode & _m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return self._mode_result(custom_mode)
        return DENIED

    def _mode_result(self, number: int) -> int:
        return ACCEPTED if self.vehicle.set_mode(number, self._t) else FAILED

    def _on_command_long(self, msg: Any) -> None:
        if not self._for_me(msg):
            return
        frame = _m.MAV_FRAME_GLOBAL_RELATIVE_ALT if msg.command == _m.MAV_CMD_NAV_TAKEOFF \
            else _m.MAV_FRAME_GLOBAL
        self._run(Command(msg.command, msg.param1, msg.param2, msg.param3, msg.param4,
                          msg.param5, msg.param6, msg.param7, frame,
                          (msg.get_srcSystem(), msg.get_srcComponent())))

    def _on_command_int(self, msg: Any) -> None:
        if not self._for_me(msg):
            return
        self._run(Command(msg.command, msg.param1, msg.param2, msg.param3, msg.param4,
                          msg.x, msg.y, msg.z, msg.frame,
                          (msg.get_srcSystem(), msg.get_srcComponent())))

    def _run(self, cmd: Command) -> None:
        handler = self._commands.get(cmd.command)
        result = handler(cmd) if handler is not None else UNSUPPORTED
        self._ack(cmd.command, result, cmd.src)
        for msg in self._after_ack:
            self._send(msg)
        self._after_ack.clear()

    # ------------------------------------------------------------------ commands
    def _cmd_do_set_mode(self, c: Command) -> int:
        base, custom = _as_int(c.p1), _as_int(c.p2)
        if base is None or custom is None:
            return DENIED
        return self._set_mode_common(base, custom)

    def _cmd_arm_disarm(self, c: Command) -> int:
        v = self.vehicle
        if c.p1 == 1.0:
            ok = v.arm(self._t, force=c.p2 == FORCE_ARM)
        elif c.p1 == 0.0:
            ok = v.disarm(self._t, force=c.p2 == FORCE_DISARM)
        else:
            return UNSUPPORTED
        return ACCEPTED if ok else FAILED

    def _cmd_takeoff(self, c: Command) -> int:
        if c.frame != _m.MAV_FRAME_GLOBAL_RELATIVE_ALT:
            return DENIED
        if not math.isfinite(c.z):
            return FAILED
        ok = self.vehicle.takeoff(float(c.z), c.p3 == 0.0, self._t)
        return ACCEPTED if ok else FAILED

    def _cmd_change_speed(self, c: Command) -> int:
        v = self.vehicle
        if not (math.isfinite(c.p2) and c.p2 > 0):
            return DENIED
        kind = {0: "xy", 1: "xy", 2: "up", 3: "down"}.get(_as_int(c.p1) if
                                                         math.isfinite(c.p1) else -1)
        if kind is None:
            return DENIED
        if v.mode not in (Mode.GUIDED, Mode.RTL):
            return FAILED
        v.change_speed(kind, float(c.p2))
        return ACCEPTED

    def _cmd_digicam(self, c: Command) -> int:
        if c.x != 1:
            return ACCEPTED    # zoom, focus and the like: nothing to do
        v = self.vehicle
        b = v.body
        x, y = self.frame.xy_of_local(b.n, b.e)
        cell = self.sensor.cell_in_view(x, y, b.alt, v.flying)
        if cell is None:
            return TEMP_REJECTED
        scan = self.sensor.take(cell, self.boot_time + self._t)
        self.scans.append(scan)
        ll = self.frame.grid.latlon_of_xy(x, y)
        self._after_ack.extend(self.sensor.messages(
            self.codec, scan, self.telemetry._ms(self._t), int(round(ll.lat * 1e7)),
            int(round(ll.lon * 1e7))))
        return ACCEPTED

    def _cmd_set_message_interval(self, c: Command) -> int:
        msgid, us = _as_int(c.p1), _as_int(c.p2)
        if msgid is None or us is None or msgid not in self.telemetry.builders:
            self._text(INFO, f"No ap_message for mavlink id ({msgid})")
            return DENIED
        if us == 0:
            interval = self.streams.default_interval(msgid)
        elif us == -1:
            interval = None
        elif us < 1000:
            interval = 0.001
        else:
            interval = min(us, 60_000_000) // 1000 / 1000.0
        self.streams.set(msgid, interval, self._t)
        return ACCEPTED

    def _cmd_get_message_interval(self, c: Command) -> int:
        msgid = _as_int(c.p1)
        if msgid is None or not 0 <= msgid <= 0xFFFF:  # MESSAGE_INTERVAL.message_id: uint16
            return DENIED
        if msgid not in self.telemetry.builders:
            us = 0
        else:
            interval = self.streams.interval.get(msgid)
            us = -1 if interval is None else int(round(interval * 1e6))
        self._send(self.codec.message_interval_encode(msgid, us))
        return ACCEPTED

    def _cmd_request_message(self, c: Command) -> int:
        msgid = _as_int(c.p1)
        if msgid == _m.MAVLINK_MSG_ID_PARAM_VALUE:
            index = _as_int(c.p2)
            if index is None or not 0 <= index < len(self.params):
                return FAILED
            self._after_ack.append(self._param_value(self.params.specs[index].name))
            return ACCEPTED
        if msgid is None or msgid not in self.telemetry.builders:
            return FAILED
        self._after_ack.append(self.telemetry.build(msgid, self._t))
        return ACCEPTED

    def _cmd_get_home_position(self, c: Command) -> int:
        if not self.vehicle.home_set:
            return FAILED
        self._send(self.telemetry.home_position(self._t))
        return ACCEPTED

    def _cmd_request_capabilities(self, c: Command) -> int:
        self._after_ack.append(self.telemetry.autopilot_version(self._t))
        return ACCEPTED

    # ------------------------------------------------------------------ parameters
    def _param_value(self, name: str) -> Any:
        spec = self.params.spec(name)
        return self.codec.param_value_encode(name.encode(), self.params[name], spec.kind,
                                             len(self.params), self.params.index(name))

    def _on_param_request_list(self, msg: Any) -> None:
        if self._for_me(msg):
            for spec in self.params.specs:
                self._send(self._param_value(spec.name))

    def _on_param_request_read(self, msg: Any) -> None:
        if not self._for_me(msg):
            return
        if msg.param_index >= 0:
            if msg.param_index < len(self.params):
                self._send(self._param_value(self.params.specs[msg.param_index].name))
            return
        name = _param_name(msg.param_id)
        if name in self.params:
            self._send(self._param_value(name))

    def _on_param_set(self, msg: Any) -> None:
        if not self._for_me(msg):
            return
        name = _param_name(msg.param_id)
        result = self.params.set(name, float(msg.param_value))
        if result in ("unknown", "not-a-number"):
            return      # ArduPilot answers neither
        if result == "read-only":
            self._text(WARNING, f"Param write denied ({name})")
        self._send(self._param_value(name))

    # ------------------------------------------------------------------ guided targets
    def _apply(self, intent: Any) -> None:
        v = self.vehicle
        if intent.kind == "position":
            v.guided_position(intent.a, intent.b, intent.c, intent.yaw)
        elif intent.kind == "velocity":
            v.guided_velocity(intent.a, intent.b, intent.c, intent.yaw, self._t)
        else:
            v.guided_stop()

    def _on_position_target_local(self, msg: Any) -> None:
        v = self.vehicle
        if not self._for_me(msg) or v.mode != Mode.GUIDED:
            return
        self._apply(from_local_ned(msg, v.body, v.position_ok(self._t)))

    def _on_position_target_global(self, msg: Any) -> None:
        v = self.vehicle
        if not self._for_me(msg) or v.mode != Mode.GUIDED:
            return
        self._apply(from_global_int(msg, v.body, self.launch, self.ground_alt))

    def _on_request_data_stream(self, msg: Any) -> None:
        if not self._for_me(msg):
            return
        if msg.start_stop == 0:
            rate = 0
        elif msg.start_stop == 1:
            rate = msg.req_message_rate
        else:
            return
        if msg.req_stream_id == 0:
            msgids = [k for ids in STREAMS.values() for k in ids]
        else:
            msgids = list(STREAMS.get(msg.req_stream_id, ()))
        for msgid in msgids:
            self.streams.set(msgid, 1.0 / rate if rate > 0 else None, self._t)


def _ignore(msg: Any) -> None:
    """Messages received and deliberately ignored."""


def _param_name(raw: Any) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]
