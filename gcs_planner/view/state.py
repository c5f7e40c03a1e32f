"""What the browser view shows, as JSON-ready dicts. Pure: no socket, clock or thread.

Two sources give frames of one shape, so one page draws both:

- `LiveState.frame(runtime, ...)` copies what a running `Runtime` holds, the same state the
  planner decides on: each vehicle's last reported position, its link state, step, cell and
  target; the cells its scans covered; the threats its agents know; the cells confirmed;
  each link's counters. It keeps only what a frame needs beyond the runtime's own state (a
  short trail per vehicle, the coverage curve so far), updated incrementally, so a frame
  costs little even with 100 vehicles.
- `ReplayState.frame(t, ...)` rebuilds the same frame at any time of a mission log (a
  `replay.Timeline`), from the log alone; with the mission file, also each UAV's maps, from
  fresh agents fed the logged scans (`redecide.Rerun`, as `--redecide` does).

Every frame is whole (a page that connects late, or that missed frames, has everything).
Fields: `kind` (live or replay), `mission` (name, cols, rows, cell_size, steps, case, method,
uavs),
`t` (seconds since the start, the planner's clock), `clock` (the planner's clock itself, as
the tlog stamps packets), `span` (replay: the log's length),
`step`, `coverage` (fraction, Eq. 2), `curve` (coverage after each step so far), `spread`
(the headless mean and sd per step, where known), `searched` (base64 of the packed bits of
the cols x rows mask, index i * rows + j), `threats` ([x, y, radius] in mission metres),
`confirmed` ([i, j, true | false | null: not scored]), `vehicles` (id, x, y, heading in
degrees from north, state, mode, step, cell, target, trail), `rules` (decisions per rule),
`links` (name, rx, tx, lost, garbage), `maps` (per chosen UAV: its target-probability and
pheromone maps as base64 bytes 0..255), `final` (the summary's figures once the run is over).
The pieces both sources build a frame of (packed masks, scaled maps, headings, the coverage
grown scan by scan) are in `frames`.
"""

from __future__ import annotations

import bisect
import math
from collections import Counter, deque

import numpy as np

from gcs_planner.methods.acoapf.agent import Rule
from gcs_planner.report.summary import coverage_curve
from gcs_planner.view.frames import (
    RULE_NAMES,
    TRAIL,
    Coverage,
    heading_of,
    mission_info,
    packed_bits,
    scaled_bytes,
    scored,
    target_cells,
)
from swarm_common import SwarmError
from swarm_common.geo import LatLon
from swarm_common.grid import GridFrame
from swarm_common.mission import Mission, Truth

__all__ = ["LiveState", "ReplayState", "spread_of_bench"]


# the row labels `gcs-planner bench` gives each search method
def spread_of_bench(data: dict, mission: Mission, source: str = "bench JSON") -> dict | None:
    """The headless spread of coverage per step from `gcs-planner bench --json` output.

    The runs of the method the mission flies (for the paper's rules, of its case). Raises
    ValueError (naming `source`) when the runs are of another mission; returns None when
    none of the runs is of that method.
    """
    if not isinstance(data, dict) or not isinstance(data.get("rows"), list):
        raise ValueError(f"{source}: rows: missing (not a `gcs-planner bench --json` file)")
    if data.get("mission") != mission.name:
        raise ValueError(f"{source}: mission: {data.get('mission')!r} is not the mission "
                         f"flown ({mission.name!r})")
    from gcs_planner.offline.bench import METHODS  # the labels the bench wrote its rows under

    label = next((m.label for m in METHODS if m.method == mission.method
                  and (m.method != "acoapf" or m.case == mission.case)), mission.method)
    curves = [r["coverage_curve"] for r in data["rows"] if isinstance(r, dict)
              and str(r.get("method", "")).lower() == label.lower() and r.get("coverage_curve")]
    if not curves:
        return None
    n = min(len(c) for c in curves)
    a = np.array([c[:n] for c in curves], dtype=float)
    return {"label": f"headless {label}, {len(curves)} seeds", "runs": len(curves),
            "mean": [round(float(v), 5) for v in a.mean(axis=0)],
            "sd": [round(float(v), 5) for v in (a.std(axis=0, ddof=1) if len(curves) > 1
                                                else np.zeros(n))]}


class LiveState:
    """Frames of a running `Runtime` (call `frame` from the loop that owns the runtime)."""

    def __init__(self, mission: Mission, *, truth: Truth | None = None,
                 spread: dict | None = None):
        self.mission = mission
        self.grid = GridFrame(mission.grid, mission.origin)
        self.spread = spread
        self._targets = target_cells(truth, mission.grid.cell_size)
        self._trails: dict[int, deque] = {}
        self._coverage = Coverage(mission.grid.cols, mission.grid.rows, mission.grid.cell_size)
        self._scans = 0
        self._heading: dict[int, float] = {}
        self._at: dict[int, tuple[float, float]] = {}
        self._info = mission_info(mission.name, mission.grid.cols, mission.grid.rows,
                                  mission.grid.cell_size, mission.steps, mission.case,
                                  [u.sysid for u in mission.uavs], mission.method)

    def update(self, runtime) -> None:
        """Take in what changed since the last call: new scans, each vehicle's position."""
        record = runtime.record
        for s in record.scans[self._scans:]:
            self._coverage.add(s.step, s.cell, s.radius)
        self._scans = len(record.scans)
        for sysid in runtime.vehicles:
            track = runtime.tracks.get(sysid)
            if not track:
                continue
            _, lat, lon, _ = track[-1]
            x, y = self.grid.xy_of_latlon(LatLon(lat, lon))
            x, y = round(x, 2), round(y, 2)
            self._at[sysid] = (x, y)
            trail = self._trails.setdefault(sysid, deque(maxlen=TRAIL))
            if not trail or math.hypot(x - trail[-1][0], y - trail[-1][1]) > 1.0:
                trail.append([x, y])
                h = heading_of(trail)
                if h is not None:
                    self._heading[sysid] = h

    def frame(self, runtime, *, t0: float, summary: dict | None = None,
              maps_for=()) -> dict:
        """The whole picture now; `t0` is the run's start on the runtime's clock."""
        self.update(runtime)
        search, record = runtime.search, runtime.record
        vehicles = []
        threats: dict = {}
        for sysid, v in runtime.vehicles.items():
            slot = search.slots.get(sysid)
            agent = getattr(slot, "agent", None)
            threats.update(getattr(agent, "threats", {}))
            x, y = self._at.get(sysid, (None, None))
            vehicles.append({
                "id": sysid, "x": x, "y": y, "alt": round(v.relative_alt, 1),
                "heading": round(self._heading.get(sysid, 0.0), 1),
                "state": v.state.value, "mode": v.mode_name if v.custom_mode is not None else "",
                "armed": v.armed,
                "step": slot.step if slot else 0,
                "cell": list(slot.cell) if slot else None,
                "target": (list(slot.target) if slot is not None
                           and (not slot.done or slot.route) else None),
                "trail": list(self._trails.get(sysid, ()))})  # points are never changed
        rules = Counter()
        for rv in record.vehicles.values():
            rules.update(RULE_NAMES.get(r, str(r)) for r in rv.rules)
        curve = self._coverage.curve
        final = None
        if summary is not None:
            curve = summary["coverage_curve"]
            final = {k: summary.get(k) for k in ("coverage", "targets_found", "targets_total",
                                                 "false_targets", "threat_incursions",
                                                 "collisions", "vehicles_lost")}
        maps = {}
        for sysid in maps_for:
            slot = search.slots.get(sysid)
            agent = getattr(slot, "agent", None)
            tpm, pher = getattr(agent, "tpm", None), getattr(agent, "pheromone", None)
            if tpm is None or pher is None:
                continue
            maps[str(sysid)] = {"tpm": scaled_bytes(tpm.full(slot.step), 0.0, 1.0),
                                "pheromone": scaled_bytes(pher.full(), pher.lo, pher.hi),
                                "pheromone_range": [pher.lo, pher.hi]}
        return {
            "kind": "live", "mission": self._info, "t": round(runtime.now - t0, 2),
            "clock": runtime.now,
            "span": None, "step": search.round_step, "coverage": search.coverage(),
            "curve": [round(c, 5) for c in curve], "spread": self.spread,
            "searched": packed_bits(self._coverage.seen),
            "threats": [[round(k.x, 1), round(k.y, 1), round(k.radius, 1)]
                        for _, k in sorted(threats.items())],
            "confirmed": scored((c for _, _, c in record.confirmations),
                                self._targets if summary is not None else None),
            "vehicles": vehicles, "rules": {n: rules.get(n, 0) for n in RULE_NAMES.values()},
            "links": [{"name": k.name, "rx": getattr(k, "rx", 0), "tx": getattr(k, "tx", 0),
                       "lost": getattr(k, "lost", 0), "garbage": k.garbage}
                      for k in runtime.links.values()],
            "maps": maps, "maps_available": True, "final": final}


class ReplayState:
    """Frames of a mission log at any time: `frame(t)`, t in seconds from the log's start."""

    def __init__(self, timeline, mission: Mission | None = None, *, spread: dict | None = None):
        from gcs_planner.offline.redecide import Rerun
        from gcs_planner.offline.replay import effective_header, grid_of, record_of

        tl = timeline
        h = effective_header(tl, mission)
        self.grid = grid_of(h)
        self.spread = spread
        self.t0 = tl.first_t or 0.0
        self.span = round((tl.last_t or self.t0) - self.t0, 3)
        record = record_of(tl, mission)
        self.curve = coverage_curve(record)
        truth = mission.truth if mission is not None else None
        self._targets = target_cells(truth, h.cell_size)
        sysids = sorted(set(record.vehicles) | set(tl.tracks))
        self._info = mission_info(h.name, h.cols, h.rows, h.cell_size, h.steps, h.case, sysids,
                                  getattr(h, "method", "acoapf"))
        # the steps in log order: (t, sysid, step, cell, radius, to, rule)
        entries = []
        if tl.journal:
            for _, m in tl.journal:
                scan = tl.scans.get((m.uav_sysid, m.scan_seq))
                radius = scan.radius if scan is not None else h.sensor_radius
                entries.append((float(m._timestamp), m.uav_sysid, m.step, (m.from_x, m.from_y),
                                radius, (m.to_x, m.to_y), int(m.rule)))
        else:
            count: Counter = Counter()
            for key in tl.scan_order:
                scan = tl.scans[key]
                entries.append((scan.t, scan.sysid, count[scan.sysid], scan.cell, scan.radius,
                                None, None))
                count[scan.sysid] += 1
        entries.sort(key=lambda e: e[0])
        self._entries = entries
        self._times = [e[0] for e in entries]
        # the index of the first step whose scan covered each cell: a frame's mask is one test
        big = len(entries) + 1
        self._seen_at = np.full((h.cols, h.rows), big, dtype=np.int64)
        cover = Coverage(h.cols, h.rows, h.cell_size)
        self._rules = []
        self._step_at = []
        rules: Counter = Counter()
        top = 0
        for n, (_, _, step, cell, radius, _, rule) in enumerate(entries):
            if rule != int(Rule.LOST):
                before = cover.seen.copy()
                cover.add(step, cell, radius)
                self._seen_at[cover.seen & ~before] = n
                if rule in RULE_NAMES:
                    rules[RULE_NAMES[rule]] += 1
                top = max(top, step + (1 if rule in RULE_NAMES else 0))
            self._rules.append(dict(rules))
            self._step_at.append(top)
        when = {}
        for t, sysid, step, *_ in entries:
            when.setdefault((sysid, step), t)
        self._confirmed = sorted(
            (when.get((sysid, step), tl.last_t or self.t0), cell)
            for step, sysid, cell, _ in tl.confirmations)
        seen_threats: dict[int, tuple] = {}
        for key in tl.scan_order:
            scan = tl.scans[key]
            for ident, lat, lon, radius in scan.threats:
                if ident not in seen_threats:
                    x, y = self.grid.xy_of_latlon(LatLon(lat * 1e-7, lon * 1e-7))
                    seen_threats[ident] = (scan.t, [round(x, 1), round(y, 1), round(radius, 1)])
        self._threats = sorted(seen_threats.values(), key=lambda v: v[0])
        self._tracks = {}
        self._kept: dict[int, list[int]] = {}  # track points a trail is drawn through
        for sysid, pts in tl.tracks.items():
            ts = np.array([p[0] for p in pts])
            xy = np.array([self.grid.xy_of_latlon(LatLon(p[1], p[2])) for p in pts])
            self._tracks[sysid] = (ts, xy, np.array([p[3] for p in pts]))
            kept = [0]
            for i in range(1, len(xy)):
                if math.hypot(*(xy[i] - xy[kept[-1]])) > h.cell_size / 4:
                    kept.append(i)
            self._kept[sysid] = kept
        self._modes = {s: ([m[0] for m in ms], ms) for s, ms in tl.modes.items()}
        self._per_vehicle: dict[int, tuple[list, list]] = {}
        for e in entries:
            times, mine = self._per_vehicle.setdefault(e[1], ([], []))
            times.append(e[0])
            mine.append(e)
        self._confirmed_t = [c[0] for c in self._confirmed]
        # the agents' maps: fresh agents fed the logged batches (needs the mission's
        # parameters); a batch counts from the time of its last journal entry
        self._rerun = Rerun(tl, mission) if mission is not None and tl.journal else None
        self._batch_t = ([max(float(m._timestamp) for _, m in b) for b in self._rerun.batches]
                         if self._rerun is not None else [])

    def _vehicle(self, sysid: int, t: float) -> dict:
        x = y = None
        alt = 0.0
        trail: list = []
        heading = 0.0
        track = self._tracks.get(sysid)
        if track is not None:
            ts, xy, alts = track
            k = int(np.searchsorted(ts, t, side="right"))
            if k > 0:
                x, y = (round(float(v), 2) for v in xy[k - 1])
                alt = round(float(alts[k - 1]), 1)
                kept = self._kept[sysid]
                n = bisect.bisect_left(kept, k)
                idx = kept[max(0, n - TRAIL + 1):n]
                pts = [xy[i] for i in idx] + ([xy[k - 1]] if idx[-1] != k - 1 else [])
                trail = [[round(float(a), 2), round(float(b), 2)] for a, b in pts]
                heading = heading_of(trail) or 0.0
        mode, armed = "", False
        modes = self._modes.get(sysid)
        if modes is not None:
            k = bisect.bisect_right(modes[0], t)
            if k > 0:
                _, mode, armed = modes[1][k - 1]
        times, mine = self._per_vehicle.get(sysid, ([], []))
        k = bisect.bisect_right(times, t)
        last = mine[k - 1] if k > 0 else None
        if last is None:
            state = "climbing" if armed else "connecting"
            step, cell, target = 0, None, None
        else:
            _, _, step, cell, _, to, rule = last
            if rule == int(Rule.LOST):
                state = "lost"
            elif rule == int(Rule.END):
                state = "returning" if armed else "done"
            else:
                state = "searching"
            target = list(to) if rule in RULE_NAMES else None
            step = step + 1 if rule in RULE_NAMES else step
            cell = list(cell)
        return {"id": sysid, "x": x, "y": y, "alt": alt, "heading": round(heading, 1),
                "state": state, "mode": mode, "armed": armed, "step": step, "cell": cell,
                "target": target, "trail": trail}

    def _maps(self, at: float, maps_for) -> dict:
        rerun = self._rerun
        if rerun is None or not maps_for:
            return {}
        n = bisect.bisect_right(self._batch_t, at)
        if n < rerun.done:  # going back: start again (a whole paper mission takes ~1 s)
            rerun.reset()
        try:
            while rerun.done < n:
                rerun.step()
        except SwarmError:  # a scan the journal names is missing: no maps past it
            self._rerun = None
            return {}
        out = {}
        for sysid in maps_for:
            agent = rerun.agents.get(sysid)
            tpm, pher = getattr(agent, "tpm", None), getattr(agent, "pheromone", None)
            if tpm is not None and pher is not None:
                out[str(sysid)] = {"tpm": scaled_bytes(tpm.full(rerun.steps[sysid]), 0.0, 1.0),
                                   "pheromone": scaled_bytes(pher.full(), pher.lo, pher.hi),
                                   "pheromone_range": [pher.lo, pher.hi]}
        return out

    def frame(self, t: float, maps_for=()) -> dict:
        """The whole picture `t` seconds into the log (clamped to the log); the maps of the
        UAVs in `maps_for` as their agents, re-run on the logged scans, had them then."""
        t = min(max(t, 0.0), self.span)
        at = self.t0 + t
        n = bisect.bisect_right(self._times, at)
        mask = self._seen_at < n
        step = self._step_at[n - 1] if n else 0
        k = bisect.bisect_right(self._confirmed_t, at)
        threats = [v for when, v in self._threats if when <= at]
        return {
            "kind": "replay", "mission": self._info, "t": round(t, 3), "clock": at,
            "span": round(self.span, 3), "step": step,
            "coverage": float(np.count_nonzero(mask)) / mask.size,
            "curve": [round(c, 5) for c in self.curve[: step + 1]], "spread": self.spread,
            "searched": packed_bits(mask), "threats": threats,
            "confirmed": scored((c for _, c in self._confirmed[:k]), self._targets),
            "vehicles": [self._vehicle(s, at) for s in self._info["uavs"]],
            "rules": {name: (self._rules[n - 1].get(name, 0) if n else 0)
                      for name in RULE_NAMES.values()},
            "links": [], "maps": self._maps(at, maps_for),
            "maps_available": self._rerun is not None, "final": None}
