"""The live run: the runtime on real links and the wall clock, with a status line and signals.

`speedup` > 1 is for sped-up simulators: the planner's clock (the 1 Hz heartbeat, the
log's timestamps) then runs that many times faster than the wall, the pace the vehicles
were asked for. On a real vehicle it is 1. The runtime also gets the wall clock, and reads
each vehicle's own time from its messages: flight progress and start-up waits count the
vehicle's time, with floors of wall time, and a vehicle is lost only after seconds of
wall-clock silence (`protocol/clocks.py`), so a simulator that runs slower than asked (a
busy machine) makes the run slower, never lost or failed. The status line says so when
the vehicles fall behind (`vehicles at 14x of the 40x asked`), and the result gives their
achieved factor.

`view` (the browser view's feed, `gcs_planner.view`) is called with the runtime once per
loop turn and once more at the end with the summary; it must return at once (it copies what
it shows and never waits for a page).

Ctrl-C or SIGTERM: every flying vehicle is put into the safe mode asked for (RTL or LOITER),
the planner waits a few seconds for them to take it, then closes the log and exits 130.
"""

from __future__ import annotations

import dataclasses
import logging
import select
import signal
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from gcs_planner.live.runtime import Runtime
from gcs_planner.live.transport import MavutilLink
from gcs_planner.offline.tlog import TlogWriter
from gcs_planner.report.summary import summarize
from swarm_common.mission import Mission, Truth

__all__ = ["LiveResult", "run_live"]

FS_GCS_WALL_S = 3.0  # wall seconds of GCS silence before the failsafe, when sped up
FS_GCS_MAX_S = 120.0  # ArduCopter's largest FS_GCS_TIMEOUT

_LOG = logging.getLogger("gcs_planner")


@dataclass
class LiveResult:
    runtime: Runtime
    summary: dict
    interrupted: bool
    wall_seconds: float
    sim_seconds: float  # the vehicles' own time flown (the planner's clock if none showed it)
    achieved_speedup: float | None = None  # their time against the wall clock, the slowest's


def run_live(mission: Mission, links: Sequence[MavutilLink], *, seed: int,
             tlog: str | None = None, truth: Truth | None = None, speedup: float = 1.0,
             interrupt_action: str | None = None, max_seconds: float | None = None,
             status: Callable[[str], None] | None = None,
             log: Callable[[str], None] | None = None,
             view: Callable[[Runtime, dict | None], None] | None = None,
             signing_key: bytes | None = None, setup_signing: bool = False,
             prepare: Callable[[Runtime], None] | None = None,
             append: bool = False) -> LiveResult:
    """Fly the mission on `links` until every vehicle is done (or interrupted); with a
    `signing_key`, MAVLink 2 signing (see `Runtime`)."""
    wall0 = time.time()
    mono0 = time.monotonic()

    def now() -> float:  # the planner's clock: the wall clock at the asked speed-up
        return wall0 + (time.time() - wall0) * speedup

    def default_log(line: str) -> None:
        _LOG.info("[%8.1f s] %s", now() - wall0, line)

    log = log or default_log
    if speedup > 1:
        # the fence upload (protocol/fence.py) waits `command_timeout_s` of the planner's
        # clock: keep that to half a wall second at the asked pace. (The vehicle's own
        # time-outs count it in the vehicle's time, with their own wall floor.)
        p = mission.planner
        mission = dataclasses.replace(mission, planner=dataclasses.replace(
            p, command_timeout_s=max(p.command_timeout_s, 0.5 * speedup)))
    writer = TlogWriter(tlog, append=append) if tlog else None
    runtime = Runtime(mission.without_truth(), seed, log=log,
                      on_traffic=writer.write if writer else None,
                      signing_key=signing_key, setup_signing=setup_signing,
                      signing_clock=time.time)  # signing time is MAVLink's, not sped up
    runtime.now = now()
    if prepare is not None:  # e.g. a resumed search (gcs_planner.live.resume)
        prepare(runtime)
    for k, link in enumerate(links):
        runtime.add_link(k, link.name, datagram=link.datagram)
    fs_timeout = mission.planner.gcs_timeout_s
    if speedup > 1:
        # FS_GCS_TIMEOUT is in the vehicles' time; asked to run `speedup` times the wall,
        # three wall seconds of it (up to ArduCopter's largest, 120 s): a planner silent
        # that long is dead, not busy. vehicle-sim holds its clock for a GCS silent less
        # than that (FS_GCS_TIMEOUT / speedup of wall time), so a starved planner never
        # trips it there; ArduCopter SITL does not, and this margin is what it gets
        fs_timeout = max(fs_timeout or 5.0, min(FS_GCS_WALL_S * speedup, FS_GCS_MAX_S))
    if fs_timeout is not None:
        for v in runtime.vehicles.values():
            v.gcs_timeout_s = fs_timeout
    stop = {"signal": None}

    def on_signal(signum, frame):
        stop["signal"] = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    action = interrupt_action or mission.planner.interrupt_action
    interrupted_at = None
    last_status = 0.0
    fds = [fd for fd in (link.fileno() for link in links) if fd is not None]
    try:
        while True:
            t, wall = now(), time.monotonic() - mono0
            if stop["signal"] is not None and interrupted_at is None:
                interrupted_at = time.time()
                runtime.interrupt(action)
            for k, link in enumerate(links):
                for data, source in link.recv_from():
                    runtime.receive(k, data, t, source, wall)
            runtime.tick(t, wall)
            for k, data, dest in runtime.outgoing_addressed():
                links[k].send(data, dest)
            if runtime.finished or (interrupted_at is not None and runtime.all_safe()):
                break
            # wall clock: how long the operator waits for the vehicles to confirm
            if interrupted_at is not None and time.time() - interrupted_at > 5.0:
                log("interrupted: not every vehicle confirmed; exiting anyway")
                break
            if max_seconds is not None and time.time() - wall0 > max_seconds:
                log(f"stopping after {max_seconds:.0f} s of wall time")
                runtime.interrupt(action)
                interrupted_at = interrupted_at or time.time()
            if status is not None and time.time() - last_status >= 1.0:
                last_status = time.time()
                status(runtime.status(speedup))
            if view is not None:
                view(runtime, None)
            if fds:
                select.select(fds, [], [], 0.005)
            else:
                time.sleep(0.005)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if writer is not None:
            writer.close()
    runtime.record.stopped = interrupted_at is not None  # the summary ends where it stopped
    summary = summarize(runtime.record, truth, tracks=runtime.tracks_xy(),
                        events=mission.events)
    if view is not None:
        view(runtime, summary)
    vehicle_s = max((v.pace.vehicle_seconds for v in runtime.vehicles.values()), default=0.0)
    return LiveResult(runtime=runtime, summary=summary, interrupted=interrupted_at is not None,
                      wall_seconds=time.time() - wall0, sim_seconds=vehicle_s or now() - wall0,
                      achieved_speedup=runtime.achieved_speedup())
