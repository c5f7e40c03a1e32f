"""The sequence that brings a vehicle into the search, and back: one table, `SEQUENCE`.

How it works. The sequence is one table, `SEQUENCE`: each state names the command sent on
entry (if any), the condition that completes it, the state that follows and how long it may
take. ArduCopter's documented behaviour drives the conditions:

  CONNECTING   heartbeat seen; streams requested (SET_MESSAGE_INTERVAL), EKF origin asked
               for (REQUEST_MESSAGE GPS_GLOBAL_ORIGIN) until it comes; done once position
               and origin are known
  GUIDED       DO_SET_MODE(custom, 4); done when the heartbeat shows GUIDED
  WAIT_READY   done when the vehicle reports it can arm (SYS_STATUS pre-arm bit healthy;
               only a vehicle that does not report that bit: EKF_STATUS_REPORT with a good
               absolute horizontal position)
  FAILSAFE     (`planner.gcs_failsafe`, default on) FS_GCS_ENABLE read with
               PARAM_REQUEST_READ and, if 0 (ArduCopter's default: off), set to 1 (RTL) with
               PARAM_SET until PARAM_VALUE shows it; FS_GCS_TIMEOUT raised to `gcs_timeout_s`
               when that is set (sped-up simulators); done when both read back
  ARMING       COMPONENT_ARM_DISARM(1); done when the heartbeat shows armed
  TAKEOFF      NAV_TAKEOFF(alt); done when accepted (it fails until the EKF has a position)
  CLIMBING     done at 95 % of the search altitude
  SEARCHING    the runtime drives targets; done when the runtime ends this vehicle's search
  RETURNING    NAV_RETURN_TO_LAUNCH (or NAV_LAND); done once landed and disarmed
  DONE / LOST / FAILED / TAKEN_OVER  final

`VehicleLink` (in `vehicle`) walks the table, and the conditions read what it holds; like it,
this is sans-IO: no socket, no clock.

Which clock. A step's time-out counts the vehicle's own time (its `time_boot_ms`; the
planner's clock until that is known) and never fires before `clocks.STARTUP_WALL_S` of wall
time (or the time-out itself, if shorter): every step that has one is a start-up wait, and a
vehicle starting on a busy machine, or a simulator running slower than asked, is slow, not
failed. (Commands, acks and retries inside a step: `VehicleLink._drive_command`, the
vehicle's time with `clocks.REPLY_WALL_S`.)
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from swarm_common.dialect import mavlink

if TYPE_CHECKING:
    from gcs_planner.live.protocol.vehicle import VehicleLink

__all__ = ["FAILSAFE_MODES", "FINAL", "GUIDED", "LAND", "LOITER", "MESSAGE_RATES_HZ", "RTL",
           "SEQUENCE", "State", "Step", "end_confirmed"]

ML = mavlink()

GUIDED, LOITER, RTL, LAND = 4, 5, 6, 9
# what ArduCopter's GCS failsafe switches a flying vehicle to (FS_GCS_ENABLE 1, 3-5, 7): RTL,
# SMART_RTL, LAND, BRAKE; found in one of them at a resume, the vehicle was sent there by
# the failsafe of the planner that died, not by another hand (AUTO, FS_GCS_ENABLE 6's
# DO_LAND_START, runs a mission someone uploaded: taken as another hand's)
FAILSAFE_MODES = {RTL, 21, LAND, 17}
MESSAGE_RATES_HZ = {  # what the planner asks every vehicle for
    ML.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 2.0,
    ML.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 4.0,
    ML.MAVLINK_MSG_ID_EKF_STATUS_REPORT: 1.0,
    ML.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    ML.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    ML.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 2.0,
}


class State(enum.Enum):
    """Where a vehicle is in the sequence (the value is what the log and the view show)."""

    CONNECTING = "connecting"
    GUIDED = "guided"
    WAIT_READY = "wait-ready"
    FAILSAFE = "gcs-failsafe"
    ARMING = "arming"
    TAKEOFF = "takeoff"
    CLIMBING = "climbing"
    SEARCHING = "searching"
    RETURNING = "returning"
    DONE = "done"
    LOST = "lost"
    FAILED = "failed"
    TAKEN_OVER = "taken-over"


FINAL = {State.DONE, State.LOST, State.FAILED, State.TAKEN_OVER}


@dataclass(frozen=True)
class Step:
    """One row of the sequence: command on entry, completion test, next state, time limit
    (seconds of the vehicle's own time, with the start-up floor of wall time; None: none)."""

    command: Callable[[VehicleLink], tuple[int, tuple[float, ...]]] | None
    done: Callable[[VehicleLink], bool]
    next: State
    timeout: Callable[[VehicleLink], float | None]
    what: str
    # what shows an accepted command took effect (default: done); until then it is resent
    confirmed: Callable[[VehicleLink], bool] | None = None


def _set_mode(mode: int):
    return lambda v: (ML.MAV_CMD_DO_SET_MODE, (ML.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode))


def _end_command(v: VehicleLink):
    if v.end_action == "LAND":
        return (ML.MAV_CMD_NAV_LAND, (0, 0, 0, 0, 0, 0, 0))
    if v.end_action == "LOITER":
        return _set_mode(LOITER)(v)
    return (ML.MAV_CMD_NAV_RETURN_TO_LAUNCH, ())


def _end_done(v: VehicleLink) -> bool:
    if v.end_action == "LOITER":
        return v.custom_mode == LOITER
    return v.landed and not v.armed


def end_confirmed(v: VehicleLink) -> bool:
    """The end action shows: done, or the vehicle in the end action's mode."""
    return _end_done(v) or v.custom_mode == {"LAND": LAND, "LOITER": LOITER}.get(v.end_action,
                                                                                  RTL)


SEQUENCE: dict[State, Step] = {
    State.CONNECTING: Step(None, lambda v: v.local is not None and v.origin is not None,
                           State.GUIDED, lambda v: v.mission.planner.startup_timeout_s,
                           "position and EKF origin"),
    State.GUIDED: Step(_set_mode(GUIDED), lambda v: v.custom_mode == GUIDED, State.WAIT_READY,
                       lambda v: None, "GUIDED mode"),
    State.WAIT_READY: Step(None, lambda v: v.ready_to_arm, State.FAILSAFE, lambda v: 120.0,
                           "ready to arm"),
    State.FAILSAFE: Step(None, lambda v: v.failsafe_set, State.ARMING,
                         lambda v: v.mission.planner.command_timeout_s
                         * (v.mission.planner.command_retries + 2),
                         "GCS failsafe set (FS_GCS_ENABLE)"),
    State.ARMING: Step(lambda v: (ML.MAV_CMD_COMPONENT_ARM_DISARM, (1,)), lambda v: v.armed,
                       State.TAKEOFF, lambda v: None, "arming"),
    # ArduCopter accepts NAV_TAKEOFF once: a retry after a lost ack is FAILED, so climbing
    # counts as done too
    State.TAKEOFF: Step(lambda v: (ML.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, v.altitude)),
                        lambda v: v.accepted or v.airborne, State.CLIMBING, lambda v: None,
                        "takeoff"),
    State.CLIMBING: Step(None, lambda v: v.altitude_agl >= 0.95 * v.altitude, State.SEARCHING,
                         lambda v: 30.0 + 3.0 * v.altitude / v.climb_rate, "climb"),
    State.SEARCHING: Step(None, lambda v: v.search_over, State.RETURNING, lambda v: None,
                          "search"),
    State.RETURNING: Step(_end_command, _end_done, State.DONE, lambda v: None, "return",
                          confirmed=end_confirmed),
}
