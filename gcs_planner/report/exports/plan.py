"""The search as a QGroundControl plan (`search.plan`), in the Plan File Format QGC documents.

The area is one inclusion polygon of the geofence (QGC wants its points clockwise), every
threat the swarm learned is an exclusion circle (the reported centre and radius, as the
live planner uploads them to each vehicle's fence), and the UAVs' homes are rally points
at the search altitude above home (rally version 2: [lat, lon, alt] relative to home,
which QGroundControl reads old and new). The mission section holds every field the format
requires, with an empty item list: the search is flown by the planner, not as a mission,
and QGroundControl loads, shows and uploads the fence and rally points of such a plan.
"""

from __future__ import annotations

import json
from collections.abc import Iterable

from gcs_planner.methods.acoapf.agent import KnownThreat
from gcs_planner.report.exports.fields import CREATOR, deg, homes
from gcs_planner.report.record import MissionRecord
from swarm_common.area import SearchArea
from swarm_common.grid import GridFrame
from swarm_common.mission import Mission

__all__ = ["MAV_AUTOPILOT_ARDUPILOTMEGA", "MAV_TYPE_QUADROTOR", "known_threats", "search_plan"]

MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_TYPE_QUADROTOR = 2
ALTITUDE_RELATIVE = 1  # QGC's globalPlanAltitudeMode: relative to home


def known_threats(record: MissionRecord) -> list[KnownThreat]:
    """Every threat some scan of the record reported, once each (its first report), by id."""
    seen: dict[int, KnownThreat] = {}
    for s in record.scans:
        for th in s.threats:
            seen.setdefault(th.ident, th)
    return [seen[k] for k in sorted(seen)]


def search_plan(record: MissionRecord, mission: Mission, area: SearchArea,
                grid: GridFrame, threats: Iterable[KnownThreat]) -> str:
    """The plan's JSON text (QGC's own layout: sorted keys, four-space indent)."""
    ring = [[deg(p.lat), deg(p.lon)] for p in reversed(area.outline)]  # clockwise
    circles = []
    for th in threats:
        ll = grid.latlon_of_xy(th.x, th.y)
        circles.append({"circle": {"center": [deg(ll.lat), deg(ll.lon)],
                                   "radius": round(float(th.radius), 3)},
                        "inclusion": False, "version": 1})
    home = homes(mission, grid)
    rally = [[deg(ll.lat), deg(ll.lon), mission.flight.altitude]
             for _, (ll, _) in sorted(home.items())]
    first, ground = home[min(home)]
    plan = {
        "fileType": "Plan",
        "geoFence": {"circles": circles,
                     "polygons": [{"inclusion": True, "polygon": ring, "version": 1}],
                     "version": 2},
        "groundStation": CREATOR,  # who wrote the file, as the format says
        "mission": {"cruiseSpeed": mission.vehicle.speed,
                    "firmwareType": MAV_AUTOPILOT_ARDUPILOTMEGA,
                    "globalPlanAltitudeMode": ALTITUDE_RELATIVE,
                    "hoverSpeed": mission.vehicle.speed,
                    "items": [],
                    "plannedHomePosition": [deg(first.lat), deg(first.lon), ground],
                    "vehicleType": MAV_TYPE_QUADROTOR,
                    "version": 2},
        "rallyPoints": {"points": rally, "version": 2},
        "version": 1,
    }
    return json.dumps(plan, indent=4, sort_keys=True) + "\n"
