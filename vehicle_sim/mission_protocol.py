"""The MAVLink mission protocol (MISSION, FENCE, RALLY), guided goto messages and MAVFTP.

Mixed into `SimVehicle` beside `handlers.MavlinkHandlers`, after ArduPilot's
`MissionItemProtocol` (`GCS_MAVLink/MissionItemProtocol*.cpp`) and
`GCS_MAVLINK_Copter::handle_command_int_do_reposition` / `handle_guided_request`:

- upload: MISSION_COUNT -> MISSION_REQUEST (as ArduPilot asks) for each item in turn ->
  MISSION_ITEM_INT
  (or MISSION_ITEM) -> MISSION_ACK. A request is re-sent after a second without the item
  asked for, the upload is cancelled after 8 s of silence (MAV_MISSION_OPERATION_CANCELLED),
  an item out of turn (a duplicate) is answered MAV_MISSION_INVALID_SEQUENCE and the upload
  goes on, and an item ArduPilot would refuse (command, frame, coordinates) ends the upload
  with that error. A new MISSION_COUNT from the uploader starts it again; from anyone else
  (or an item from anyone else) it is answered MAV_MISSION_DENIED while one is under way.
  What was stored stays until an upload completes: the new list replaces it whole
  (ArduPilot writes mission items to storage as they arrive; a failed upload there can leave
  a partial mission);
- download: MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT (or
  MISSION_REQUEST) per item -> MISSION_ITEM_INT (or MISSION_ITEM). Item 0 of the MISSION
  type is home, as on ArduPilot, so an empty mission counts 1;
- MISSION_CLEAR_ALL empties one type (or all three with MAV_MISSION_TYPE_ALL) and acks;
- FENCE items are checked whole at the end of the upload (`fence.parse_fence`) and become
  the vehicle's polygon fence (FENCE_TYPE bit 4); RALLY items are stored and read back (RTL
  does not use them here: deliberate difference, documented);
- MISSION_ITEM_INT (or MISSION_ITEM) with current = 2 is ArduCopter's guided goto: in GUIDED
  the vehicle flies there and a MISSION_ACK ACCEPTED answers, in any other mode
  MAV_MISSION_ERROR; MAV_CMD_DO_REPOSITION does the same as a command (switching to GUIDED
  first when its MAV_DO_REPOSITION_FLAGS_CHANGE_MODE bit is set, DENIED otherwise);
- FILE_TRANSFER_PROTOCOL (MAVFTP) is answered with a NAK (file not found) at once, so a
  ground station that tries to fetch `@PARAM/param.pck` falls back to PARAM_REQUEST_LIST
  without waiting for its FTP time-out.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from swarm_common.dialect import mavlink
from swarm_common.geo import LatLon, latlon_to_ne
from vehicle_sim.fence import FENCE_COMMANDS, Fence, FenceError, parse_fence
from vehicle_sim.handlers import Command
from vehicle_sim.vehicle import Mode, Vehicle

__all__ = ["Item", "MissionHandlers"]

_m = mavlink()
MISSION, FENCE, RALLY, ALL = 0, 1, 2, 255
MAX_ITEMS = {MISSION: 700, FENCE: 200, RALLY: 20}
REQUEST_RESEND_S = 1.0
UPLOAD_TIMEOUT_S = 8.0
RALLY_POINT = 5100

GLOBAL_FRAMES = {0: 0, 3: 3, 5: 0, 6: 3, 10: 10, 11: 10}   # frame -> as ArduPilot returns it
MISSION_FRAME = 2
# the mission commands ArduCopter's AP_Mission converts (others: MAV_MISSION_UNSUPPORTED)
MISSION_COMMANDS = frozenset({
    16, 17, 18, 19, 20, 21, 22, 30, 31, 82, 83, 92, 93, 94,       # NAV_*
    112, 113, 114, 115,                                           # CONDITION_*
    177, 178, 179, 181, 182, 183, 184, 189, 191, 200, 201, 202, 203, 205, 206, 207, 208,
    211, 212, 213, 214, 215, 216, 217, 218, 219, 220, 221, 222, 223,  # DO_*
    2000, 2001, 2500, 2501, 2503, 2504, 3000, 42600, 42601, 42602, 42603, 42604,
})
# MAVFTP opcodes and errors (https://mavlink.io/en/services/ftp.html)
FTP_ACK, FTP_NAK = 128, 129
FTP_TERMINATE_SESSION, FTP_RESET_SESSIONS = 1, 2
FTP_ERR_UNKNOWN_COMMAND, FTP_ERR_FILE_NOT_FOUND = 9, 10
FTP_KNOWN = frozenset(range(1, 16))


@dataclass(frozen=True)
class Item:
    """One stored item, as MISSION_ITEM_INT carries it (x, y: degrees * 1e7 in global
    frames)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int


@dataclass
class _Upload:
    count: int
    src: tuple[int, int]
    items: list[Item]
    last_heard: float
    last_request: float


def _item_from(msg: Any, is_int: bool) -> Item:
    frame = int(msg.frame)
    x, y = msg.x, msg.y
    if not is_int:
        scale = 1e7 if frame in GLOBAL_FRAMES else 1.0
        x = int(round(x * scale)) if math.isfinite(x) else 0
        y = int(round(y * scale)) if math.isfinite(y) else 0
    return Item(int(msg.seq), frame, int(msg.command), int(msg.current),
                int(msg.autocontinue), float(msg.param1), float(msg.param2),
                float(msg.param3), float(msg.param4), int(x), int(y), float(msg.z),
                int(getattr(msg, "mission_type", 0)))


class MissionHandlers:
    """Mission protocol, guided gotos and MAVFTP; see the module docstring."""

    # provided by SimVehicle
    sysid: int
    vehicle: Vehicle
    params: Any
    codec: Any
    origin: LatLon
    ground_alt: float
    telemetry: Any
    _t: float
    _send: Callable[[Any], None]
    _text: Callable[[int, str], None]
    _for_me: Callable[..., bool]

    def _mission_init(self) -> None:
        self.stored: dict[int, list[Item]] = {MISSION: [], FENCE: [], RALLY: []}
        self.fence = Fence()
        self._uploads: dict[int, _Upload] = {}

    def _mission_tables(self) -> tuple[dict[str, Callable[[Any], None]],
                                       dict[int, Callable[[Command], int]]]:
        messages = {
            "MISSION_COUNT": self._on_mission_count,
            "MISSION_ITEM_INT": lambda msg: self._on_mission_item(msg, True),
            "MISSION_ITEM": lambda msg: self._on_mission_item(msg, False),
            "MISSION_REQUEST_LIST": self._on_mission_request_list,
            "MISSION_REQUEST_INT": lambda msg: self._on_mission_request(msg, True),
            "MISSION_REQUEST": lambda msg: self._on_mission_request(msg, False),
            "MISSION_CLEAR_ALL": self._on_mission_clear_all,
            "MISSION_ACK": lambda msg: None,   # the GCS's ack of a download
            "FILE_TRANSFER_PROTOCOL": self._on_ftp,
        }
        commands = {_m.MAV_CMD_DO_REPOSITION: self._cmd_do_reposition}
        return messages, commands

    # ------------------------------------------------------------------ helpers
    def _mission_ack(self, src: tuple[int, int], result: int, mission_type: int) -> None:
        self._send(self.codec.mission_ack_encode(src[0], src[1], result, mission_type))

    def _request(self, up: _Upload, mission_type: int) -> None:
        up.last_request = self._t
        # ArduPilot asks with the deprecated MISSION_REQUEST (SITL 4.8 does), and takes
        # MISSION_ITEM_INT or MISSION_ITEM in answer
        self._send(self.codec.mission_request_encode(up.src[0], up.src[1], len(up.items),
                                                     mission_type))

    def _count(self, mission_type: int) -> int:
        n = len(self.stored[mission_type])
        return n + 1 if mission_type == MISSION else n

    def _home_item(self) -> Item:
        ll = self.telemetry.latlon(*self.vehicle.home)
        return Item(0, 0, _m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0,
                    int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7)), self.ground_alt,
                    MISSION)

    def _stored_item(self, mission_type: int, seq: int) -> Item:
        if mission_type == MISSION:
            if seq == 0:
                return self._home_item()
            it = self.stored[MISSION][seq - 1]
        else:
            it = self.stored[mission_type][seq]
        frame = GLOBAL_FRAMES.get(it.frame, it.frame)
        if mission_type == FENCE:
            frame = 0
        return replace(it, seq=seq, frame=frame, current=0)

    def _check_item(self, it: Item, mission_type: int) -> int:
        """MAV_MISSION_ACCEPTED or the error ArduPilot's conversion gives."""
        if mission_type == MISSION:
            if it.command not in MISSION_COMMANDS:
                return _m.MAV_MISSION_UNSUPPORTED
            if it.frame not in GLOBAL_FRAMES and it.frame != MISSION_FRAME:
                return _m.MAV_MISSION_UNSUPPORTED_FRAME
        else:
            allowed = FENCE_COMMANDS if mission_type == FENCE else {RALLY_POINT}
            if it.command not in allowed:
                return _m.MAV_MISSION_UNSUPPORTED
            if it.frame not in GLOBAL_FRAMES:
                return _m.MAV_MISSION_UNSUPPORTED_FRAME
        if it.frame in GLOBAL_FRAMES:
            if not -900000000 <= it.x <= 900000000:
                return _m.MAV_MISSION_INVALID_PARAM5_X
            if not -1800000000 <= it.y <= 1800000000:
                return _m.MAV_MISSION_INVALID_PARAM6_Y
        if not math.isfinite(it.z):
            return _m.MAV_MISSION_INVALID_PARAM7
        return _m.MAV_MISSION_ACCEPTED

    def _asked(self, msg: Any) -> tuple[tuple[int, int], int] | None:
        """(sender, mission type) of a request to this vehicle about a list it keeps; None
        for one to someone else, or about a type it does not keep (answered UNSUPPORTED)."""
        if not self._for_me(msg):
            return None
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype not in self.stored:
            self._mission_ack(src, _m.MAV_MISSION_UNSUPPORTED, mtype)
            return None
        return src, mtype

    # ------------------------------------------------------------------ upload
    def _on_mission_count(self, msg: Any) -> None:
        asked = self._asked(msg)
        if asked is None:
            return
        src, mtype = asked
        busy = self._uploads.get(mtype)
        if busy is not None and busy.src != src:
            # ArduPilot lets the uploader start again; anyone else waits until it is done
            self._mission_ack(src, _m.MAV_MISSION_DENIED, mtype)
            return
        if msg.count > MAX_ITEMS[mtype] + (1 if mtype == MISSION else 0):
            self._mission_ack(src, _m.MAV_MISSION_NO_SPACE, mtype)
            return
        self._uploads.pop(mtype, None)
        if msg.count == 0:
            self._commit(mtype, [])
            self._mission_ack(src, _m.MAV_MISSION_ACCEPTED, mtype)
            return
        up = _Upload(int(msg.count), src, [], self._t, self._t)
        self._uploads[mtype] = up
        self._request(up, mtype)

    def _on_mission_item(self, msg: Any, is_int: bool) -> None:
        if not self._for_me(msg):
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        it = _item_from(msg, is_int)
        if it.current in (2, 3) and it.mission_type == MISSION:
            self._guided_item(it, src)
            return
        up = self._uploads.get(it.mission_type)
        if up is None:
            self._mission_ack(src, _m.MAV_MISSION_ERROR, it.mission_type)
            return
        if it.seq != len(up.items):
            # a duplicate or a late item: refused, but the upload goes on (ArduPilot asks
            # for the item it wants again after its second)
            self._mission_ack(src, _m.MAV_MISSION_INVALID_SEQUENCE, it.mission_type)
            return
        if src != up.src:
            self._mission_ack(src, _m.MAV_MISSION_DENIED, it.mission_type)
            return
        result = self._check_item(it, it.mission_type)
        if result != _m.MAV_MISSION_ACCEPTED:
            del self._uploads[it.mission_type]
            self._mission_ack(src, result, it.mission_type)
            return
        up.items.append(it)
        up.last_heard = self._t
        if len(up.items) < up.count:
            self._request(up, it.mission_type)
            return
        del self._uploads[it.mission_type]
        items = up.items[1:] if it.mission_type == MISSION else up.items
        try:
            self._commit(it.mission_type, items)
        except FenceError as exc:
            self._text(4, f"Fence: {exc}"[:50])
            self._mission_ack(src, _m.MAV_MISSION_ERROR, it.mission_type)
            return
        self._mission_ack(src, _m.MAV_MISSION_ACCEPTED, it.mission_type)

    def _commit(self, mission_type: int, items: list[Item]) -> None:
        if mission_type == FENCE:
            self.fence = parse_fence(items, self.origin)   # raises before anything changes
        self.stored[mission_type] = list(items)

    def _mission_tick(self, t: float) -> None:
        """Re-send an unanswered request; give up an upload that fell silent."""
        for mtype, up in list(self._uploads.items()):
            if t - up.last_heard > UPLOAD_TIMEOUT_S:
                del self._uploads[mtype]
                self._mission_ack(up.src, _m.MAV_MISSION_OPERATION_CANCELLED, mtype)
            elif t - up.last_request >= REQUEST_RESEND_S:
                self._request(up, mtype)

    # ------------------------------------------------------------------ download, clear
    def _on_mission_request_list(self, msg: Any) -> None:
        asked = self._asked(msg)
        if asked is None:
            return
        src, mtype = asked
        self._send(self.codec.mission_count_encode(src[0], src[1], self._count(mtype), mtype))

    def _on_mission_request(self, msg: Any, is_int: bool) -> None:
        asked = self._asked(msg)
        if asked is None:
            return
        src, mtype = asked
        if not 0 <= msg.seq < self._count(mtype):
            self._mission_ack(src, _m.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        it = self._stored_item(mtype, int(msg.seq))
        if is_int:
            self._send(self.codec.mission_item_int_encode(
                src[0], src[1], it.seq, it.frame, it.command, it.current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, mtype))
        else:
            scale = 1e-7 if it.frame in GLOBAL_FRAMES else 1.0
            self._send(self.codec.mission_item_encode(
                src[0], src[1], it.seq, it.frame, it.command, it.current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x * scale, it.y * scale, it.z,
                mtype))

    def _on_mission_clear_all(self, msg: Any) -> None:
        if not self._for_me(msg):
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype != ALL and mtype not in self.stored:
            self._mission_ack(src, _m.MAV_MISSION_UNSUPPORTED, mtype)
            return
        for k in (self.stored if mtype == ALL else (mtype,)):
            self._uploads.pop(k, None)
            self._commit(k, [])
        self._mission_ack(src, _m.MAV_MISSION_ACCEPTED, mtype)

    # ------------------------------------------------------------------ guided gotos
    def _target_ned(self, frame: int, lat_e7: int, lon_e7: int, alt: float
                    ) -> tuple[float, float, float] | None:
        """A global target as local NED (flat ground at the launch height), or None."""
        if frame not in GLOBAL_FRAMES or not math.isfinite(alt):
            return None
        if not (-900000000 <= lat_e7 <= 900000000 and -1800000000 <= lon_e7 <= 1800000000):
            return None
        if lat_e7 == 0 and lon_e7 == 0:
            return None   # Location::sanitize would put it here: ArduCopter refuses it
        if GLOBAL_FRAMES[frame] == 0:
            alt -= self.ground_alt
        n, e = latlon_to_ne(self.origin, LatLon(lat_e7 * 1e-7, lon_e7 * 1e-7))
        return n, e, -alt

    def _guided_item(self, it: Item, src: tuple[int, int]) -> None:
        v = self.vehicle
        ok = False
        if v.mode == Mode.GUIDED:
            if it.current == 2:
                target = self._target_ned(it.frame, it.x, it.y, it.z)
                if target is not None:
                    v.guided_position(*target, None)
                    ok = True
            else:  # 3: change altitude only
                target = self._target_ned(it.frame, 1, 1, it.z)
                if target is not None:
                    v.guided_position(v.tn, v.te, target[2], None)
                    ok = True
        self._mission_ack(src, _m.MAV_MISSION_ACCEPTED if ok else _m.MAV_MISSION_ERROR,
                          MISSION)

    def _cmd_do_reposition(self, c: Command) -> int:
        v = self.vehicle
        if isinstance(c.x, float):   # COMMAND_LONG: degrees, frame GLOBAL
            if not (math.isfinite(c.x) and math.isfinite(c.y)):
                return _m.MAV_RESULT_DENIED
            lat, lon = int(round(c.x * 1e7)), int(round(c.y * 1e7))
        else:
            lat, lon = int(c.x), int(c.y)
        target = self._target_ned(c.frame, lat, lon, float(c.z))
        if target is None:
            return _m.MAV_RESULT_DENIED
        change_mode = math.isfinite(c.p2) and int(c.p2) & _m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
        if v.mode != Mode.GUIDED:
            if not change_mode:
                return _m.MAV_RESULT_DENIED
            if not v.set_mode(Mode.GUIDED, self._t):
                return _m.MAV_RESULT_FAILED
        v.guided_position(*target, None)
        return _m.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------------ MAVFTP
    def _on_ftp(self, msg: Any) -> None:
        if msg.target_system not in (0, self.sysid) or msg.target_component not in (0, 1):
            return
        p = list(msg.payload) + [0] * (251 - len(msg.payload))
        seq = (p[0] | (p[1] << 8)) + 1
        opcode = p[3]
        # payload: seq (2), session, opcode, size, req_opcode, burst_complete, padding,
        # offset (4), data
        out = [0] * 251
        out[0], out[1], out[2], out[5] = seq & 0xFF, (seq >> 8) & 0xFF, p[2], opcode
        if opcode in (FTP_TERMINATE_SESSION, FTP_RESET_SESSIONS):
            out[3] = FTP_ACK
        else:
            out[3], out[4] = FTP_NAK, 1
            out[12] = FTP_ERR_FILE_NOT_FOUND if opcode in FTP_KNOWN else FTP_ERR_UNKNOWN_COMMAND
        self._send(self.codec.file_transfer_protocol_encode(
            0, msg.get_srcSystem(), msg.get_srcComponent(), out))
