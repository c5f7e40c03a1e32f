"""The files a ground team opens in its own tools, for every run (headless, live, replay).

`build_exports(record, summary, mission, tracks)` returns {file name: text} and writes
nothing (the command line writes them, `gcs_planner.cli.common.write_exports`):

- targets.csv, targets.geojson, targets.kml, targets.gpx: every confirmed target and every
  cell sighted but not confirmed, with lat/lon, step, mission time and UTC time, UAV,
  posterior, looks and detections (`targets.py`; the evidence is `report/evidence.py`);
- paths.geojson, paths.kml: each UAV's track as flown (`paths.py`);
- coverage.geojson: the searched part of the area as polygons (`coverage.py`);
- search.plan: QGroundControl's plan: the area as an inclusion fence, the known threats
  as exclusion circles, rally points at the homes (`plan.py`).

The area comes from `swarm_common.area.search_area(mission)` alone, lat/lon from the
mission's `GridFrame`. The same record gives the same files, to the byte: the headless
run, the live run and its replay export the same targets.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from gcs_planner.report.evidence import fuse
from gcs_planner.report.exports.coverage import coverage_geojson
from gcs_planner.report.exports.paths import flown_tracks, paths_geojson, paths_kml
from gcs_planner.report.exports.plan import known_threats, search_plan
from gcs_planner.report.exports.targets import (
    target_rows,
    targets_csv,
    targets_geojson,
    targets_gpx,
    targets_kml,
)
from gcs_planner.report.record import MissionRecord
from gcs_planner.report.summary import method_label
from swarm_common.area import search_area
from swarm_common.grid import GridFrame
from swarm_common.mission import Mission

__all__ = ["EXPORT_FILES", "build_exports"]

EXPORT_FILES = ("targets.csv", "targets.geojson", "targets.kml", "targets.gpx",
                "paths.geojson", "paths.kml", "coverage.geojson", "search.plan")


def _label(summary: dict) -> str:
    return f"{summary['mission']}: {method_label(summary)}, seed {summary['seed']}"


def build_exports(record: MissionRecord, summary: dict, mission: Mission,
                  tracks: Mapping[int, Sequence[tuple[float, float, float, float]]] | None = None
                  ) -> dict[str, str]:
    """Every export file's text, by name (EXPORT_FILES, in that order).

    `tracks`: sysid -> [(t, lat, lon, height above launch)], the vehicles' reported
    positions of a live run or a log; None for a headless run (cell centres instead)."""
    grid = GridFrame(mission.grid, mission.origin)
    area = search_area(mission)
    evidence = fuse(record, mission.sensor.p_detect, mission.sensor.p_false,
                    mission.acoapf.prior)
    rows = target_rows(record, evidence, grid, mission.acoapf.prior)
    label = _label(summary)
    flown = flown_tracks(record, grid, mission.flight.altitude, tracks)
    files = {
        "targets.csv": targets_csv(rows),
        "targets.geojson": targets_geojson(rows, f"{label}: targets"),
        "targets.kml": targets_kml(rows, f"{label}: targets"),
        "targets.gpx": targets_gpx(rows, f"{label}: targets"),
        "paths.geojson": paths_geojson(flown, f"{label}: paths"),
        "paths.kml": paths_kml(flown, area, f"{label}: paths"),
        "coverage.geojson": coverage_geojson(record, area, grid, f"{label}: searched"),
        "search.plan": search_plan(record, mission, area, grid, known_threats(record)),
    }
    return {name: files[name] for name in EXPORT_FILES}
