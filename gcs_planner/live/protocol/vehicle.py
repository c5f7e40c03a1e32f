"""One vehicle as the ground station sees it, and the sequence that brings it into the search.

Sans-IO: `VehicleLink.handle(msg, now, wall)` takes a decoded MAVLink message from that
vehicle, `tick(now, wall)` runs timers and retries, and whatever is to be sent is appended
to `outbox` as message objects (the runtime packs them on the vehicle's link). No socket, no
clock: the planner's clock and the wall clock come in (`wall` defaults to `now`), the
vehicle's own time with its messages (`time_boot_ms`), and every time-out says which it
counts in (`clocks`).

The sequence it follows is one table, `SEQUENCE` (`sequence`); what each message from the
vehicle does, take-overs included, is in `handlers`.

Commands are acknowledged with COMMAND_ACK. No ack within `command_timeout_s` of the
vehicle's time: the same command is sent again with the confirmation counter raised. A
refusal (DENIED, FAILED, TEMPORARILY_REJECTED) is logged with the vehicle's last STATUSTEXT
and the command tried anew after a pause; UNSUPPORTED or `command_retries` used up gives
the step up: FAILED (a flying vehicle is then sent home). A vehicle silent for
`heartbeat_timeout_s` of the planner's clock and `clocks.LIVENESS_WALL_S` of wall time is
LOST.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from gcs_planner.live.protocol.clocks import (
    LIVENESS_WALL_S,
    REPLY_WALL_S,
    STARTUP_WALL_S,
    Mark,
    Pace,
    waited,
)
from gcs_planner.live.protocol.handlers import HANDLERS, MessageHandlers
from gcs_planner.live.protocol.sequence import (
    FAILSAFE_MODES,
    FINAL,
    GUIDED,
    MESSAGE_RATES_HZ,
    SEQUENCE,
    State,
    Step,
    end_confirmed,
)
from swarm_common.ardupilot import COPTER_MODES
from swarm_common.dialect import mavlink
from swarm_common.geo import LatLon
from swarm_common.mission import Mission

# State, FINAL and SEQUENCE are the sequence's (`sequence`), offered here beside the link
__all__ = ["FINAL", "SEQUENCE", "State", "VehicleLink"]

ML = mavlink()

POSITION_ONLY = 0x0DF8  # type_mask: use x, y, z only (ArduPilot: "Use Position")
REBOOTED_S = 10.0  # a vehicle's time_boot_ms going back this much: it rebooted


@dataclass
class _Pending:
    command: int
    params: tuple[float, ...]
    sent_at: Mark
    transmissions: int = 0
    attempts: int = 1
    accepted_at: Mark | None = None
    refused_at: Mark | None = None


@dataclass
class VehicleLink(MessageHandlers):
    """The ground station's view of, and conversation with, one vehicle."""

    sysid: int
    mission: Mission
    log: Callable[[str], None]
    now: float = 0.0  # the planner's clock
    wall: float = 0.0  # the wall clock
    compid: int = 1
    state: State = State.CONNECTING
    entered_at: Mark | None = None  # set at the first tick
    end_action: str = "RTL"
    outbox: list = field(default_factory=list)
    # what the vehicle reported
    last_heartbeat: float | None = None  # the planner's clock
    last_heartbeat_wall: float | None = None
    vtime: float | None = None  # its own time: seconds since boot, its latest time_boot_ms
    pace: Pace = field(default_factory=Pace)  # its real-time factor against the wall clock
    custom_mode: int | None = None
    armed: bool = False
    system_status: int | None = None
    local: tuple[float, float, float] | None = None  # north, east, down (its own frame)
    latlon: LatLon | None = None
    relative_alt: float = 0.0
    origin: LatLon | None = None
    ekf_flags: int = 0
    prearm_ok: bool = False
    prearm_reported: bool = False  # SYS_STATUS carries the PREARM_CHECK bit
    landed_state: int | None = None
    last_text: str = ""
    target_echo: tuple[float, float, float] | None = None
    # the conversation
    pending: _Pending | None = None
    accepted: bool = False
    search_over: bool = False
    taken_over: str | None = None  # what showed another hand on the vehicle
    foreign_targets: int = 0  # position targets echoed that this planner did not send
    commanded_by: str | None = None  # another station seen commanding it (a shared link)
    _target_sent_at: float = 0.0  # when the latest target last went out
    _target_echoed: bool = False  # ... and the vehicle has echoed it since
    _sent_targets: list[tuple[float, float, float]] = field(default_factory=list)
    _last_foreign: tuple[float, float, float] | None = None
    _origin_asked_at: float | None = None  # the planner's clock (a request cadence)
    _streams_asked: bool = False
    _end_taken: bool = False  # the end action's mode was shown once
    params: dict[str, float] = field(default_factory=dict)  # PARAM_VALUEs seen
    gcs_timeout_s: float | None = None  # FS_GCS_TIMEOUT at least this (sped-up simulators)
    _param_asked_at: Mark | None = None
    # resuming a search (gcs_planner.live.resume): a vehicle found flying goes from GUIDED
    # straight back to SEARCHING; one whose search had ended is sent home
    resume: bool = False
    resume_done: bool = False

    # ------------------------------------------------------------ derived facts
    @property
    def altitude(self) -> float:
        return self.mission.flight.altitude

    @property
    def climb_rate(self) -> float:
        return self.mission.vehicle.climb_rate

    @property
    def altitude_agl(self) -> float:
        return -self.local[2] if self.local is not None else self.relative_alt

    @property
    def ready_to_arm(self) -> bool:
        if self.prearm_reported:  # the vehicle's own pre-arm verdict (ArduPilot sends it)
            return self.prearm_ok
        good = ML.EKF_POS_HORIZ_ABS | ML.EKF_PRED_POS_HORIZ_ABS
        return (self.ekf_flags & good) == good

    @property
    def failsafe_set(self) -> bool:
        """The GCS failsafe is on (or not wanted), as the vehicle's PARAM_VALUEs show."""
        if not self.mission.planner.gcs_failsafe:
            return True
        if self.params.get("FS_GCS_ENABLE", 0.0) == 0.0:
            return False
        return self.gcs_timeout_s is None or (
            self.params.get("FS_GCS_TIMEOUT", 0.0) >= self.gcs_timeout_s - 1e-3)

    def _drive_failsafe(self) -> None:
        """Read, then set, FS_GCS_ENABLE (and FS_GCS_TIMEOUT); resent until read back (after
        `command_timeout_s` of the vehicle's time, as a command's ack)."""
        if self.failsafe_set or (self._param_asked_at is not None and not self.waited(
                self._param_asked_at, self.mission.planner.command_timeout_s)):
            return
        self._param_asked_at = self.mark()
        fs = self.params.get("FS_GCS_ENABLE")
        if fs is None:
            self.send(ML.MAVLink_param_request_read_message(self.sysid, self.compid,
                                                            b"FS_GCS_ENABLE", -1))
        elif fs == 0.0:
            self.log(f"UAV {self.sysid}: FS_GCS_ENABLE is 0 (GCS failsafe off); setting it to "
                     "1 (RTL)")
            self.send(ML.MAVLink_param_set_message(self.sysid, self.compid, b"FS_GCS_ENABLE",
                                                   1.0, ML.MAV_PARAM_TYPE_INT8))
        timeout = self.params.get("FS_GCS_TIMEOUT")
        if self.gcs_timeout_s is not None:
            if timeout is None:
                self.send(ML.MAVLink_param_request_read_message(self.sysid, self.compid,
                                                                b"FS_GCS_TIMEOUT", -1))
            elif timeout < self.gcs_timeout_s - 1e-3:
                self.send(ML.MAVLink_param_set_message(
                    self.sysid, self.compid, b"FS_GCS_TIMEOUT", float(self.gcs_timeout_s),
                    ML.MAV_PARAM_TYPE_REAL32))

    @property
    def landed(self) -> bool:
        if self.landed_state is not None:
            return self.landed_state == ML.MAV_LANDED_STATE_ON_GROUND
        return self.altitude_agl < 0.5

    @property
    def airborne(self) -> bool:
        return self.altitude_agl > 1.0 or self.landed_state in (
            ML.MAV_LANDED_STATE_IN_AIR, ML.MAV_LANDED_STATE_TAKEOFF)

    @property
    def flying(self) -> bool:
        return self.armed and not self.landed

    @property
    def safe(self) -> bool:
        """Done, out of the search, or shown to have taken its end action (RTL, LOITER ...)."""
        return self.state in FINAL or (self.state is State.RETURNING and end_confirmed(self))

    @property
    def mode_name(self) -> str:
        return COPTER_MODES.get(self.custom_mode, str(self.custom_mode))

    # ------------------------------------------------------------ clocks (`clocks`)
    def mark(self) -> Mark:
        """Now, on the three clocks: the start of a time-out."""
        return Mark(self.now, self.wall, self.vtime)

    def waited(self, mark: Mark, limit: float, floor: float = REPLY_WALL_S) -> bool:
        """`limit` seconds of this vehicle's own time since `mark`, and at least
        min(limit, floor) of wall time (`clocks.waited`)."""
        return waited(mark, limit, planner=self.now, wall=self.wall, vehicle=self.vtime,
                      floor=floor)

    def silent(self) -> bool:
        """No heartbeat for `heartbeat_timeout_s` of the planner's clock and for at least
        `LIVENESS_WALL_S` of wall time (a vehicle heard before): lost, not busy."""
        if self.last_heartbeat is None:
            return False
        limit = self.mission.planner.heartbeat_timeout_s
        heard_wall = (self.last_heartbeat if self.last_heartbeat_wall is None
                      else self.last_heartbeat_wall)
        return (self.now - self.last_heartbeat > limit
                and self.wall - heard_wall > min(limit, LIVENESS_WALL_S))

    def _clock_in(self, msg) -> None:
        """The vehicle's own time from the `time_boot_ms` its message carries, if any: the
        latest, unless it went back by more than `REBOOTED_S` (the vehicle rebooted)."""
        ms = getattr(msg, "time_boot_ms", None)
        if not isinstance(ms, int) or ms <= 0:
            return
        t = ms / 1000.0
        if self.vtime is None or t >= self.vtime or self.vtime - t > REBOOTED_S:
            self.vtime = t
            self.pace.note(self.wall, t)

    # ------------------------------------------------------------ sending
    def send(self, msg) -> None:
        self.outbox.append(msg)

    def _command(self, command: int, params: tuple[float, ...], confirmation: int = 0) -> None:
        p = tuple(params) + (0.0,) * (7 - len(params))
        self.send(ML.MAVLink_command_long_message(self.sysid, self.compid, command, confirmation,
                                                  *p))

    def command_once(self, command: int, *params: float) -> None:
        """A command outside the sequence (stream requests, scan triggers): no retries."""
        self._command(command, params)

    def fly_to(self, north: float, east: float, down: float) -> None:
        """SET_POSITION_TARGET_LOCAL_NED, position only, in this vehicle's own frame."""
        self._note_target((north, east, down))
        self.send(ML.MAVLink_set_position_target_local_ned_message(
            0, self.sysid, self.compid, ML.MAV_FRAME_LOCAL_NED, POSITION_ONLY,
            north, east, down, 0, 0, 0, 0, 0, 0, 0, 0))

    def _request_streams(self) -> None:
        for msg_id, hz in MESSAGE_RATES_HZ.items():
            self.command_once(ML.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
        self._streams_asked = True

    # ------------------------------------------------------------ state machine
    def _enter(self, state: State) -> None:
        if state is not self.state:
            self.log(f"UAV {self.sysid}: {self.state.value} -> {state.value}")
        self.state = state
        self.entered_at = self.mark()
        self.pending = None
        self.accepted = False
        step = SEQUENCE.get(state)
        if step is not None and step.command is not None:
            cmd, params = step.command(self)
            self.pending = _Pending(cmd, params, self.mark())
            self._command(cmd, params)

    def _fail(self, why: str) -> None:
        text = f" (vehicle said: {self.last_text!r})" if self.last_text else ""
        self.log(f"UAV {self.sysid}: giving up at {self.state.value}: {why}{text}")
        was_flying = self.flying
        self._enter(State.FAILED)
        if was_flying:
            self.log(f"UAV {self.sysid}: sending it home (RTL)")
            self.command_once(ML.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    def end_search(self, action: str | None = None) -> None:
        """Leave the search (or anything before it): RTL, LAND or LOITER as asked."""
        if self.state in FINAL or self.state is State.RETURNING:
            return
        self.end_action = action or self.end_action
        if not self.armed:
            self._enter(State.DONE)
            return
        self.search_over = True
        self._enter(State.RETURNING)

    def tick(self, now: float, wall: float | None = None) -> None:
        """Timers and retries at `now` (the planner's clock) and `wall` (default `now`)."""
        self.now = now
        self.wall = now if wall is None else wall
        if self.entered_at is None:
            self.entered_at = self.mark()
        if self.state in FINAL:
            return
        if self.silent():  # liveness: the planner's clock with a wall-clock floor
            self.log(f"UAV {self.sysid}: lost (no heartbeat for {now - self.last_heartbeat:.1f} s"
                     f", {self.wall - self.last_heartbeat_wall:.1f} s of wall time, in "
                     f"{self.state.value})")
            self._enter(State.LOST)
            return
        if self.state is State.CONNECTING and self.last_heartbeat is not None:
            if not self._streams_asked:
                self._request_streams()
            # a request cadence, in the planner's clock: asking again costs nothing
            if self.origin is None and (self._origin_asked_at is None
                                        or now - self._origin_asked_at >= 2.0):
                self.command_once(ML.MAV_CMD_REQUEST_MESSAGE, ML.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
                self.command_once(ML.MAV_CMD_REQUEST_MESSAGE, ML.MAVLINK_MSG_ID_HOME_POSITION)
                self._origin_asked_at = now
        step = SEQUENCE.get(self.state)
        if step is None:
            return
        if self.pending is not None:
            self._drive_command(step)
            if self.state in FINAL:
                return
        if self.state is State.FAILSAFE:
            self._drive_failsafe()
        if step.done(self):
            if self.resume and not self.resume_done and self.state is State.CONNECTING \
                    and self.armed and self.custom_mode != GUIDED and not self._resumed_from():
                return
            if self.resume_done and self.state is State.CONNECTING:
                self.end_search()
            elif self.resume and self.state is State.GUIDED and self.armed and self.airborne:
                self.log(f"UAV {self.sysid}: flying; back to the search where it was")
                self._enter(State.SEARCHING)
            else:
                self._enter(step.next)
            return
        limit = step.timeout(self)
        # the step's time-out: in the vehicle's own time, with the start-up floor of wall
        # time (every step with a time-out is a start-up wait: connect ... climb)
        if limit is not None and self.waited(self.entered_at, limit, STARTUP_WALL_S):
            unheard = self.state is State.CONNECTING and self.last_heartbeat is None
            self._fail(f"nothing heard from system id {self.sysid} in "
                       f"{self.now - self.entered_at.planner:.0f} s of the planner's clock, "
                       f"{self.wall - self.entered_at.wall:.1f} s of wall time "
                       f"(planner.startup_timeout_s = {limit:g} s)" if unheard else
                       f"no {step.what} after {limit:.0f} s of its time "
                       f"({self.wall - self.entered_at.wall:.1f} s of wall time)")

    def _resumed_from(self) -> bool:
        """A resumed planner finds this vehicle armed in another mode than GUIDED. The GCS
        failsafe's mode (the planner was down longer than FS_GCS_TIMEOUT; ArduCopter stays
        in it until a mode is chosen): True, it is switched back to GUIDED and goes on from
        where it is. Any other mode is another hand's: out of the search (False)."""
        mode = self.mode_name
        if self.custom_mode in FAILSAFE_MODES:
            self.log(f"UAV {self.sysid}: found in {mode} (the GCS failsafe, the planner having "
                     "been down longer than FS_GCS_TIMEOUT); back to GUIDED, on from where it "
                     "is")
            return True
        self.log(f"UAV {self.sysid}: TAKEN OVER in {self.state.value}: found in {mode} at the "
                 "resume, not this planner's nor its GCS failsafe's mode; out of the search, no "
                 "longer commanded")
        self.taken_over = f"found in {mode} at the resume"
        self._enter(State.TAKEN_OVER)
        return False

    def _drive_command(self, step: Step) -> None:
        """The pending command's ack, effect and retries, each waited for in the vehicle's
        own time (it answers in its time, however slowly that runs), with the reply floor
        of wall time."""
        p = self.pending
        planner = self.mission.planner
        timeout = planner.command_timeout_s
        if p.accepted_at is not None:
            # accepted: give the vehicle time to show it (mode in the heartbeat, armed flag)
            confirmed = step.confirmed or step.done
            if not confirmed(self) and self.waited(p.accepted_at, 2 * timeout):
                self._retry(p, "accepted but not carried out", fresh=True)
            return
        if p.refused_at is not None:
            if self.waited(p.refused_at, timeout):
                self._retry(p, "refused", fresh=True)
            return
        if self.waited(p.sent_at, timeout):
            if p.transmissions >= planner.command_retries:
                self._fail(f"no COMMAND_ACK for command {p.command} after "
                           f"{p.transmissions + 1} transmissions")
                return
            p.transmissions += 1
            p.sent_at = self.mark()
            self._command(p.command, p.params, confirmation=p.transmissions)

    def _retry(self, p: _Pending, why: str, fresh: bool) -> None:
        if p.attempts > self.mission.planner.command_retries:
            self._fail(f"command {p.command} {why} {p.attempts} times")
            return
        p.attempts += 1
        p.transmissions = 0
        p.sent_at = self.mark()
        p.accepted_at = p.refused_at = None
        self.accepted = False
        self._command(p.command, p.params)

    # ------------------------------------------------------------ receiving
    def handle(self, msg, now: float, wall: float | None = None) -> None:
        """One message from this vehicle, at `now` (the planner's clock) and `wall`."""
        self.now = now
        self.wall = now if wall is None else wall
        self._clock_in(msg)
        handler = HANDLERS.get(msg.get_type())
        if handler is not None:
            handler(self, msg)

    def distance_to_local(self, north: float, east: float) -> float:
        if self.local is None:
            return math.inf
        return math.hypot(self.local[0] - north, self.local[1] - east)
