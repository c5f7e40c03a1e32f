"""The live decision loop: rounds of ACOAPF decisions over vehicles that report asynchronously.

Pure: it is told what arrived (`scan_complete`, vehicles' positions through `VehicleLink`)
and what time it is, and it asks the runtime to send targets and journal entries through
the `Outputs` it is given.

How it works. Every UAV in the search has a step counter. Round k waits until every UAV at
step k has arrived at its target cell (within arrive_radius, by its own LOCAL_POSITION_NED)
and the scan of that cell has come in. Then the round is one *batch*, processed exactly as
`gcs_planner.offline.headless` processes a step: every agent takes its own scan and then those of
the UAVs within communication range, in system-id order; then the UAVs decide in system-id
order, each seeing the cells and claims of the neighbours in range; each target goes out
as SET_POSITION_TARGET_LOCAL_NED in that vehicle's own frame, with a SEARCH_DECISION journal
entry. So with no vehicle late, the live run makes the headless run's decisions.

A round waits at most `round_timeout_s` for its slowest UAV (lost vehicles are dropped at
once): then the others go on, and the late UAV decides on its own, in a batch of one, as
soon as it is ready. That wait is in the late UAV's own time (`time_boot_ms`, see
`protocol.clocks`): a vehicle whose simulator runs slower than asked has not had its time
yet; one that is dead is lost by its silence (the wall clock) and dropped. A UAV at a cell
with no scan in after a while, or told to hold its cell, is asked for one
(MAV_CMD_DO_DIGICAM_CONTROL). A target not taken up (no echo within a metre, no motion
towards it) is sent again.

A lost datagram changes nothing: a scan asked for again is the same scan, resent, never a
new sensor draw. A scan taken on passing the cell centre that did not arrive is asked for
with REQUEST_MESSAGE(SEARCH_SCAN, latest) of the component that reports the scans (the
autopilot in vehicle-sim, a payload's camera component on ArduCopter); a shot the planner
triggered (a UAV holding its cell) carries a command identity (DIGICAM_CONTROL param6,
1..255), and asking again with the same identity gets that shot's scan again (MAVLink: a
command sent several times with one identity is carried out once). Only if the latest scan
is not of this cell is a new shot triggered.

Which clock. Every wait here is flight progress, counted in that vehicle's own time with a
floor of wall time (`VehicleLink.waited`): a target not taken up (`command_timeout_s`), a
scan that does not come (twice that), the round (`round_timeout_s`, and
`startup_timeout_s` more for the first, with the start-up floor). The planner's clock only
stamps what is recorded (`round_times`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from gcs_planner.live.protocol.clocks import REPLY_WALL_S, STARTUP_WALL_S, Mark, waited
from gcs_planner.live.protocol.vehicle import State, VehicleLink
from gcs_planner.methods.acoapf.agent import Agent, KnownThreat, Observation, Rule
from gcs_planner.methods.batch import share_and_decide
from gcs_planner.methods.homing import safe_route
from gcs_planner.methods.reports import observation
from gcs_planner.report.record import MissionRecord, ScanRecord
from swarm_common.events import silent_at
from swarm_common.grid import Cell, GridFrame, VehicleFrame, footprint_offsets
from swarm_common.mission import Mission

__all__ = ["CompletedScan", "Outputs", "Search", "Slot"]

RETURN_LEVEL_STEP_M = 10.0  # homing levels: search altitude + 10, 20 .. 50 m


@dataclass(frozen=True)
class CompletedScan:
    """A SEARCH_SCAN with all its parts, and the threats reported with it."""

    seq: int
    cell: Cell
    radius: float
    detections: tuple[Cell, ...]
    threats: tuple[KnownThreat, ...]


@dataclass
class Outputs:
    """What the loop asks of the runtime."""

    fly_to: Callable[[int, Cell, float], None]  # sysid, cell, altitude above launch
    trigger_scan: Callable[[int, int], None]  # sysid, command identity (1..255)
    journal: Callable[..., None]  # (sysid, batch, step, scan_seq, from, to, rule, coverage)
    confirmed: Callable[[int, int, Cell, float], None]  # sysid, step, cell, probability
    end: Callable[[int], None]
    log: Callable[[str], None]
    # sysid: resend your latest scan; False when that vehicle cannot (then a shot is taken)
    request_scan: Callable[[int], bool] | None = None


@dataclass
class Slot:
    """One UAV's place in the search."""

    sysid: int
    agent: Agent
    link: VehicleLink
    cell: Cell  # the cell of the last scan taken in
    target: Cell  # where it was last sent
    step: int = 0
    claim: Cell | None = None  # set while flying to a decided cell
    last_seq: int = -1
    scan: CompletedScan | None = None
    sent_at: Mark | None = None
    sent_distance: float = math.inf
    target_ok: bool = False
    resends: int = 0
    arrived_at: Mark | None = None
    scan_asked_at: Mark | None = None
    scan_asks: int = 0  # triggers sent for the scan awaited at this cell
    blind: bool = False  # the scan never came: decide without it
    done: bool = False
    active: bool = True
    frame: VehicleFrame | None = None
    home: Cell | None = None  # launch cell
    launch_xy: tuple[float, float] | None = None  # where it stands in it (mission home), if given
    route: list[Cell] = field(default_factory=list)  # way home still to fly, after the search
    altitude: float = 0.0  # of the current target, above launch
    shot: int | None = None  # identity of the shot triggered for this step, if any
    shots: int = 0  # shots triggered so far (the identities cycle 1..255)
    latest_asked: bool = False  # the latest scan was asked for at this cell
    latest_stale: bool = False  # ... and it was of another cell: a new shot is needed
    target_local: tuple[float, float] | None = None  # target in its own frame, set on send


@dataclass
class Search:
    mission: Mission
    grid: GridFrame
    record: MissionRecord
    out: Outputs
    slots: dict[int, Slot] = field(default_factory=dict)
    round_step: int = 0
    round_started: float | None = None  # the planner's clock (as recorded)
    # the round's start on each member's clocks: its wait for a late UAV is in that UAV's time
    round_marks: dict[int, Mark] = field(default_factory=dict)
    batch: int = 0
    _seen: np.ndarray | None = None
    _seen_count: int = 0
    round_times: list[float] = field(default_factory=list)  # when each round was decided
    _now: float = 0.0  # the planner's clock and the wall clock at the last tick
    _wall: float = 0.0

    # ------------------------------------------------------------------ inputs
    def add(self, slot: Slot) -> None:
        self.slots = dict(sorted({**self.slots, slot.sysid: slot}.items()))

    def scan_complete(self, sysid: int, scan: CompletedScan) -> None:
        s = self.slots.get(sysid)
        if s is None or not s.active or s.done:
            return
        old = scan.seq <= s.last_seq and not (s.last_seq - scan.seq > 30000)  # uint16 wrap
        if old or scan.cell != s.target:
            # the answer to "your latest scan" is not of this cell: none was taken here
            s.latest_stale = s.latest_stale or s.latest_asked
            if not old:
                self.out.log(f"UAV {sysid}: scan {scan.seq} of cell {scan.cell} while bound "
                             f"for {s.target}: not used")
            return
        s.scan = scan

    def drop(self, sysid: int, why: str) -> None:
        """A vehicle left the search (lost or failed): journal it, stop counting on it."""
        s = self.slots.get(sysid)
        if s is None or not s.active or s.done:
            return
        s.active = False
        self.record.vehicles[sysid].lost_step = s.step
        self.out.journal(sysid, self._next_batch(), s.step, max(s.last_seq, 0), s.cell, s.cell,
                         Rule.LOST, s.agent.known_coverage())
        self.out.log(f"UAV {sysid}: out of the search at step {s.step} ({why})")

    # ------------------------------------------------------------------ helpers
    def _next_batch(self) -> int:
        b = self.batch
        self.batch += 1
        return b

    def _searching(self, s: Slot) -> bool:
        return s.active and not s.done and s.link.state is State.SEARCHING

    def _position_ok(self, s: Slot) -> bool:
        if s.target_local is None or s.link.local is None:
            return False
        n, e = s.target_local
        return s.link.distance_to_local(n, e) <= self.mission.arrive_radius

    def _ready(self, s: Slot) -> bool:
        return self._searching(s) and (s.scan is not None or s.blind) and self._position_ok(s)

    def _send_target(self, s: Slot, now: float) -> None:
        if not s.altitude:
            s.altitude = self.mission.flight.altitude
        if s.step == 0 and s.launch_xy is not None and s.target == s.home and not s.done:
            s.target_local = s.frame.local_of_xy(*s.launch_xy)  # the launch scan where it is
        else:
            s.target_local = s.frame.local_of_cell(s.target)
        self.out.fly_to(s.sysid, s.target, s.altitude)
        s.sent_at = self._mark(s)
        s.target_ok = False
        s.sent_distance = s.link.distance_to_local(*s.target_local)

    # ------------------------------------------------------------------ the loop
    def _mark(self, s: Slot) -> Mark:
        """Now on the three clocks, for a time-out of UAV `s` (`protocol.clocks`)."""
        return Mark(self._now, self._wall, s.link.vtime)

    def _waited(self, s: Slot, mark: Mark, limit: float, floor: float = REPLY_WALL_S) -> bool:
        """`limit` seconds of UAV `s`'s own time since `mark`, at least min(limit, floor) of
        wall time."""
        return waited(mark, limit, planner=self._now, wall=self._wall, vehicle=s.link.vtime,
                      floor=floor)

    def tick(self, now: float, wall: float | None = None) -> None:
        """The rounds at `now` (the planner's clock) and `wall` (default `now`)."""
        self._now = now
        self._wall = now if wall is None else wall
        for s in self.slots.values():
            if s.frame is None and s.route and s.link.state is State.SEARCHING:
                s.frame = VehicleFrame(self.grid, s.link.origin)  # resumed on its way home
                self._send_target(s, now)
            if s.route and s.link.state is State.SEARCHING:
                self._fly_home(s, now)
            if not (s.active and not s.done):
                continue
            if s.link.state in (State.LOST, State.FAILED, State.TAKEN_OVER):
                self.drop(s.sysid, s.link.state.value)
                continue
            if s.link.state is not State.SEARCHING:
                continue
            if s.frame is None:
                s.frame = VehicleFrame(self.grid, s.link.origin)
                self._send_target(s, now)
            self._upkeep(s, now)
        self._rounds(now)

    def _go_home(self, s: Slot, now: float) -> None:
        """The search is over for this UAV: fly it home clear of every known threat."""
        if s.frame is None:  # never reached the search (still climbing): plain RTL
            self.out.end(s.sysid)
            return
        threats: dict = {}
        for other in self.slots.values():
            threats.update(other.agent.threats)
        s.route = safe_route(s.cell, s.home, threats.values(), cols=self.grid.cols,
                             rows=self.grid.rows, cell_size=self.grid.cell_size,
                             margin=self.mission.acoapf.d_0)
        # homing UAVs fly above the search, on one of five levels, clear of those searching
        k = sorted(self.slots).index(s.sysid)
        s.altitude = self.mission.flight.altitude + RETURN_LEVEL_STEP_M * (1 + k % 5)
        self.out.log(f"UAV {s.sysid}: search over; flying home via {len(s.route)} waypoint(s) "
                     f"at {s.altitude:.0f} m")
        s.target = s.route[0]
        self._send_target(s, now)

    def _fly_home(self, s: Slot, now: float) -> None:
        self._keep_target(s, now)
        if self._position_ok(s):
            s.route.pop(0)
            if s.route:
                s.target = s.route[0]
                self._send_target(s, now)
            else:
                self.out.end(s.sysid)

    def _keep_target(self, s: Slot, now: float) -> None:
        """Resend a target not taken up (no echo within a metre, no motion towards it)."""
        timeout = self.mission.planner.command_timeout_s
        n, e = s.target_local
        if not s.target_ok:
            echo = s.link.target_echo
            # motion counts only when clearly towards the target: a vehicle still settling
            # on its last cell creeps a little whichever way
            progress = max(5.0, 0.25 * self.grid.cell_size)
            moved = s.sent_distance - s.link.distance_to_local(n, e) > progress
            if (echo is not None and math.hypot(echo[0] - n, echo[1] - e) < 1.0) or moved \
                    or self._position_ok(s):
                s.target_ok = True
            elif s.sent_at is not None and self._waited(s, s.sent_at, timeout):
                s.resends += 1
                if s.resends % 5 == 1:
                    self.out.log(f"UAV {s.sysid}: target {s.target} not taken up, sending again")
                self._send_target(s, now)

    def _upkeep(self, s: Slot, now: float) -> None:
        """Keep the target; ask for a scan that does not come."""
        timeout = self.mission.planner.command_timeout_s
        self._keep_target(s, now)
        if self._position_ok(s) and s.scan is None:
            if s.arrived_at is None:
                s.arrived_at = self._mark(s)
            asked = s.scan_asked_at if s.scan_asked_at is not None else s.arrived_at
            if not s.blind and self._waited(s, asked, 2 * timeout):
                if s.scan_asks >= self.mission.planner.scan_retries:
                    self.out.log(f"UAV {s.sysid}: no scan of {s.target} after {s.scan_asks} "
                                 "trigger(s); deciding without it")
                    s.blind = True
                    return
                self.out.log(f"UAV {s.sysid}: at {s.target} but no scan came in; asking for one")
                if s.shot is not None:  # our shot: the same identity, so the same scan
                    self.out.trigger_scan(s.sysid, s.shot)
                elif s.latest_stale or self.out.request_scan is None \
                        or not self.out.request_scan(s.sysid):
                    self._shoot(s)  # the vehicle has no scan of this cell: a new one
                else:  # the scan taken on passing the centre, again (never a new draw)
                    s.latest_asked = True
                s.scan_asked_at = self._mark(s)
                s.scan_asks += 1
        elif not self._position_ok(s):
            s.arrived_at = None

    def _rounds(self, now: float) -> None:
        live = [s for s in self.slots.values() if s.active and not s.done]
        # UAVs behind the round decide alone as soon as they are ready
        for s in live:
            if s.step < self.round_step and self._ready(s):
                self._batch([s], now)
        members = [s for s in live if s.step == self.round_step]
        ready = [s for s in members if self._ready(s)]
        if not ready:
            return
        if self.round_started is None:
            self._start_round(now)
        waiting = [s for s in members if not self._ready(s)]
        limit = self.mission.round_timeout_s
        floor = REPLY_WALL_S
        if self.round_step == 0:
            limit += self.mission.planner.startup_timeout_s
            floor = STARTUP_WALL_S
        # each late UAV's own time since the round started (every one evaluated: a mark
        # starts its vehicle's stopwatch at the first time the vehicle shows)
        late = [s for s in waiting if not self._waited(
            s, self.round_marks.setdefault(s.sysid, self._mark(s)), limit, floor)]
        if late:
            return
        if waiting:
            self.out.log(f"round {self.round_step}: going on without UAV "
                         f"{', '.join(str(s.sysid) for s in waiting)} after {limit:.0f} s of "
                         "their time")
        self._batch(ready, now)
        self.round_step += 1
        self._start_round(now)
        self.round_times.append(now)

    def _start_round(self, now: float) -> None:
        self.round_started = now
        self.round_marks = {k: self._mark(s) for k, s in self.slots.items()}

    def _batch(self, members: list[Slot], now: float) -> None:
        """One batch: take the scans in, share them, then decide in system-id order."""
        batch = self._next_batch()
        obs: dict[int, Observation] = {}
        seqs: dict[int, int] = {}
        blind = frozenset(s.sysid for s in members if s.scan is None)
        for s in members:
            scan = s.scan
            s.scan_asks, s.blind = 0, False
            if scan is None:  # no scan came: it decides from where it is, on what it knows
                s.cell, s.claim = s.target, None
                s.scan_asked_at = s.arrived_at = s.shot = None
                s.latest_asked = s.latest_stale = False
                seqs[s.sysid] = max(s.last_seq, 0)
                self.record.vehicles[s.sysid].path.append(s.cell)
                continue
            obs[s.sysid] = observation(s.sysid, scan.cell, scan.radius, scan.detections,
                                       scan.threats)
            seqs[s.sysid] = scan.seq
            s.cell, s.claim, s.last_seq, s.scan = scan.cell, None, scan.seq, None
            s.scan_asked_at = s.arrived_at = s.shot = None
            s.latest_asked = s.latest_stale = False
            self.record.vehicles[s.sysid].path.append(scan.cell)
            self.record.scans.append(ScanRecord(s.step, s.sysid, scan.cell, scan.radius,
                                                scan.detections, scan.threats,
                                                round(now * 1e6) / 1e6))  # the tlog's time
            self._mark_seen(scan)
        active = {s.sysid: s for s in self.slots.values() if s.active}
        result = share_and_decide(
            agents={k: s.agent for k, s in active.items()},
            steps={k: s.step for k, s in active.items()},
            cells={k: s.cell for k, s in active.items()},
            claims={k: s.claim for k, s in active.items()},
            scans=obs, last_step=self.record.steps,
            comm_range_cells=self.mission.acoapf.comm_range / self.mission.grid.cell_size,
            share=self.mission.acoapf.share == "observations",
            silent=silent_at(self.mission.events, members[0].step), blind=blind)
        for step, sysid, cell, p in result.confirmations:
            self.record.confirmations.append((step, sysid, cell))
            self.out.confirmed(sysid, step, cell, p)
        for sysid in result.ended:
            s = self.slots[sysid]
            s.done = True
            self.out.journal(sysid, batch, s.step, seqs[sysid], s.cell, s.cell, Rule.END,
                             s.agent.known_coverage())
            self._go_home(s, now)
        for sysid, d in result.decisions.items():
            s = self.slots[sysid]
            before = s.cell
            self.record.vehicles[sysid].rules.append(int(d.rule))
            self.out.journal(sysid, batch, s.step, seqs[sysid], before, d.cell, d.rule,
                             s.agent.known_coverage())
            s.step += 1
            s.target, s.claim = d.cell, d.cell
            self._send_target(s, now)
            if d.cell == before:  # holding: no pass over a cell centre, so ask for the scan
                self._shoot(s)
                s.scan_asked_at = self._mark(s)
                s.scan_asks = 1
        goal = self.mission.planner.coverage_goal
        if goal is not None and self.coverage() >= goal:
            self.out.log(f"coverage goal {100 * goal:.1f} % reached: ending the search")
            for s in self.slots.values():
                if s.active and not s.done:
                    s.done = True
                    self._go_home(s, now)

    def _shoot(self, s: Slot) -> None:
        """Trigger a new shot, with the next command identity (1..255, 0 means none)."""
        s.shots += 1
        s.shot = (s.shots - 1) % 255 + 1
        self.out.trigger_scan(s.sysid, s.shot)

    # ------------------------------------------------------------------ reporting
    def _mark_seen(self, scan: CompletedScan) -> None:
        if self._seen is None:
            self._seen = np.zeros(self.grid.shape, dtype=bool)
        oi, oj = footprint_offsets(scan.radius, self.grid.cell_size)
        i, j = oi + scan.cell[0], oj + scan.cell[1]
        keep = (i >= 0) & (i < self.grid.cols) & (j >= 0) & (j < self.grid.rows)
        i, j = i[keep], j[keep]
        new = ~self._seen[i, j]
        self._seen_count += int(np.count_nonzero(new))
        self._seen[i[new], j[new]] = True

    def coverage(self) -> float:
        """Fraction of the area inside some scan taken in so far (Eq. 2)."""
        return self._seen_count / self.grid.n_cells

    @property
    def finished(self) -> bool:
        return all(not s.active or s.done for s in self.slots.values())
