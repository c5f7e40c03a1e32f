"""What each message from a vehicle does to its `VehicleLink`, and who else is flying it.

One handler per message type, dispatched by one explicit table, `HANDLERS` (the types seen
and deliberately not used listed with None). `MessageHandlers` holds them; `VehicleLink`
(`vehicle`) is built on it, so they read and write the link's fields as its own methods.

Take-overs. From ARMING on, the planner alone asks for modes; so a vehicle that leaves
GUIDED (or, returning, the end action's mode) without being asked, or disarms, or starts
landing while searching, was taken over: by its pilot, a failsafe or another ground
station. It goes to TAKEN_OVER at once and is never commanded again (the runtime reports
who else was heard); the others carry on.

So does a searching vehicle flying to a guided target this planner did not send: its
POSITION_TARGET_LOCAL_NED (or POSITION_TARGET_GLOBAL_INT) feedback matches none of the last
`TARGETS_KEPT` distinct targets sent (within `TARGET_MATCH_M`: float32 and ArduPilot's
centimetres; a resent or late target of ours is one of them), or is no position target at
all (the planner sends nothing else), once the vehicle has echoed our latest target or
twice `command_timeout_s` have passed since it went out (before that, an echo may still be
of what the vehicle flew before it: its take-off, or the target of a planner before a
resume; a lost target is resent after `command_timeout_s`). Another station's
SET_POSITION_TARGET_* to it, seen on a shared link (`seen_command`), takes it over at once,
naming the sender. A lost packet never does: it makes no echo. (ArduCopter sends
POSITION_TARGET_GLOBAL_INT only when a station asks for it; for a position target, its Pos
submode with GUID_OPTIONS bit 6 clear, it is that target, not an object-avoidance waypoint.
ArduCopter echoes 0, 0, 0 while taking off, then each target exactly: tests/test_sitl.py.)
"""

from __future__ import annotations

import math

from gcs_planner.live.protocol.sequence import GUIDED, LAND, LOITER, RTL, SEQUENCE, State
from swarm_common.ardupilot import COPTER_MODES
from swarm_common.dialect import enum_name, mavlink
from swarm_common.geo import LatLon, latlon_to_ne

__all__ = ["HANDLERS", "TARGETS_KEPT", "TARGET_MATCH_M", "MessageHandlers"]

ML = mavlink()

_REFUSED = {ML.MAV_RESULT_DENIED, ML.MAV_RESULT_FAILED, ML.MAV_RESULT_TEMPORARILY_REJECTED}
_RESULTS = {ML.MAV_RESULT_ACCEPTED: "ACCEPTED", ML.MAV_RESULT_TEMPORARILY_REJECTED:
            "TEMPORARILY_REJECTED", ML.MAV_RESULT_DENIED: "DENIED", ML.MAV_RESULT_UNSUPPORTED:
            "UNSUPPORTED", ML.MAV_RESULT_FAILED: "FAILED", ML.MAV_RESULT_IN_PROGRESS: "IN_PROGRESS"}
# the states in which only this planner changes the vehicle's mode or arming
_OURS = {State.ARMING, State.TAKEOFF, State.CLIMBING, State.SEARCHING, State.RETURNING}
TARGET_MATCH_M = 1.0  # an echo this close to a target sent is that target (float32, cm)
TARGETS_KEPT = 8  # distinct targets sent lately, which a late echo may still show
_POSITION_IGNORED = 0x7  # POSITION_TARGET_TYPEMASK X, Y or Z ignored: no position target
_VELOCITY_IGNORED = 0x38


class MessageHandlers:
    """`VehicleLink`'s receiving half: the handlers `VehicleLink.handle` dispatches to."""

    def _on_heartbeat(self, msg) -> None:
        if self.state is State.LOST:
            self.log(f"UAV {self.sysid}: heard again after being lost; it stays out of the search")
            self.state = State.FAILED
            if msg.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED:
                self.command_once(ML.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        self.last_heartbeat = self.now
        self.last_heartbeat_wall = self.wall
        self.custom_mode = msg.custom_mode
        self.armed = bool(msg.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED)
        self.system_status = msg.system_status
        self._check_takeover()

    def _check_takeover(self) -> None:
        """Out of the search at once if someone else changed the mode, disarmed or landed it."""
        if self.state not in _OURS:
            return
        why = None
        if self.state is State.RETURNING:
            ours = {"LAND": (LAND,), "LOITER": (LOITER,)}.get(self.end_action, (RTL, LAND))
            if self._end_taken and self.custom_mode not in ours:
                why = f"left {COPTER_MODES[ours[0]]} for {self.mode_name}"
            elif self.custom_mode in ours:
                self._end_taken = True
        elif self.custom_mode != GUIDED:
            why = f"left GUIDED for {self.mode_name}"
        elif self.state is not State.ARMING and not self.armed:
            why = "disarmed"
        elif self.state is State.SEARCHING and self.landed_state == ML.MAV_LANDED_STATE_LANDING:
            why = "landing"
        if why is not None:
            self._take_over(why)

    def _take_over(self, why: str, said: bool = True) -> None:
        """Out of the search, never commanded again; `said`: quote the vehicle's last
        STATUSTEXT (a mode change or a failsafe says why there; a guided target does not)."""
        text = f" (vehicle said: {self.last_text!r})" if said and self.last_text else ""
        self.log(f"UAV {self.sysid}: TAKEN OVER in {self.state.value}: {why}, not asked by "
                 f"this planner{text}; out of the search, no longer commanded")
        self.taken_over = why
        self._enter(State.TAKEN_OVER)

    def seen_command(self, mtype: str, who: str) -> None:
        """Another station's `mtype` to this vehicle, seen on a shared link: its position
        target takes a searching vehicle over (ArduCopter obeys any station's)."""
        self.commanded_by = f"{who} ({mtype})"
        if mtype.startswith("SET_POSITION_TARGET") and self.state is State.SEARCHING:
            self._take_over(f"{mtype} from {who}", said=False)

    def _on_ack(self, msg) -> None:
        p = self.pending
        result = _RESULTS.get(msg.result, str(msg.result))
        if p is None or msg.command != p.command:
            if msg.result != ML.MAV_RESULT_ACCEPTED and msg.command not in (
                    ML.MAV_CMD_SET_MESSAGE_INTERVAL, ML.MAV_CMD_REQUEST_MESSAGE):
                self.log(f"UAV {self.sysid}: {enum_name('MAV_CMD', msg.command)} {result}")
            return
        if msg.result == ML.MAV_RESULT_ACCEPTED:
            if p.accepted_at is None:
                p.accepted_at = self.mark()
            self.accepted = True
        elif msg.result == ML.MAV_RESULT_IN_PROGRESS:
            p.sent_at = self.mark()
        elif msg.result in _REFUSED:
            if p.refused_at is None:
                text = f": {self.last_text}" if self.last_text else ""
                self.log(f"UAV {self.sysid}: {SEQUENCE[self.state].what} refused ({result}){text}")
                p.refused_at = self.mark()
        else:
            self._fail(f"command {p.command} {result}")

    def _on_local(self, msg) -> None:
        self.local = (msg.x, msg.y, msg.z)

    def _on_global(self, msg) -> None:
        if msg.lat or msg.lon:  # 0, 0 is ArduPilot's "no position yet"
            self.latlon = LatLon(msg.lat * 1e-7, msg.lon * 1e-7)
        self.relative_alt = msg.relative_alt / 1000.0

    def _on_origin(self, msg) -> None:
        origin = LatLon(msg.latitude * 1e-7, msg.longitude * 1e-7)
        if self.origin is not None and origin != self.origin:
            self.log(f"UAV {self.sysid}: EKF origin moved; targets follow the new one")
        self.origin = origin

    def _on_ekf(self, msg) -> None:
        self.ekf_flags = msg.flags

    def _on_sys_status(self, msg) -> None:
        bit = ML.MAV_SYS_STATUS_PREARM_CHECK
        self.prearm_reported = bool(msg.onboard_control_sensors_present & bit)
        self.prearm_ok = bool(self.prearm_reported and msg.onboard_control_sensors_health & bit)

    def _on_ext_state(self, msg) -> None:
        self.landed_state = msg.landed_state
        self._check_takeover()

    def _on_text(self, msg) -> None:
        text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
        self.last_text = text.rstrip("\x00")
        self.log(f"UAV {self.sysid} says: {self.last_text}")

    def _on_param(self, msg) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(
            errors="replace")
        name = name.rstrip("\x00")
        self.params[name] = float(msg.param_value)
        if name.startswith("FS_GCS_"):
            self._param_asked_at = None  # answered: the next step goes out at once

    def _note_target(self, target: tuple[float, float, float]) -> None:
        """A target sent (`VehicleLink.fly_to`): the latest of the last `TARGETS_KEPT`."""
        kept = [t for t in self._sent_targets if t != target]
        self._sent_targets = kept[-(TARGETS_KEPT - 1):] + [target]
        self._target_sent_at, self._target_echoed = self.now, False

    def _on_target(self, msg) -> None:
        self.target_echo = echo = (msg.x, msg.y, msg.z)
        if msg.type_mask & _POSITION_IGNORED:
            self._judge_target(None, self._not_a_position(msg))
        else:
            self._judge_target(echo, f"N {echo[0]:.1f} E {echo[1]:.1f} D {echo[2]:.1f}")

    def _on_target_global(self, msg) -> None:
        if self.origin is None:
            return
        if msg.type_mask & _POSITION_IGNORED:
            self._judge_target(None, self._not_a_position(msg))
            return
        ll = LatLon(msg.lat_int * 1e-7, msg.lon_int * 1e-7)
        north, east = latlon_to_ne(self.origin, ll)
        self._judge_target((north, east), f"N {north:.1f} E {east:.1f} (lat {ll.lat:.7f} "
                                          f"lon {ll.lon:.7f})")

    @staticmethod
    def _not_a_position(msg) -> str:
        if msg.type_mask & _VELOCITY_IGNORED:
            return f"type_mask 0x{msg.type_mask:04X}, no position"
        return f"velocity {msg.vx:.1f}, {msg.vy:.1f}, {msg.vz:.1f} m/s, no position"

    def _judge_target(self, point: tuple[float, ...] | None, where: str) -> None:
        """The vehicle's guided target (`point`: north, east[, down] in its frame; None for
        one that is no position): ours, an echo from before our latest, or another hand's."""
        if self.state is not State.SEARCHING or not self._sent_targets:
            return
        if point is not None:
            def near(t):
                return math.dist(point, t[:len(point)]) < TARGET_MATCH_M

            if near(self._sent_targets[-1]):
                self._target_echoed = True
                return
            if any(near(t) for t in self._sent_targets):
                return  # one of ours, late or resent
        if not self._target_echoed and self.now - self._target_sent_at <= (
                2 * self.mission.planner.command_timeout_s):
            return  # may be from before our latest target reached it
        self.foreign_targets += 1
        if point is not None and len(point) == 3:
            self._last_foreign = point
        self.log(f"UAV {self.sysid}: flying to a position target this planner did not send: "
                 f"{where} (another ground station?)")
        self._take_over(f"flying to a position target this planner did not send ({where})",
                        said=False)


HANDLERS = {
    "HEARTBEAT": MessageHandlers._on_heartbeat,
    "COMMAND_ACK": MessageHandlers._on_ack,
    "LOCAL_POSITION_NED": MessageHandlers._on_local,
    "GLOBAL_POSITION_INT": MessageHandlers._on_global,
    "GPS_GLOBAL_ORIGIN": MessageHandlers._on_origin,
    "EKF_STATUS_REPORT": MessageHandlers._on_ekf,
    "SYS_STATUS": MessageHandlers._on_sys_status,
    "EXTENDED_SYS_STATE": MessageHandlers._on_ext_state,
    "STATUSTEXT": MessageHandlers._on_text,
    "POSITION_TARGET_LOCAL_NED": MessageHandlers._on_target,
    "POSITION_TARGET_GLOBAL_INT": MessageHandlers._on_target_global,
    "PARAM_VALUE": MessageHandlers._on_param,
    # seen and deliberately not used by the sequence
    "HOME_POSITION": None,
    "ATTITUDE": None,
    "VFR_HUD": None,
}
