"""Someone else's hand on a vehicle: a stranger's LAND, DISARM or position target.

Without signing, ArduCopter obeys any station (SYSID_ENFORCE 0): the planner must notice,
take that vehicle out of the search at once, never command it again, tell the operator who
was heard, let the others finish, and end the run with the exit code that says a search was
not completed.
"""

from __future__ import annotations

import pytest

from gcs_planner import cli
from gcs_planner.cli.live import finish_live
from gcs_planner.live.protocol.vehicle import State
from swarm_common.dialect import mavlink, new_codec
from swarm_loopback import EPOCH, run_lockstep

ML = mavlink()
STRANGER = 254  # another ground station's system id


def _stranger(at: float, target: int, make):
    """A station that sends `make(codec, target)` to UAV `target` once, `at` s in, after
    its own heartbeat (on the vehicle's link, so the planner can hear it too)."""
    codec = new_codec(STRANGER, ML.MAV_COMP_ID_MISSIONPLANNER)
    sent = {"done": False, "at": None}

    def act(now: float, fleet) -> None:
        if sent["done"] or now - EPOCH < at:
            return
        sent["done"], sent["at"] = True, now
        v = fleet.vehicles[target]
        hb = codec.heartbeat_encode(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)
        v.receive(hb.pack(codec), now)
        v.receive(make(codec, target).pack(codec), now)
        v._out.append(hb.pack(codec))  # the planner hears the stranger on that link

    return act, sent


def _land(codec, target):
    return codec.command_long_encode(target, 1, ML.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)


def _disarm(codec, target):  # forced: ArduCopter disarms in flight only with 21196
    return codec.command_long_encode(target, 1, ML.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196,
                                     0, 0, 0, 0, 0)


def _commands_to(record_packets, sysid, after):
    """Commands and targets the planner sent to `sysid` after time `after`."""
    out = []
    for t, data in record_packets:
        if t <= after:
            continue
        for msg in new_codec(1, 1).parse_buffer(data) or []:
            if msg.get_srcSystem() == 255 and getattr(msg, "target_system", None) == sysid \
                    and msg.get_type() in ("COMMAND_LONG", "SET_POSITION_TARGET_LOCAL_NED"):
                out.append((t, msg.get_type()))
    return out


@pytest.mark.parametrize("make, why", [(_land, "left GUIDED for LAND"),
                                       (_disarm, "disarmed")])
def test_a_strangers_command_takes_the_vehicle_out(small_mission, make, why):
    act, sent = _stranger(120.0, 1, make)
    packets: list[tuple[float, bytes]] = []
    live = run_lockstep(small_mission, 1, stranger=act,
                        on_traffic=lambda t, d: packets.append((t, d)))
    rt = live.runtime
    assert rt.vehicles[1].state is State.TAKEN_OVER
    assert any(f"UAV 1: TAKEN OVER in searching: {why}" in line for line in live.log)
    assert any(f"other ground stations heard: system {STRANGER}" in line for line in live.log)
    # not one command or target to UAV 1 once the take-over was seen (a heartbeat later)
    assert _commands_to(packets, 1, sent["at"] + 1.5) == []
    # the others finished their searches; the run ended (well before the time limit)
    for sysid in (2, 3):
        assert rt.vehicles[sysid].state is State.DONE
        assert len(live.record.vehicles[sysid].path) == small_mission.steps + 1
    assert rt.outcomes() == {1: "taken-over", 2: "completed", 3: "completed"}
    assert not rt.completed
    assert live.sim_seconds < 1500


def test_a_foreign_position_target_is_reported(small_mission):
    def target(codec, sysid):
        return codec.set_position_target_local_ned_encode(
            0, sysid, 1, ML.MAV_FRAME_LOCAL_NED, 0x0DF8, 700.0, 300.0, -30.0,
            0, 0, 0, 0, 0, 0, 0, 0)

    act, _ = _stranger(120.0, 3, target)
    live = run_lockstep(small_mission, 1, stranger=act)
    assert live.runtime.vehicles[3].foreign_targets >= 1
    assert any("UAV 3: flying to a position target this planner did not send: N 700.0 E 300.0"
               in line for line in live.log)


def test_exit_code_3_when_a_search_was_not_completed(small_mission, capsys):
    """The live command's exit code comes from the outcomes: lost -> 3, all done -> 0."""
    import argparse

    live = run_lockstep(small_mission, 1, kill={2: 150.0})

    class Result:
        runtime, summary, interrupted = live.runtime, live.summary, False
        wall_seconds = sim_seconds = 1.0

    args = argparse.Namespace(json=None, plot=None, tlog=None)
    assert finish_live(args, small_mission, Result) == cli.EXIT_INCOMPLETE == 3
    assert "not completed: UAV 2 lost" in capsys.readouterr().out
    undisturbed = run_lockstep(small_mission, 1)
    assert undisturbed.runtime.completed
    assert not any("TAKEN OVER" in line or "did not send" in line for line in undisturbed.log)
    Result.runtime = undisturbed.runtime
    assert finish_live(args, small_mission, Result) == 0
