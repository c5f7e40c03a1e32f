"""A stranger's position target is a take-over, as a stranger's mode change is.

Without signing, ArduCopter flies to any station's SET_POSITION_TARGET in GUIDED and says
nothing; only its POSITION_TARGET_LOCAL_NED feedback shows whose target it flies to (or the
command itself, on a shared link). Before, the planner logged one line, left the vehicle
where the stranger put it and waited for it at its round forever.
"""

from __future__ import annotations

import argparse

from gcs_planner import cli
from gcs_planner.cli.live import finish_live
from gcs_planner.live.protocol.vehicle import State
from swarm_common.dialect import mavlink, new_codec
from swarm_loopback import EPOCH, run_lockstep

ML = mavlink()
STRANGER = 254


def _targets(target: int, start: float, *, shared: bool = False, count: int = 20,
             every: float = 0.5):
    """A station that sends `count` SET_POSITION_TARGET_LOCAL_NED to UAV `target`, one
    every `every` s from `start` s in, to a point of its own. On a shared link (a mesh) the
    planner hears them; on the vehicle's own link it hears only the station's heartbeat."""
    codec = new_codec(STRANGER, ML.MAV_COMP_ID_MISSIONPLANNER)
    sent: list[float] = []

    def act(now: float, fleet) -> None:
        if len(sent) >= count or now - EPOCH < start + every * len(sent) - 1e-9:
            return
        sent.append(now)
        v = fleet.vehicles[target]
        hb = codec.heartbeat_encode(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)
        cmd = codec.set_position_target_local_ned_encode(
            0, target, 1, ML.MAV_FRAME_LOCAL_NED, 0x0DF8, 650.0, 420.0, -30.0,
            0, 0, 0, 0, 0, 0, 0, 0)
        for msg in (hb, cmd):
            v.receive(msg.pack(codec), now)
        v._out.append(hb.pack(codec))  # the planner hears the station on that link
        if shared:
            v._out.append(cmd.pack(codec))  # ... and on a mesh, its command too

    return act, sent


def _watch(sysid: int):
    """A view hook noting the tick at which UAV `sysid` was first taken over."""
    seen: dict[str, float] = {}

    def view(runtime, summary) -> None:
        if summary is None and "at" not in seen and \
                runtime.vehicles[sysid].state is State.TAKEN_OVER:
            seen["at"] = runtime.now

    return view, seen


def _exit_code(mission, live, capsys) -> tuple[int, str]:
    class Result:
        runtime, summary, interrupted = live.runtime, live.summary, False
        wall_seconds = sim_seconds = 1.0

    args = argparse.Namespace(json=None, plot=None, tlog=None)
    code = finish_live(args, mission, Result)
    return code, capsys.readouterr().out


def test_a_strangers_position_targets_take_the_vehicle_over(small_mission, capsys):
    """20 targets over 10 s to UAV 2 on its own link, from 120 s: UAV 2 is out within a
    few ticks of the first, its strip goes to its neighbours, the others finish, the run
    ends, exit 3."""
    act, sent = _targets(2, 120.0)
    view, seen = _watch(2)
    live = run_lockstep(small_mission, 1, stranger=act, view=view)
    rt = live.runtime
    assert sent and "at" in seen
    assert seen["at"] - sent[0] <= 1.0 + 1e-6, (seen, sent[0])  # the next echo, 2 Hz
    assert any("UAV 2: TAKEN OVER in searching: flying to a position target this planner "
               "did not send (N 650.0 E 420.0 D -30.0)" in line for line in live.log)
    assert any("UAV 2: taken over (flying to a position target" in line
               and f"other ground stations heard: system {STRANGER}" in line
               for line in live.log), live.log
    assert any("UAV 2: out of the search at step" in line for line in live.log)
    assert rt.outcomes() == {1: "completed", 2: "taken-over", 3: "completed"}
    for sysid in (1, 3):
        assert len(live.record.vehicles[sysid].path) == small_mission.steps + 1
    # UAV 2's strip was re-divided between its neighbours, who now hold the whole width
    strips = sorted(rt.search.slots[s].agent.strip() for s in (1, 3))
    assert strips[0][0] == 0 and strips[0][1] == strips[1][0]
    assert strips[1][1] == small_mission.grid.cols
    assert not live.log[-1].startswith("lockstep: stopped")  # it ended, not timed out
    code, out = _exit_code(small_mission, live, capsys)
    assert code == cli.EXIT_INCOMPLETE == 3
    assert "not completed: UAV 2 taken-over" in out


def test_a_strangers_target_seen_on_a_shared_link_names_the_sender(small_mission):
    act, sent = _targets(3, 120.0, shared=True, count=3)
    view, seen = _watch(3)
    live = run_lockstep(small_mission, 1, stranger=act, view=view, shared=True)
    assert seen["at"] - sent[0] <= 0.1 + 1e-6  # the tick it is heard
    who = f"system {STRANGER} component {ML.MAV_COMP_ID_MISSIONPLANNER} on mesh/gcs"
    assert any(f"UAV 3: TAKEN OVER in searching: SET_POSITION_TARGET_LOCAL_NED from {who}"
               in line for line in live.log), live.log
    assert any(f"UAV 3: taken over (SET_POSITION_TARGET_LOCAL_NED from {who}); seen "
               f"commanding it: {who} (SET_POSITION_TARGET_LOCAL_NED)" in line
               for line in live.log), live.log
    assert live.runtime.outcomes() == {1: "completed", 2: "completed", 3: "taken-over"}


def test_own_targets_never_look_like_a_strangers(small_mission):
    """The planner's own targets echo with float32 rounding, are resent and arrive late;
    packets are lost: none of it is a take-over."""
    for drop in (0.0, 0.1):
        live = run_lockstep(small_mission, 1, drop=drop)
        rt = live.runtime
        assert not any("TAKEN OVER" in line or "did not send" in line for line in live.log)
        assert all(v.foreign_targets == 0 and v.taken_over is None
                   for v in rt.vehicles.values()), drop
        assert rt.completed, (drop, rt.outcomes())


def test_which_echoes_are_a_strangers(small_mission):
    """VehicleLink alone: echoes of its own targets (float32, any of the last 8, late), an
    echo of the take-off target just after the first target went out, and a stranger's
    position, velocity and global targets."""
    from gcs_planner.live.protocol.vehicle import VehicleLink
    from swarm_common.geo import LatLon, ne_to_latlon

    timeout = small_mission.planner.command_timeout_s

    def searching():
        lines: list[str] = []
        v = VehicleLink(sysid=1, mission=small_mission, log=lines.append)
        v.state, v.origin, v.now = State.SEARCHING, LatLon(-35.36, 149.17), 100.0
        return v, lines

    def local(v, n, e, d, mask=0x0DF8, t=None):
        v.handle(ML.MAVLink_position_target_local_ned_message(
            0, ML.MAV_FRAME_LOCAL_NED, mask, n, e, d, 0.5, 0, 0, 0, 0, 0, 0, 0), t or v.now)

    def glob(v, n, e, t=None):
        ll = ne_to_latlon(v.origin, n, e)
        v.handle(ML.MAVLink_position_target_global_int_message(
            0, ML.MAV_FRAME_GLOBAL, 0x0DF8, int(round(ll.lat * 1e7)),
            int(round(ll.lon * 1e7)), 612.0, 0, 0, 0, 0, 0, 0, 0, 0), t or v.now)

    v, lines = searching()
    local(v, 0.0, 0.0, -30.0)                   # the take-off target, before any of ours
    v.fly_to(123.456789, -654.321, -30.0)
    local(v, 0.0, 0.0, -30.0, t=100.5)          # still the take-off's, in flight
    for k in range(9):                          # ours, ours again (float32), a ninth
        v.fly_to(100.0 + k, 0.0, -30.0)
    local(v, 108.0, 0.0, -30.0)                 # the latest: the vehicle took it up
    local(v, 101.0, 0.0, -30.0)                 # an earlier one of ours, late
    assert v.state is State.SEARCHING and lines == []
    local(v, 123.4568, -654.3210, -30.0)
    assert v.state is State.TAKEN_OVER          # the first is no longer among the last 8

    v, lines = searching()
    v.fly_to(123.456789, -654.321, -30.0)
    local(v, 0.0, 0.0, -30.0, t=100.0 + 2 * timeout - 0.1)   # within the grace: not yet
    glob(v, 123.456789, -654.321)                            # ours, as lat/lon
    local(v, 123.45679, -654.32098, -30.00001)               # ours in float32: seen
    assert v.state is State.SEARCHING and v.foreign_targets == 0 and lines == []
    local(v, 0.0, 0.0, -30.0)                                # now a stranger's
    assert v.state is State.TAKEN_OVER and v.foreign_targets == 1
    assert "flying to a position target this planner did not send (N 0.0 E 0.0 D -30.0)" \
        in v.taken_over

    v, _ = searching()
    v.fly_to(10.0, 10.0, -30.0)
    local(v, 10.0, 10.0, -30.0)
    local(v, 0.0, 0.0, 0.0, mask=0x0DC7)        # a velocity target: no position
    assert v.state is State.TAKEN_OVER and "velocity 0.5, 0.0, 0.0 m/s" in v.taken_over

    v, _ = searching()
    v.fly_to(10.0, 10.0, -30.0)
    glob(v, 10.0, 10.0)
    local(v, 10.0, 10.0, -30.0)
    glob(v, 300.0, 10.0)                        # a stranger's, seen as lat/lon
    assert v.state is State.TAKEN_OVER and "N 300.0 E 10.0" in v.taken_over
