"""The clocks a time-out can count in, and the one rule that reads them.

Three clocks reach the planner's core, each passed in (nothing here reads a clock):

- the planner's clock (`now`): the run's own time; `gcs_planner.live.run` makes it the
  wall clock times `--speedup`, the pace the vehicles were asked to run at. It stamps the
  log and paces what is sent on a cadence (the 1 Hz heartbeat, requests repeated);
- the wall clock (`wall`): real seconds; it judges whether a process is alive;
- each vehicle's own time: the `time_boot_ms` of its messages (LOCAL_POSITION_NED,
  GLOBAL_POSITION_INT, ATTITUDE, POSITION_TARGET_LOCAL_NED ...); it judges flight progress.
  A starved simulator (or one holding its clock for a starved planner, vehicle-sim's
  `Runner`) runs its vehicles' time slower than the planner's clock: counted in it, a slow
  vehicle is slow, not late.

How it works. A time-out starts at a `Mark`, the three clocks at that moment, and has
`limit` seconds in the vehicle's time (`waited`: the planner's clock stands in until that
vehicle's time is known, and the vehicle's stopwatch starts at the first time it shows),
and a wall-clock floor: it never fires before min(limit, floor) seconds of wall time have
passed. At --speedup 1, and in the lockstep tests whose fake clock is all three, the floor
never binds and every time-out is what the mission says. Liveness (`silent`) counts the
planner's clock, since a silent vehicle shows no time, with the liveness floor of wall
time.

The floors, by what the time-out waits for:

- `LIVENESS_WALL_S`: a heartbeat; a process not scheduled for a while is busy, not dead;
- `STARTUP_WALL_S`: a vehicle starting up (a program starting on a busy machine, an EKF
  converging): connect, EKF origin, ready to arm, the take-off's climb, the first round;
- `REPLY_WALL_S`: a reply or a visible effect (COMMAND_ACK, a target taken up, a scan).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

__all__ = ["LIVENESS_WALL_S", "REPLY_WALL_S", "STARTUP_WALL_S", "Mark", "Pace", "waited"]

LIVENESS_WALL_S = 3.0
STARTUP_WALL_S = 30.0
REPLY_WALL_S = 0.5


@dataclass
class Mark:
    """When a time-out started: the planner's clock, the wall clock and the vehicle's own
    time (None while unknown; then set at the first time the vehicle shows)."""

    planner: float
    wall: float
    vehicle: float | None = None


def waited(mark: Mark, limit: float, *, planner: float, wall: float,
           vehicle: float | None, floor: float = REPLY_WALL_S) -> bool:
    """`limit` seconds of the vehicle's own time since `mark` (of the planner's clock while
    the vehicle's time is unknown), and at least min(limit, floor) seconds of wall time."""
    if vehicle is not None and (mark.vehicle is None or vehicle < mark.vehicle):
        mark.vehicle = vehicle  # its stopwatch starts when it is first seen (or rebooted)
    if wall - mark.wall < min(limit, floor):
        return False
    if vehicle is not None:
        return vehicle - mark.vehicle > limit
    return planner - mark.planner > limit


@dataclass
class Pace:
    """How fast a vehicle's own time runs against the wall clock: its real-time factor,
    over the whole run and over the last `window` wall seconds."""

    window: float = 10.0
    first: tuple[float, float] | None = None  # (wall, vehicle) first seen
    last: tuple[float, float] | None = None
    _recent: deque = field(default_factory=deque)

    def note(self, wall: float, vehicle: float) -> None:
        if self.last is not None and vehicle < self.last[1]:  # rebooted: start again
            self.first, self._recent = None, deque()
        if self.first is None:
            self.first = (wall, vehicle)
        self.last = (wall, vehicle)
        if not self._recent or wall - self._recent[-1][0] >= 0.5:
            self._recent.append((wall, vehicle))
        while len(self._recent) > 2 and wall - self._recent[1][0] >= self.window:
            self._recent.popleft()

    def overall(self) -> float | None:
        """Vehicle seconds per wall second since first seen (None before 1 s of wall time)."""
        return _factor(self.first, self.last)

    def recent(self, wall: float) -> float | None:
        """... over about the last `window` seconds, to `wall` (a vehicle whose time stood
        still since its last message counts as running at 0 meanwhile)."""
        if not self._recent or self.last is None:
            return None
        return _factor(self._recent[0], (wall, self.last[1]))

    @property
    def vehicle_seconds(self) -> float:
        """The vehicle's own time run while heard."""
        return 0.0 if self.first is None else self.last[1] - self.first[1]


def _factor(a: tuple[float, float] | None, b: tuple[float, float] | None) -> float | None:
    if a is None or b is None or b[0] - a[0] < 1.0:
        return None
    return (b[1] - a[1]) / (b[0] - a[0])
