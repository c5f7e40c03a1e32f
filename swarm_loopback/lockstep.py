"""Planner, simulator and the whole MAVLink protocol in one process, in lockstep, no sockets.

A fake clock advances by `dt`; at each tick the simulated fleet steps to the new time, its
packets go through in-memory links to the runtime, the runtime ticks, and its packets go
back. Nothing waits on the wall clock, so a whole mission runs as fast as the CPU allows,
and the same mission and seed give the same run, packet for packet.

Options model the field's troubles: `drop` loses that fraction of packets in both
directions (seeded), `kill` silences vehicles at given times, `shared` puts every vehicle
on one link (like a mesh radio), `garbage` injects junk bytes on the links, `intercept`
(link index, packet) -> False drops chosen packets from the ground station, `stranger`
(now, fleet) is called every tick to act as someone else on the vehicles' links (another
ground station, a forger); `signing_key` / `vehicle_key` / `setup_signing` turn on MAVLink
signing in the planner / in the vehicles (provisioned before) / by SETUP_SIGNING.
`payload_drop` (a fraction, 0 for none) flies the vehicles as ArduCopters with no sensor of
their own and a search payload each (`vehicle_sim.payload`, component 100) between vehicle
and link, as `gcs-planner sitl` does, losing that fraction of its scan report datagrams
(`payloads` gives some of them ready-made, for a stranger to reach).
`view` is fed as `gcs_planner.live.run.run_live` feeds it: the runtime once per tick, then the
summary.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from gcs_planner.live.runtime import Runtime
from gcs_planner.live.transport import LoopbackEnd, loopback_pair
from gcs_planner.report.summary import summarize
from swarm_common.mission import Mission, MissionError

__all__ = ["EPOCH", "LockstepResult", "run_lockstep"]

EPOCH = 1_800_000_000.0  # the fake clock's start: a fixed Unix time, so logs are reproducible


@dataclass
class LockstepResult:
    runtime: Runtime
    fleet: object
    summary: dict
    sim_seconds: float
    log: list[str] = field(default_factory=list)
    payloads: dict = field(default_factory=dict)  # sysid -> its Payload, with payload_drop

    @property
    def record(self):
        return self.runtime.record


def run_lockstep(mission: Mission, seed: int, *, dt: float = 0.1, drop: float = 0.0,
                 shared: bool = False, kill: dict[int, float] | None = None,
                 garbage: float = 0.0, max_sim_seconds: float | None = None,
                 on_traffic: Callable[[float, bytes], None] | None = None,
                 intercept: Callable[[int, bytes], bool] | None = None,
                 echo_log: bool = False,
                 stranger: Callable[[float, object], None] | None = None,
                 view: Callable[[Runtime, dict | None], None] | None = None,
                 signing_key: bytes | None = None, vehicle_key: bytes | None = None,
                 setup_signing: bool = False, fleet=None, start: float | None = None,
                 prepare: Callable[[Runtime], None] | None = None,
                 payload_drop: float | None = None,
                 payloads: dict | None = None) -> LockstepResult:
    """Fly `mission` (with its truth, for the simulator) against the planner in lockstep.

    `fleet` and `start` go on with vehicles already flying (a restarted planner); `prepare`
    is given the new runtime before the first tick (e.g. `gcs_planner.live.resume.resume`)."""
    from vehicle_sim.fleet import Fleet

    if mission.truth is None:
        raise MissionError(f"mission {mission.name!r} has no truth for the simulator")
    lines: list[str] = []

    def log(line: str) -> None:
        lines.append(line)
        if echo_log:
            print(line)

    now = EPOCH if start is None else start
    if fleet is None:
        fleet = Fleet(mission, seed=seed, start_time=now, signing_key=vehicle_key,
                      builtin_sensor=payload_drop is None)
    given, payloads = payloads or {}, {}
    if payload_drop is not None:
        from vehicle_sim.payload import Payload

        if shared:
            raise MissionError("payloads sit on each vehicle's own link, not a shared one")
        payloads = {s: given.get(s) or Payload(mission, s, seed=seed, drop=payload_drop,
                                               signing_key=vehicle_key, now=now)
                    for s in fleet.vehicles}
    runtime = Runtime(mission.without_truth(), seed, log=log, on_traffic=on_traffic,
                      signing_key=signing_key, setup_signing=setup_signing)
    runtime.now = now
    if prepare is not None:
        prepare(runtime)
    gcs_ends: dict[int, LoopbackEnd] = {}
    vehicle_ends: dict[int, LoopbackEnd] = {}
    sysids = sorted(fleet.vehicles)
    if shared:
        g, v = loopback_pair("mesh", drop, seed)
        runtime.add_link(0, g.name)
        gcs_ends[0] = g
        vehicle_ends = {s: v for s in sysids}
    else:
        for k, s in enumerate(sysids):
            g, v = loopback_pair(f"uav{s}", drop, seed * 1000 + k)
            runtime.add_link(k, g.name)
            gcs_ends[k] = g
            vehicle_ends[s] = v
    junk = np.random.default_rng(seed + 7)
    kill = dict(kill or {})
    limit = max_sim_seconds or _default_limit(mission)
    while now - EPOCH < limit:
        now += dt
        fleet.step(now)
        if stranger is not None:
            stranger(now, fleet)
        for s in list(kill):
            if now - EPOCH >= kill[s]:
                fleet.vehicles[s].kill()
                del kill[s]
        for s, v in fleet.vehicles.items():
            p = payloads.get(s)
            if p is None:
                for data in v.outgoing():
                    vehicle_ends[s].send(data)
                continue
            p.touch(now)
            for data in v.outgoing():
                p.from_autopilot(data)
            _through(p, vehicle_ends[s], v, now)
        for k, g in gcs_ends.items():
            if garbage and junk.random() < garbage:
                runtime.receive(k, junk.bytes(int(junk.integers(1, 300))), now)
            for data in g.recv():
                runtime.receive(k, data, now)
        runtime.tick(now)
        for k, data in runtime.outgoing():
            if intercept is None or intercept(k, data):
                gcs_ends[k].send(data)
        for s in sysids:
            end = vehicle_ends[s]
            if shared:
                if s == sysids[0]:
                    for data in end.recv():
                        fleet.receive_shared(data, now)
            elif s in payloads:
                for data in end.recv():
                    payloads[s].from_gcs(data)
                _through(payloads[s], end, fleet.vehicles[s], now)
            else:
                for data in end.recv():
                    fleet.vehicles[s].receive(data, now)
        if view is not None:
            view(runtime, None)
        if runtime.finished:
            break
    else:
        log(f"lockstep: stopped at the {limit:.0f} s limit of simulated time")
    summary = summarize(runtime.record, mission.truth, tracks=runtime.tracks_xy(),
                        events=mission.events)
    if view is not None:
        view(runtime, summary)
    return LockstepResult(runtime=runtime, fleet=fleet, summary=summary,
                          sim_seconds=now - EPOCH, log=lines, payloads=payloads)


def _through(payload, end: LoopbackEnd, vehicle, now: float) -> None:
    """What a payload has for either side: to the link, and straight to its vehicle."""
    to_gcs, to_autopilot = payload.outgoing()
    for data in to_gcs:
        end.send(data)
    for data in to_autopilot:
        vehicle.receive(data, now)


def _default_limit(mission: Mission) -> float:
    """Generous simulated time for the whole mission: take-off, every step, the way home."""
    v = mission.vehicle
    step = 1.5 * mission.grid.cell_size / v.speed + 2 * v.speed / v.accel + 10.0
    width = max(mission.grid.cols, mission.grid.rows) * mission.grid.cell_size
    return 600.0 + mission.steps * step + 2 * width / v.speed
