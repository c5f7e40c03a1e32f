"""Resume a search from its log: `gcs-planner run MISSION --resume LOG.tlog`.

A planner that was killed (power cut, SIGKILL) leaves a tlog with every scan it took in and
its decision journal. Resuming rebuilds every agent by running the live search's own batch
function (`Search._batch`) over the logged scans in the logged batches, with its outputs
muted: the agents, their maps and random streams, the record, the claims and the coverage
are then exactly what the killed planner had, and every re-made decision is checked against
the journal (a log that does not replay with this mission is refused). Then the vehicles
are taken where they are: one that is flying is put back in GUIDED and goes on to the cell
it was last sent to (no take-off), one on the ground takes off first, one whose search had
ended goes home; the log is appended to. The threats found before the kill are in the first
fence each vehicle is sent.

Pure: it works on a `Runtime` and a `Timeline`; no I/O.
"""

from __future__ import annotations

from gcs_planner.live.runtime import Runtime
from gcs_planner.live.search import CompletedScan, Outputs
from gcs_planner.methods.acoapf.agent import Rule
from gcs_planner.methods.reports import threat_from_report
from gcs_planner.offline.replay import LogError, Timeline, effective_header
from swarm_common.grid import VehicleFrame
from swarm_common.mission import Mission

__all__ = ["check_log", "resume"]


def _muted(log) -> Outputs:
    def nothing(*args, **kwargs) -> None:
        return None

    return Outputs(fly_to=nothing, trigger_scan=nothing, journal=nothing, confirmed=nothing,
                   end=nothing, log=log, request_scan=nothing)


def check_log(tl: Timeline, mission: Mission) -> int:
    """The seed the log flew; LogError if the log is not this mission's or has no journal."""
    if not tl.journal:
        raise LogError(f"{tl.path}: no decision journal (SEARCH_DECISION) to resume from")
    if tl.second_run is not None:
        raise LogError(f"{tl.path}: holds more than one run (from record {tl.second_run[0]}: "
                       f"{tl.second_run[1]}); resume from the log of one")
    h = effective_header(tl, mission)
    if tl.header is not None and tl.header.mission_hash not in (
            None, mission.without_truth().fingerprint()):
        raise LogError(f"{tl.path}: the log flew another mission (fingerprints differ)")
    return h.seed


def resume(runtime: Runtime, tl: Timeline) -> int:
    """Bring `runtime` (new, for the log's mission and seed) to where the log stops; returns
    the number of decisions re-made. LogError if a re-made decision differs from the log."""
    search = runtime.search
    grid = search.grid
    out, search.out = search.out, _muted(lambda line: None)
    batches: list[list] = []
    for _, m in tl.journal:
        if batches and batches[-1][0].batch == m.batch:
            batches[-1].append(m)
        else:
            batches.append([m])
    decisions = 0
    try:
        for s in search.slots.values():  # a frame for the muted targets; the real one later
            s.frame = VehicleFrame(grid, runtime.mission.origin)
        for batch in batches:
            for m in batch:
                if m.rule == Rule.LOST:
                    search.drop(m.uav_sysid, "lost, in the log")
            members = []
            for m in batch:
                s = search.slots.get(m.uav_sysid)
                if m.rule == Rule.LOST or s is None or not s.active or s.done:
                    continue
                scan = tl.scans.get((m.uav_sysid, m.scan_seq))
                if scan is None or s.step != m.step:
                    raise LogError(f"{tl.path}: UAV {m.uav_sysid}'s step {m.step} cannot be "
                                   "rebuilt (its scan is not in the log)")
                threats = tuple(threat_from_report(grid, *th) for th in scan.threats)
                s.scan = CompletedScan(seq=scan.seq, cell=scan.cell, radius=scan.radius,
                                       detections=tuple(scan.detections), threats=threats)
                s.target = scan.cell
                members.append(s)
            if not members:
                continue
            search._batch(members, 0.0)
            for m in batch:
                s = search.slots.get(m.uav_sysid)
                if m.rule in (Rule.LOST, Rule.END) or s is None:
                    continue
                decisions += 1
                if s.target != (m.to_x, m.to_y):
                    raise LogError(f"{tl.path}: UAV {m.uav_sysid} at step {m.step} decides "
                                   f"{s.target}, the log says {(m.to_x, m.to_y)}: not this "
                                   "mission or seed")
            search.batch = max(search.batch, batch[0].batch + 1)
    finally:
        search.out = out
    # the threats learned before the kill go into every fence from the first upload on (a
    # vehicle's fence is replaced whole: one without them would drop what it held)
    for key in tl.scan_order:
        for ident, lat, lon, radius in tl.scans[key].threats:
            runtime.threats_seen.setdefault(ident, (int(lat), int(lon), float(radius)))
    # the positions logged before the kill: the whole mission's flight figures, not the
    # resumed part's alone (the gap between is the straight line the log shows)
    for sysid, pts in tl.tracks.items():
        runtime.tracks[sysid] = list(pts) + runtime.tracks.get(sysid, [])
    live = [s.step for s in search.slots.values() if s.active and not s.done]
    search.round_step = min(live) if live else search.round_step
    search.round_started = None
    for sysid, s in search.slots.items():
        s.frame, s.sent_at, s.target_local = None, None, None
        v = runtime.vehicles[sysid]
        v.resume = True
        if not s.active:
            v.state = v.state.__class__.FAILED  # lost before: stays out, never commanded
        elif s.done:  # its search had ended: home by RTL (it may be there already)
            s.route = []
            v.resume_done = True
    runtime.log(f"resumed from {tl.path}: {decisions} decisions re-made, round "
                f"{search.round_step}; taking the vehicles where they are")
    return decisions
