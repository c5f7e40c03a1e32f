"""vehicle-sim's clock: `--speedup` is a ceiling (issue 18). The runner is driven here by a
fake wall clock with no links (nothing waits on the real clock): a stall of the process
slows the vehicles' clock instead of making it jump, and a ground station that falls
silent for less than a failsafe's worth of wall time is waited for, so a starved planner
trips neither DISARM_DELAY nor the GCS failsafe, while a dead one still trips the failsafe
in the vehicles' own time."""

from __future__ import annotations

from vehicle_sim.autopilot import TICK
from vehicle_sim.fleet import Fleet
from vehicle_sim.server import Runner
from vehicle_sim.testing import GroundStation, small_mission
from vehicle_sim.vehicle import Mode

SPEEDUP = 40.0


class FakeWall:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _runner() -> tuple[Fleet, Runner, FakeWall]:
    fleet = Fleet(small_mission(), seed=1)
    wall = FakeWall()
    return fleet, Runner(fleet, [], speedup=SPEEDUP, clock=wall), wall


def _turns(runner: Runner, wall: FakeWall, seconds: float, dt: float = 0.005,
           each=None) -> None:
    """Loop turns every `dt` of wall time for `seconds`; `each()` after every turn."""
    for _ in range(round(seconds / dt)):
        wall.t += dt
        runner.run_once(max_wait=0.0)
        if each is not None:
            each()


def test_a_stall_slows_the_clock_and_never_makes_it_jump():
    fleet, runner, wall = _runner()
    _turns(runner, wall, 0.5)  # 20 s of sim time, turn by turn
    before = runner.sim_done()
    assert 19.0 < before - runner.start_sim <= 20.0 + TICK
    wall.t += 2.0  # the process was not scheduled for two wall seconds (80 s at 40x)
    runner.run_once(max_wait=0.0)
    after = runner.sim_done()
    assert 0 < after - before <= 0.5 + TICK  # time not simulated, not a jump of 80 s
    assert all(v.time == after for v in fleet.vehicles.values())  # stepped to it, tick by tick
    _turns(runner, wall, 0.25)  # and on at the asked pace again
    assert abs(runner.sim_done() - after - 10.0) <= 2 * TICK


def test_a_starved_ground_station_is_waited_for_and_a_dead_one_trips_the_failsafe():
    fleet, runner, wall = _runner()
    gcs = GroundStation()
    v = fleet[1]
    sent = {"hb": None}

    def deliver(data: bytes) -> None:
        fleet.receive(1, data, runner.sim_now())

    def heartbeat_each_second() -> None:  # a ground station keeping up: 1 Hz of sim time
        if sent["hb"] is None or runner.sim_now() - sent["hb"] >= 1.0:
            sent["hb"] = runner.sim_now()
            deliver(gcs.heartbeat())

    _turns(runner, wall, 0.25, each=heartbeat_each_second)  # 10 s: the EKF is ready
    assert v.ekf_ready
    deliver(gcs.param_set(1, "FS_GCS_ENABLE", 1.0, 2))
    deliver(gcs.param_set(1, "FS_GCS_TIMEOUT", 120.0))
    deliver(gcs.set_mode(1, 4))
    deliver(gcs.arm(1))
    assert v.armed and v.mode == Mode.GUIDED
    last_hb = sent["hb"]

    # the planner starved for half a wall second: 20 s at 40x, twice DISARM_DELAY
    _turns(runner, wall, 0.5)
    assert v.armed, "disarmed by DISARM_DELAY while its ground station was only slow"
    assert runner.sim_done() - last_hb <= 4.0 + TICK  # the clock waited for it
    _turns(runner, wall, 0.05, each=heartbeat_each_second)  # it speaks again: on we go
    deliver(gcs.takeoff(1, 20.0))
    _turns(runner, wall, 0.5, each=heartbeat_each_second)
    assert v.armed and not v.vehicle.landed and v.position_ned[2] < -5.0

    # the planner dead: the clock waits FS_GCS_TIMEOUT / speedup of wall time (3 s), then
    # runs on, and the failsafe fires after FS_GCS_TIMEOUT of the vehicle's own time
    last_hb = sent["hb"]
    rtl = {}

    def watch() -> None:
        if v.mode == Mode.RTL and not rtl:
            rtl["sim"], rtl["wall"] = runner.sim_done(), wall.t

    start = wall.t
    _turns(runner, wall, 8.0, dt=0.01, each=watch)
    assert rtl, "the GCS failsafe never fired for a dead ground station"
    assert abs(rtl["sim"] - last_hb - 120.0) <= 1.0 + TICK
    assert 3.0 <= rtl["wall"] - start <= 3.0 + 120.0 / SPEEDUP + 0.5
