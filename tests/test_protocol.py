"""The vehicle sequence against a scripted vehicle: acks, refusals, silence, retries."""

from __future__ import annotations

import pytest

from gcs_planner.live.protocol.sequence import GUIDED
from gcs_planner.live.protocol.vehicle import State, VehicleLink
from swarm_common.dialect import mavlink

ML = mavlink()


class ScriptedVehicle:
    """A fake ArduCopter that answers as the test tells it to (no physics)."""

    def __init__(self, link: VehicleLink):
        self.link = link
        self.mode = 0
        self.armed = False
        self.answers: dict[int, list[int | None]] = {}  # command -> results to give in turn
        self.texts: dict[int, str] = {}  # command -> STATUSTEXT sent before a refusal
        self.received: list = []
        self.params = {"FS_GCS_ENABLE": 0.0, "FS_GCS_TIMEOUT": 5.0}  # ArduCopter's defaults

    def feed(self, msg, now):
        self.link.handle(msg, now)

    def heartbeat(self, now):
        base = ML.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (ML.MAV_MODE_FLAG_SAFETY_ARMED
                                                       if self.armed else 0)
        self.feed(ML.MAVLink_heartbeat_message(ML.MAV_TYPE_QUADROTOR,
                                               ML.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode,
                                               ML.MAV_STATE_STANDBY, 3), now)

    def ready(self, now):
        self.feed(ML.MAVLink_local_position_ned_message(0, 0, 0, 0, 0, 0, 0), now)
        self.feed(ML.MAVLink_gps_global_origin_message(-353632620, 1491652370, 584000, 0), now)
        flags = ML.EKF_POS_HORIZ_ABS | ML.EKF_PRED_POS_HORIZ_ABS
        self.feed(ML.MAVLink_ekf_status_report_message(flags, 0, 0, 0, 0, 0, 0), now)

    def step(self, now):
        """Answer whatever the link sent, then tick it."""
        for msg in self.link.outbox:
            self.received.append(msg)
            if msg.get_type() in ("PARAM_SET", "PARAM_REQUEST_READ"):  # answered PARAM_VALUE
                name = msg.param_id
                if msg.get_type() == "PARAM_SET":
                    self.params[name] = msg.param_value
                self.feed(ML.MAVLink_param_value_message(name.encode(), self.params[name], 2,
                                                         len(self.params), 0), now)
            if msg.get_type() != "COMMAND_LONG":
                continue
            queue = self.answers.get(msg.command)
            if queue is None:
                result = ML.MAV_RESULT_ACCEPTED
            elif not queue:
                result = ML.MAV_RESULT_ACCEPTED
            else:
                result = queue.pop(0)
            if result is None:
                continue  # silence: no ack
            if result != ML.MAV_RESULT_ACCEPTED and msg.command in self.texts:
                self.feed(ML.MAVLink_statustext_message(3, self.texts[msg.command].encode()),
                          now)
            if result == ML.MAV_RESULT_ACCEPTED:
                if msg.command == ML.MAV_CMD_DO_SET_MODE:
                    self.mode = int(msg.param2)
                elif msg.command == ML.MAV_CMD_COMPONENT_ARM_DISARM:
                    self.armed = msg.param1 == 1
            self.feed(ML.MAVLink_command_ack_message(msg.command, result), now)
        self.link.outbox.clear()
        self.heartbeat(now)
        self.link.tick(now)


def make(small_mission, **planner):
    import dataclasses

    mission = dataclasses.replace(small_mission, planner=dataclasses.replace(
        small_mission.planner, **planner))
    lines: list[str] = []
    link = VehicleLink(sysid=1, mission=mission, log=lines.append)
    return ScriptedVehicle(link), link, lines


def run(vehicle, t0, seconds, dt=0.5):
    t = t0
    while t < t0 + seconds:
        vehicle.step(t)
        t += dt
    return t


def commands(vehicle, command):
    return [m for m in vehicle.received
            if m.get_type() == "COMMAND_LONG" and m.command == command]


def test_no_ack_resends_with_the_confirmation_counter_then_gives_up(small_mission):
    v, link, lines = make(small_mission, command_timeout_s=1.0, command_retries=3)
    v.answers[ML.MAV_CMD_DO_SET_MODE] = [None] * 10
    v.heartbeat(0.0)
    v.ready(0.0)
    run(v, 0.0, 10.0)
    sent = commands(v, ML.MAV_CMD_DO_SET_MODE)
    assert [m.confirmation for m in sent] == [0, 1, 2, 3]
    assert link.state is State.FAILED
    assert any("no COMMAND_ACK" in line for line in lines)


def test_refused_arming_is_logged_with_the_statustext_and_retried(small_mission):
    v, link, lines = make(small_mission, command_timeout_s=1.0, command_retries=5)
    v.answers[ML.MAV_CMD_COMPONENT_ARM_DISARM] = [ML.MAV_RESULT_FAILED, ML.MAV_RESULT_FAILED]
    v.texts[ML.MAV_CMD_COMPONENT_ARM_DISARM] = "PreArm: Throttle below failsafe"
    v.heartbeat(0.0)
    v.ready(0.0)
    run(v, 0.0, 12.0)
    assert any("arming refused (FAILED): PreArm: Throttle below failsafe" in line
               for line in lines)
    assert len(commands(v, ML.MAV_CMD_COMPONENT_ARM_DISARM)) == 3
    assert link.state in (State.TAKEOFF, State.CLIMBING) and v.armed


def test_refusals_beyond_the_retries_fail_the_vehicle(small_mission):
    v, link, lines = make(small_mission, command_timeout_s=1.0, command_retries=2)
    v.answers[ML.MAV_CMD_COMPONENT_ARM_DISARM] = [ML.MAV_RESULT_DENIED] * 10
    v.heartbeat(0.0)
    v.ready(0.0)
    run(v, 0.0, 20.0)
    assert link.state is State.FAILED
    assert any("giving up at arming" in line for line in lines)


def test_unsupported_gives_up_at_once(small_mission):
    v, link, lines = make(small_mission)
    v.answers[ML.MAV_CMD_NAV_TAKEOFF] = [ML.MAV_RESULT_UNSUPPORTED]
    v.heartbeat(0.0)
    v.ready(0.0)
    run(v, 0.0, 5.0)
    assert link.state is State.FAILED


def test_guided_is_confirmed_by_the_heartbeat_not_just_the_ack(small_mission):
    v, link, _ = make(small_mission, command_timeout_s=1.0)
    v.heartbeat(0.0)
    v.ready(0.0)
    v.step(0.0)
    assert link.state is State.GUIDED
    # the ack comes, the heartbeat shows GUIDED, then the sequence moves on
    v.step(0.5)
    assert v.mode == GUIDED and link.state is not State.GUIDED


def test_silence_is_lost_after_the_heartbeat_timeout(small_mission):
    v, link, lines = make(small_mission, heartbeat_timeout_s=5.0)
    v.heartbeat(0.0)
    link.tick(4.9)
    assert link.state is State.CONNECTING
    link.tick(5.2)
    assert link.state is State.LOST
    assert any("lost" in line for line in lines)


@pytest.mark.parametrize("action, command", [("RTL", ML.MAV_CMD_NAV_RETURN_TO_LAUNCH),
                                             ("LAND", ML.MAV_CMD_NAV_LAND)])
def test_end_of_search_sends_the_end_action(small_mission, action, command):
    v, link, _ = make(small_mission)
    v.armed = True
    v.heartbeat(0.0)
    link.end_search(action)
    assert link.state is State.RETURNING
    assert commands(v, command) == [] and link.outbox[-1].command == command


def test_takeoff_whose_ack_was_lost_counts_once_the_vehicle_climbs(small_mission):
    v, link, lines = make(small_mission, command_timeout_s=1.0)
    v.answers[ML.MAV_CMD_NAV_TAKEOFF] = [None, ML.MAV_RESULT_FAILED, ML.MAV_RESULT_FAILED]
    v.heartbeat(0.0)
    v.ready(0.0)
    t = run(v, 0.0, 6.0)
    assert link.state is State.TAKEOFF
    # the takeoff did happen: the vehicle climbs, as ArduCopter would after the lost ack
    v.feed(ML.MAVLink_local_position_ned_message(0, 0, 0, -3.0, 0, 0, -1.0), t)
    run(v, t, 1.0)
    assert link.state is State.CLIMBING


def test_gcs_failsafe_is_read_and_set_to_rtl_before_arming(small_mission):
    v, link, lines = make(small_mission)
    v.heartbeat(0.0)
    v.ready(0.0)
    run(v, 0.0, 12.0)
    assert v.params["FS_GCS_ENABLE"] == 1.0
    kinds = [m.get_type() if m.get_type() != "COMMAND_LONG" else m.command for m in v.received]
    assert kinds.index("PARAM_REQUEST_READ") < kinds.index("PARAM_SET") < kinds.index(
        ML.MAV_CMD_COMPONENT_ARM_DISARM)
    assert v.armed
    assert any("setting it to 1 (RTL)" in line for line in lines)


def test_gcs_failsafe_already_on_is_left_as_the_user_set_it(small_mission):
    v, link, lines = make(small_mission)
    v.params["FS_GCS_ENABLE"] = 5.0  # LAND
    v.heartbeat(0.0)
    v.ready(0.0)
    run(v, 0.0, 12.0)
    assert v.params["FS_GCS_ENABLE"] == 5.0 and v.armed
    assert not any(m.get_type() == "PARAM_SET" for m in v.received)


def test_gcs_failsafe_off_in_the_mission_is_not_touched(small_mission):
    v, link, lines = make(small_mission, gcs_failsafe=False)
    v.heartbeat(0.0)
    v.ready(0.0)
    run(v, 0.0, 12.0)
    assert v.armed and not any(m.get_type().startswith("PARAM") for m in v.received)


def test_a_vehicle_that_never_answers_params_is_not_armed(small_mission):
    v, link, lines = make(small_mission)
    v.params = {}
    v.step = lambda now, _s=v.step: (link.outbox.__setitem__(slice(None), [
        m for m in link.outbox if not m.get_type().startswith("PARAM")]), _s(now))
    v.heartbeat(0.0)
    v.ready(0.0)
    run(v, 0.0, 60.0)
    assert not v.armed and link.state is State.FAILED


def test_a_vehicle_reporting_its_prearm_checks_is_armed_only_once_they_pass(small_mission):
    """ArduCopter's EKF can report a good position ~20 s before its pre-arm checks pass
    (SITL, docs/conformance.md): the SYS_STATUS pre-arm bit decides when it is there."""
    v, link, lines = make(small_mission)
    v.heartbeat(0.0)
    v.ready(0.0)  # good EKF flags
    bit = ML.MAV_SYS_STATUS_PREARM_CHECK
    v.feed(ML.MAVLink_sys_status_message(bit, bit, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0), 0.0)
    run(v, 0.0, 30.0)
    assert not v.armed and link.state is State.WAIT_READY
    v.feed(ML.MAVLink_sys_status_message(bit, bit, bit, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0), 30.0)
    run(v, 30.0, 10.0)
    assert v.armed
