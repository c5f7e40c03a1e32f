"""Sensor reports as the planner receives them, turned into agent observations.

The live runtime decodes SEARCH_SCAN / SEARCH_THREAT messages with these functions, and the
headless run passes the simulator's world through the same quantisation (degE7 positions,
float32 radii), so both feed the agents bit-identical observations.
"""

from __future__ import annotations

from gcs_planner.methods.acoapf.agent import KnownThreat, Observation
from swarm_common.geo import LatLon
from swarm_common.grid import Cell, GridFrame

__all__ = ["observation", "threat_from_report"]


def threat_from_report(grid: GridFrame, ident: int, lat_e7: int, lon_e7: int,
                       radius: float) -> KnownThreat:
    x, y = grid.xy_of_latlon(LatLon(lat_e7 * 1e-7, lon_e7 * 1e-7))
    return KnownThreat(ident=int(ident), x=x, y=y, radius=float(radius))


def observation(sysid: int, cell: Cell, radius: float, detections,
                threats: tuple[KnownThreat, ...] = ()) -> Observation:
    return Observation(sysid=int(sysid), cell=(int(cell[0]), int(cell[1])), radius=float(radius),
                       detections=frozenset((int(a), int(b)) for a, b in detections),
                       threats=tuple(threats))
