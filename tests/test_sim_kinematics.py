"""The point-mass copter: limits, stopping on the target, independence of the caller's step."""

from __future__ import annotations

import math

import pytest

from vehicle_sim.kinematics import Body, wrap_pi
from vehicle_sim.testing import Lockstep, small_mission

DT = 0.05


def fly(body: Body, tn: float, te: float, speed: float, accel: float, limit: int = 100000):
    """Fly until arrival; the trace of (distance to target along the line, speed)."""
    trace = []
    for _ in range(limit):
        arrived = body.fly_to_xy(tn, te, speed, accel, DT)
        trace.append((math.hypot(tn - body.n, te - body.e), body.ground_speed))
        if arrived:
            return trace
    raise AssertionError("never arrived")


@pytest.mark.parametrize("dist", [0.3, 7.0, 100.0, 1000.0])
def test_straight_flight_stops_on_target_without_overshoot(dist):
    b = Body()
    trace = fly(b, dist, 0.0, 15.0, 2.5)
    assert (b.n, b.e, b.vn, b.ve) == (dist, 0.0, 0.0, 0.0)
    # never passes the target: north only ever grows towards it
    assert all(d >= 0 for d, _ in trace)
    speeds = [v for _, v in trace]
    assert max(speeds) <= 15.0 + 1e-9
    accels = [abs(b - a) / DT for a, b in zip([0.0] + speeds, speeds, strict=False)]
    # the acceleration limit holds, except the last tick's sub-tick stop
    assert max(accels[:-1]) <= 2.5 + 1e-6


def test_long_flight_cruises_at_the_speed_limit_and_takes_the_expected_time():
    b = Body()
    trace = fly(b, 0.0, 1000.0, 15.0, 2.5)
    assert max(v for _, v in trace) == pytest.approx(15.0)
    # 1000 m at 15 m/s with 6 s to accelerate and 6 s to brake: 1000/15 + 6 s
    assert len(trace) * DT == pytest.approx(1000 / 15 + 6.0, abs=0.3)


def test_vertical_limits_climb_and_descent_separately():
    b = Body()
    ticks = 0
    top = 0.0
    while not b.fly_to_down(-30.0, 2.5, 1.5, 1.0, DT):
        top = max(top, -b.vd)
        ticks += 1
    assert b.d == -30.0 and top == pytest.approx(2.5)
    low = 0.0
    while not b.fly_to_down(0.0, 2.5, 1.5, 1.0, DT):
        low = max(low, b.vd)
        assert b.d <= 0.0
    assert b.d == 0.0 and low == pytest.approx(1.5)


def test_never_below_ground():
    b = Body()
    b.d = -1.0
    for _ in range(100):
        b.descend(3.0, 2.0, DT)
        assert b.d <= 0.0
    assert b.on_ground and b.vd == 0.0


def test_yaw_turns_the_short_way_at_the_rate_limit():
    b = Body()
    b.yaw = math.radians(170)
    b.turn_to(math.radians(-170), math.radians(60), 1.0)
    assert math.degrees(wrap_pi(b.yaw)) == pytest.approx(-170.0)
    b.turn_to(0.0, math.radians(60), 1.0)
    assert math.degrees(b.yaw) == pytest.approx(-110.0)


def _flight(step: float) -> list[tuple[float, float, float]]:
    """GUIDED, arm and take off at t=4, a target at t=30; positions sampled at set times.
    The fleet is stepped every `step` seconds and at each event time."""
    ls = Lockstep(small_mission())
    fleet, gcs = ls.fleet, ls.gcs
    events = {4.0: [gcs.set_mode(1, 4), gcs.arm(1), gcs.takeoff(1, 20.0)],
              30.0: [gcs.goto_local(1, *fleet.vehicles[1].frame.local_of_cell((3, 2)), -20.0)]}
    samples = (33.3, 38.75, 60.0)
    times = sorted({round(k * step, 9) for k in range(int(61 / step))} | set(events)
                   | set(samples))
    out = []
    for t in times:
        fleet.step(t)
        for data in events.get(t, []):
            fleet.receive(1, data, t)
        if t in samples:
            out.append(fleet.vehicles[1].position_ned)
    return out


def test_results_do_not_depend_on_the_callers_step():
    """Stepped at 0.05 s or 0.35 s, the vehicle is in the same place at the same sim time."""
    fine, coarse = _flight(0.05), _flight(0.35)
    assert fine[-1][2] == pytest.approx(-20.0)
    assert fine[1] != fine[2]  # still moving at 38.75 s: the comparison means something
    assert fine == coarse
