"""What a search mission did, step by step: the one input of `summary.summarize`.

The headless run fills a `MissionRecord` directly; the live run fills it from the decision
loop; the replay fills it from a tlog. All three then share one summary function, so their
figures can be compared number for number.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gcs_planner.methods.acoapf.agent import KnownThreat
from swarm_common.grid import Cell
from swarm_common.mission import Mission

__all__ = ["MissionRecord", "ScanRecord", "VehicleRecord"]


@dataclass
class VehicleRecord:
    """One UAV: the cell it was on at each step (index = step) and how each move was chosen."""

    sysid: int
    path: list[Cell] = field(default_factory=list)
    rules: list[int] = field(default_factory=list)  # rule of the decision made at step k
    lost_step: int | None = None  # first step it did not reach (lost, destroyed)
    heading: float | None = None  # launch heading, degrees (the first move's turn is from it)


@dataclass(frozen=True)
class ScanRecord:
    """One scan the planner took in: its step, UAV, cell and sensor radius (all the summary
    reads), and what it said, for the exports (`gcs_planner.report.exports`): the cells
    that detected (None where the run does not know: a log's decision made without a
    fresh scan), the threats in view, and the run's clock when the planner took it in
    (the batch's time in a live run and the time of its journal entry in a replay; None
    headless, which has no clock)."""

    step: int
    sysid: int
    cell: Cell
    radius: float
    detections: tuple[Cell, ...] | None = None
    threats: tuple[KnownThreat, ...] = ()
    t: float | None = None


@dataclass
class MissionRecord:
    """Everything the summary needs, and nothing from the ground truth."""

    name: str
    cols: int
    rows: int
    cell_size: float
    d_min: float
    steps: int
    seed: int
    case: int
    method: str = "acoapf"
    theta_max: float = 45.0  # the mission's turn limit per step, degrees
    vehicles: dict[int, VehicleRecord] = field(default_factory=dict)
    scans: list[ScanRecord] = field(default_factory=list)
    confirmations: list[tuple[int, int, Cell]] = field(default_factory=list)  # step, sysid, cell
    # the run was stopped before its end (Ctrl-C, SIGTERM): the summary then claims nothing
    # past the last step scanned
    stopped: bool = False

    @classmethod
    def for_mission(cls, mission: Mission, seed: int, *, case: int | None = None,
                    steps: int | None = None) -> MissionRecord:
        rec = cls(name=mission.name, cols=mission.grid.cols, rows=mission.grid.rows,
                  cell_size=mission.grid.cell_size, d_min=mission.acoapf.d_min,
                  steps=mission.steps if steps is None else steps, seed=seed,
                  case=mission.case if case is None else case, method=mission.method,
                  theta_max=mission.acoapf.theta_max)
        for u in mission.uavs:
            rec.vehicles[u.sysid] = VehicleRecord(sysid=u.sysid, heading=u.heading)
        return rec

    def paths(self) -> dict[int, list[Cell]]:
        return {s: list(v.path) for s, v in self.vehicles.items()}
