"""MAVLink messages and commands -> vehicle behaviour: `SimVehicle`'s handlers.

Mixed into `vehicle_sim.autopilot.SimVehicle` (which owns the state they use: `vehicle`,
`params`, `streams`, `telemetry`, `sensor`, `frame`, `codec`, `_t`, `_send`, `_ack`, ...);
kept apart because they change with the protocol, the rest with the simulation.

The dispatch is two tables, `_tables()`: message type -> handler, with the types received
and ignored on purpose listed too, and MAV_CMD -> handler returning the MAV_RESULT for the
COMMAND_ACK. Each handler follows what ArduCopter does with that message (see the
references in docs/vehicle-sim.md): what it answers, what it refuses, what it ignores.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from swarm_common.dialect import mavlink
from swarm_common.geo import LatLon
from swarm_common.grid import VehicleFrame
from vehicle_sim.params import ParamStore
from vehicle_sim.sensor import Scan, SearchSensor
from vehicle_sim.targets import Intent, from_global_int, from_local_ned
from vehicle_sim.telemetry import STREAM_ALL, STREAMS, Streams, Telemetry
from vehicle_sim.vehicle import Mode, Vehicle

__all__ = ["COMPID", "Command", "MavlinkHandlers"]

COMPID = 1        # MAV_COMP_ID_AUTOPILOT1
FORCE_ARM = 2989.0
FORCE_DISARM = 21196.0
SIGNING_MINUTE = 60 * 100_000  # a minute in signing timestamp units (10 us)
INFO, WARNING = 6, 4
_m = mavlink()
ACCEPTED, TEMP_REJECTED, DENIED = (_m.MAV_RESULT_ACCEPTED, _m.MAV_RESULT_TEMPORARILY_REJECTED,
                                   _m.MAV_RESULT_DENIED)
UNSUPPORTED, FAILED = _m.MAV_RESULT_UNSUPPORTED, _m.MAV_RESULT_FAILED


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


MessageHandler = Callable[[Any], None]
CommandHandler = Callable[[Command], int]


class MavlinkHandlers:
    """Handlers of incoming MAVLink; see the module docstring for what they rely on."""

    # provided by SimVehicle
    sysid: int
    vehicle: Vehicle
    params: ParamStore
    streams: Streams
    telemetry: Telemetry
    sensor: SearchSensor
    frame: VehicleFrame
    codec: Any
    launch: LatLon
    origin: LatLon
    ground_alt: float
    scans: list[Scan]
    builtin_sensor: bool
    signing_key: bytes | None
    refused_unsigned: int
    _set_signing: Callable[[bytes | None, int], None]
    kept_scans: Any  # OrderedDict scan_seq -> report messages
    shots: dict[tuple[int, int], tuple[int, int]]
    _scan_reports: Callable[..., list[Any]]
    bad_packets: int
    boot_time: float
    _t: float
    _gcs_seen: float | None
    _after_ack: list[Any]
    _send: Callable[[Any], None]
    _text: Callable[[int, str], None]
    _ack: Callable[[int, int, tuple[int, int]], None]
    _for_me: Callable[..., bool]

    def _tables(self) -> tuple[dict[str, MessageHandler], dict[int, CommandHandler]]:
        """The dispatch tables: message type -> handler, MAV_CMD -> handler."""
        messages: dict[str, MessageHandler] = {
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
            "SETUP_SIGNING": self._on_setup_signing,
        }
        commands: dict[int, CommandHandler] = {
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
        return messages, commands

    # ------------------------------------------------------------------ messages
    def _on_bad_data(self, msg: Any) -> None:
        self.bad_packets += 1
        if "signature" in str(getattr(msg, "reason", "")):
            self.refused_unsigned += 1

    def _on_setup_signing(self, msg: Any) -> None:
        """SETUP_SIGNING: the key and initial timestamp, kept and used at once on every link;
        an all-zero key and timestamp turns signing off. Once signing is on, only a packet
        signed with the current key gets here (the parser refuses the rest). As ArduPilot
        (`GCS_MAVLINK::load_signing_key`, measured on SITL) it signs from a minute past the
        initial timestamp: a key's last saved timestamp plus a minute, so nothing signed
        before can be replayed to it."""
        if not self._for_me(msg):
            return
        key = bytes(msg.secret_key)
        if not any(key) and msg.initial_timestamp == 0:
            self._set_signing(None, 0)
            return
        self._set_signing(key, int(msg.initial_timestamp) + SIGNING_MINUTE)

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
        # ArduCopter's handle_MAV_CMD_DO_CHANGE_SPEED: param1 > 2.9 descent, > 1.9 climb,
        # anything else horizontal; a speed that is not positive (-1: no change) FAILED
        v = self.vehicle
        if not (math.isfinite(c.p2) and c.p2 > 0):
            return FAILED
        p1 = c.p1 if math.isfinite(c.p1) else 0.0
        kind = "down" if p1 > 2.9 else "up" if p1 > 1.9 else "xy"
        if v.mode not in (Mode.GUIDED, Mode.RTL):
            return FAILED
        v.change_speed(kind, float(c.p2))
        return ACCEPTED

    def _cmd_digicam(self, c: Command) -> int:
        """Shoot (param5 = 1). param6 is MAVLink's command identity: a shot asked for again
        with the same non-zero identity by the same station is taken once, and its scan
        resent (same scan_seq, same detections), not drawn anew; 0 shoots every time."""
        if c.x != 1 or not self.builtin_sensor:
            return ACCEPTED    # zoom, focus and the like, or no camera: nothing to do
        identity = _as_int(c.y) if math.isfinite(c.y) else None
        if identity:
            last = self.shots.get(c.src)
            if last is not None and last[0] == identity and last[1] in self.kept_scans:
                self._after_ack.extend(self.kept_scans[last[1]])
                return ACCEPTED
        v = self.vehicle
        b = v.body
        x, y = self.frame.xy_of_local(b.n, b.e)
        cell = self.sensor.cell_in_view(x, y, b.alt, v.flying)
        if cell is None:
            return TEMP_REJECTED
        scan = self.sensor.take(cell, self.boot_time + self._t)
        self.scans.append(scan)
        self._after_ack.extend(self._scan_reports(scan, self._t, x, y))
        if identity:
            self.shots[c.src] = (identity, scan.seq & 0xFFFF)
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
        if msgid == _m.MAVLINK_MSG_ID_SEARCH_SCAN:  # param2: a scan_seq, or -1 the latest
            seq = _as_int(c.p2)
            if seq == -1 and self.kept_scans:
                seq = next(reversed(self.kept_scans))
            if seq not in self.kept_scans:
                return FAILED
            self._after_ack.extend(self.kept_scans[seq])
            return ACCEPTED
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
    def _apply(self, intent: Intent) -> None:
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
        self._apply(from_global_int(msg, v.body, self.origin, self.ground_alt))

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
            msgids = list(STREAM_ALL)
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
