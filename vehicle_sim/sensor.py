"""The search sensor over MAVLink: when a scan is taken and how it is reported.

The scan rule (the planner's lockstep test compares a MAVLink run with a headless run that
calls `World.scan` once per UAV per step, so it must be exact):

- the *condition* for a cell holds at an internal tick when the vehicle is armed and
  flying, at least `mission.scan_min_altitude` above home, and within
  `mission.trigger_radius` (horizontally, mission frame) of the centre of the grid cell that
  contains it;
- a scan of that cell is taken at the tick where the condition becomes true for it (it was
  false for that cell at the previous tick): once per pass over a cell centre;
- a UAV with a geodetic home (`uavs[k].home`) takes its launch scan where it stands: until
  it first leaves its launch cell, the condition for that cell holds within
  `trigger_radius` of the launch point instead of its centre (so the climb at home gives
  the launch scan, and crossing the centre on the way out gives no second one);
- MAV_CMD_DO_DIGICAM_CONTROL with param5 = 1 takes a scan of the current cell at once if
  the condition holds now (it leaves the edge state alone);
- every scan draws from `World.scan(cell, rng, seq)` with the vehicle's one
  `sensor_rng(seed, sysid)` stream, in scan order; the vehicle counts its scans as its
  steps (scan k is step k when no scan is asked for twice), which is when the mission's
  pop-up targets and threats appear to it.

Each scan is reported as one SEARCH_THREAT per threat in view (threat_id = index in
`truth.threats`, position and radius from `threat_report`), then SEARCH_SCAN: scan_seq
counts the vehicle's scans from 0, cell_x/cell_y the cell, lat/lon the vehicle at the scan,
radius R, and the detections as offsets from the scanned cell, 40 to a part (part/parts,
same scan_seq); a scan without detections is one part with det_count 0. `threats` counts
the SEARCH_THREAT messages of that scan, so a lost one is noticed and the scan asked for
again (`REQUEST_MESSAGE` SEARCH_SCAN resends the whole report, see `autopilot.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_common.grid import Cell, GridFrame, footprint_offsets
from swarm_common.mission import Mission, MissionError
from swarm_common.world import ScanResult, World, f32, threat_report

__all__ = ["DETECTIONS_PER_PART", "Scan", "SearchSensor"]

DETECTIONS_PER_PART = 40


@dataclass(frozen=True)
class Scan:
    """One scan as this vehicle took it."""

    seq: int
    time: float
    cell: Cell
    result: ScanResult


class SearchSensor:
    """Scan triggering and reporting for one vehicle."""

    def __init__(self, mission: Mission, world: World, rng: np.random.Generator):
        self.world = world
        self.grid: GridFrame = world.grid
        self.rng = rng
        self.trigger_radius = mission.trigger_radius
        self.min_altitude = mission.scan_min_altitude
        self.radius = f32(mission.sensor.radius)
        self.seq = 0
        self._last_cell: Cell | None = None  # cell whose condition held at the previous tick
        reach = math.floor(mission.sensor.radius / mission.grid.cell_size + 1e-9)
        if reach > 127:
            raise MissionError(f"mission {mission.name!r}: sensor.radius: {reach} cells is more "
                               "than SEARCH_SCAN's int8 offsets can carry (127)")
        footprint = footprint_offsets(mission.sensor.radius, mission.grid.cell_size)[0].size
        if footprint > 255 * DETECTIONS_PER_PART:
            raise MissionError(f"mission {mission.name!r}: sensor.radius: a footprint of "
                               f"{footprint} cells could need more than 255 SEARCH_SCAN parts")
        if len(world.threats) > 256:
            raise MissionError(f"mission {mission.name!r}: truth.threats: more than 256 threats "
                               "do not fit SEARCH_THREAT's uint8 threat_id")
        self._threats = [threat_report(self.grid, t) for t in world.threats]
        self._launch: tuple[Cell, float, float] | None = None  # until it leaves that cell

    def launch_at(self, cell: Cell, x: float, y: float) -> None:
        """The vehicle stands at (x, y) in `cell`: its launch scan is taken there."""
        self._launch = (cell, x, y)

    def cell_in_view(self, x: float, y: float, alt: float, flying: bool) -> Cell | None:
        """The cell whose scan condition holds at mission-frame (x, y) and `alt`, if any."""
        if not flying or alt < self.min_altitude:
            return None
        cell = self.grid.cell_of_xy(x, y)
        if cell is None:
            return None
        if self._launch is not None and cell == self._launch[0]:
            _, lx, ly = self._launch
            return cell if math.hypot(x - lx, y - ly) <= self.trigger_radius else None
        cx, cy = self.grid.center_xy(cell)
        if math.hypot(x - cx, y - cy) <= self.trigger_radius:
            return cell
        return None

    def tick(self, x: float, y: float, alt: float, flying: bool) -> Cell | None:
        """Advance the edge detector one tick; the cell to scan now, or None."""
        if flying and self._launch is not None and self.grid.cell_of_xy(x, y) != self._launch[0]:
            self._launch = None  # left the launch cell: the plain rule from now on
        cell = self.cell_in_view(x, y, alt, flying) if flying else None
        edge = cell is not None and cell != self._last_cell
        self._last_cell = cell
        return cell if edge else None

    def take(self, cell: Cell, t: float) -> Scan:
        """Draw one scan of `cell` from the world with this vehicle's stream."""
        self.world.reached(self.seq)
        scan = Scan(seq=self.seq, time=t, cell=cell,
                    result=self.world.scan(cell, self.rng, self.seq))
        self.seq += 1
        return scan

    def messages(self, codec: Any, scan: Scan, time_boot_ms: int, lat_e7: int,
                 lon_e7: int) -> list[Any]:
        """SEARCH_THREAT per threat in view, then the SEARCH_SCAN part(s)."""
        seq = scan.seq & 0xFFFF
        out = []
        for k in scan.result.threats:
            lat, lon, radius = self._threats[k]
            out.append(codec.search_threat_encode(time_boot_ms, seq, k, lat, lon, radius))
        r = scan.result
        dx = (r.cells_i[r.detected] - scan.cell[0]).tolist()
        dy = (r.cells_j[r.detected] - scan.cell[1]).tolist()
        n = len(dx)
        parts = max(1, -(-n // DETECTIONS_PER_PART))
        for part in range(parts):
            lo = part * DETECTIONS_PER_PART
            cx = dx[lo:lo + DETECTIONS_PER_PART]
            cy = dy[lo:lo + DETECTIONS_PER_PART]
            pad = [0] * (DETECTIONS_PER_PART - len(cx))
            out.append(codec.search_scan_encode(time_boot_ms, seq, scan.cell[0], scan.cell[1],
                                                lat_e7, lon_e7, self.radius, part, parts,
                                                len(cx), cx + pad, cy + pad,
                                                len(scan.result.threats)))
        return out
