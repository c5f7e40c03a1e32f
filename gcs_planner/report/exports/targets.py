"""The target list for the ground team: confirmed targets, and cells sighted but not confirmed.

`target_rows` makes one row per confirmed cell (in the order the agents confirmed them:
where, when, by which UAV) and one per cell that the evidence leans towards a target
(posterior above the prior) but no agent confirmed (in falling posterior), each with the
fused posterior, looks and detections of `gcs_planner.report.evidence`. For a sighted cell
"when" and "by whom" are its first detection. The four writers put the same rows in CSV,
GeoJSON, KML (fastkml) and GPX (gpxpy) text.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass

import gpxpy.gpx
import pygeoif.geometry as geo
from fastkml import KML, Data, Document, ExtendedData, Folder, Placemark, TimeStamp
from fastkml.styles import IconStyle, LabelStyle, Style, StyleUrl
from fastkml.times import KmlDateTime

from gcs_planner.report.evidence import Evidence
from gcs_planner.report.exports.fields import (
    CREATOR,
    deg,
    dumps,
    launch_time,
    mission_time,
    utc,
    utc_text,
)
from gcs_planner.report.record import MissionRecord
from swarm_common.grid import Cell, GridFrame

__all__ = ["CONFIRMED", "FIELDS", "SIGHTED", "TargetRow", "target_rows", "targets_csv",
           "targets_geojson", "targets_gpx", "targets_kml"]

CONFIRMED = "confirmed"
SIGHTED = "sighted"  # sighted, not confirmed
FIELDS = ("name", "status", "lat", "lon", "cell_i", "cell_j", "step", "mission_time_s", "utc",
          "uav", "posterior", "looks", "detections")


@dataclass(frozen=True)
class TargetRow:
    """One line of the target list (see FIELDS)."""

    name: str
    status: str  # CONFIRMED or SIGHTED
    lat: float
    lon: float
    cell: Cell
    step: int  # of the confirmation (sighted: of the first detection)
    mission_time_s: float | None  # seconds after the launch scans; None headless
    t: float | None  # the run's clock (Unix seconds); None headless
    uav: int
    posterior: float
    looks: int
    detections: int

    def values(self) -> dict:
        """The row as FIELDS -> JSON-ready values (None where the run has no clock)."""
        return {"name": self.name, "status": self.status, "lat": deg(self.lat),
                "lon": deg(self.lon), "cell_i": self.cell[0], "cell_j": self.cell[1],
                "step": self.step, "mission_time_s": self.mission_time_s,
                "utc": utc_text(self.t), "uav": self.uav, "posterior": round(self.posterior, 6),
                "looks": self.looks, "detections": self.detections}


def target_rows(record: MissionRecord, evidence: Evidence, grid: GridFrame,
                prior: float) -> list[TargetRow]:
    """Confirmed cells first (in confirmation order), then the sighted ones (see above)."""
    t0 = launch_time(record)
    when = {(s.step, s.sysid): s.t for s in record.scans}
    step_t: dict[int, float] = {}
    for s in record.scans:
        if s.t is not None:
            step_t[s.step] = max(s.t, step_t.get(s.step, s.t))

    def row(name, status, cell, step, uav, t):
        ll = grid.latlon_of_cell(cell)
        return TargetRow(name=name, status=status, lat=ll.lat, lon=ll.lon, cell=cell,
                         step=step, mission_time_s=mission_time(t, t0), t=t, uav=uav,
                         posterior=float(evidence.posterior[cell]),
                         looks=int(evidence.looks[cell]),
                         detections=int(evidence.detections[cell]))

    rows: list[TargetRow] = []
    confirmed: set[Cell] = set()
    for step, sysid, cell in record.confirmations:
        cell = (int(cell[0]), int(cell[1]))
        if cell in confirmed:
            continue
        confirmed.add(cell)
        # the batch that confirmed it: the time the UAV's scan of that step was taken in
        t = when.get((step, sysid))
        rows.append(row(f"target {len(confirmed)}", CONFIRMED, cell, step, sysid,
                        t if t is not None else step_t.get(step)))
    lean = evidence.posterior > prior
    for c in confirmed:
        lean[c] = False
    cells = sorted(((int(i), int(j)) for i, j in zip(*lean.nonzero(), strict=True)),
                   key=lambda c: (-evidence.posterior[c], c))
    for n, cell in enumerate(cells, 1):
        first = record.scans[int(evidence.first_detection[cell])]
        rows.append(row(f"sighted {n}", SIGHTED, cell, first.step, first.sysid, first.t))
    return rows


def targets_csv(rows: Sequence[TargetRow]) -> str:
    """One line per row, FIELDS as the header; empty where the run has no clock."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(FIELDS)
    for r in rows:
        v = r.values()
        v["lat"], v["lon"] = f"{r.lat:.7f}", f"{r.lon:.7f}"
        v["posterior"] = f"{r.posterior:.6f}"
        w.writerow("" if v[k] is None else v[k] for k in FIELDS)
    return out.getvalue()


def targets_geojson(rows: Sequence[TargetRow], title: str) -> str:
    """A FeatureCollection of Points (lon, lat) with every field as a property."""
    return dumps({"type": "FeatureCollection", "name": title, "features": [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [deg(r.lon),
                                                                           deg(r.lat)]},
         "properties": r.values()} for r in rows]})


def _description(r: TargetRow) -> str:
    when = (f"{utc_text(r.t)} UTC, {r.mission_time_s:.1f} s into the mission" if r.t is not None
            else "no clock (a headless run)")
    what = "confirmed" if r.status == CONFIRMED else "first detected, not confirmed"
    return (f"{what} by UAV {r.uav} at step {r.step}; {when}. Posterior {r.posterior:.6f} "
            f"from {r.detections} detections in {r.looks} looks; cell {r.cell[0]},{r.cell[1]}")


def targets_kml(rows: Sequence[TargetRow], title: str) -> str:
    """A KML Document: a folder of confirmed targets (red) and one of sighted cells (yellow),
    each a Placemark with its fields as ExtendedData (and a TimeStamp where there is one)."""
    style = {CONFIRMED: "#confirmed", SIGHTED: "#sighted"}
    folders = []
    for status, label in ((CONFIRMED, "confirmed targets"),
                          (SIGHTED, "sighted, not confirmed")):
        marks = []
        for r in (r for r in rows if r.status == status):
            v = r.values()
            marks.append(Placemark(
                name=r.name, description=_description(r), style_url=StyleUrl(url=style[status]),
                times=TimeStamp(timestamp=KmlDateTime(utc(r.t))) if r.t is not None else None,
                geometry=geo.Point(deg(r.lon), deg(r.lat)),
                extended_data=ExtendedData(elements=[
                    Data(name=k, value="" if v[k] is None else str(v[k])) for k in FIELDS])))
        folders.append(Folder(name=f"{label} ({len(marks)})", features=marks))
    styles = [Style(id="confirmed", styles=[IconStyle(color="ff0000ff", scale=1.2),
                                            LabelStyle(color="ff0000ff")]),
              Style(id="sighted", styles=[IconStyle(color="ff00ffff", scale=0.8),
                                          LabelStyle(scale=0.0)])]
    doc = Document(name=title, styles=styles, features=folders)
    return KML(features=[doc]).to_string(prettyprint=True) + "\n"


def targets_gpx(rows: Sequence[TargetRow], title: str) -> str:
    """GPX 1.1 waypoints: a red flag per confirmed target, a blue one per sighted cell."""
    g = gpxpy.gpx.GPX()
    g.creator = CREATOR
    g.name = title
    g.description = ("targets confirmed by the swarm, then cells sighted but not confirmed; "
                     "posterior, detections and looks in each waypoint's comment")
    for r in rows:
        g.waypoints.append(gpxpy.gpx.GPXWaypoint(
            latitude=deg(r.lat), longitude=deg(r.lon), time=utc(r.t), name=r.name,
            comment=f"p={r.posterior:.6f} det={r.detections} looks={r.looks} uav={r.uav} "
                    f"step={r.step}",
            description=_description(r),
            symbol="Flag, Red" if r.status == CONFIRMED else "Flag, Blue",
            type="confirmed target" if r.status == CONFIRMED else "sighted, not confirmed"))
    return g.to_xml(version="1.1", prettyprint=True) + "\n"
