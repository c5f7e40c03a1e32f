"""Each UAV's track as flown, for GIS tools (GeoJSON) and Google Earth (KML, fastkml).

A live run and a replay give the vehicles' own reported positions (GLOBAL_POSITION_INT:
lat, lon, height above launch, with the run's clock), thinned only of repeats (a vehicle
standing still on the ground reports the same point many times). A headless run has no
positions: its track is the cell centres of its steps at the search altitude, one point a
step (a hold adds none), without times.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import pygeoif.geometry as geo
from fastkml import KML, Data, Document, ExtendedData, Folder, Placemark, TimeSpan
from fastkml.enums import AltitudeMode
from fastkml.geometry import LineString, Point, Polygon
from fastkml.styles import LineStyle, PolyStyle, Style, StyleUrl
from fastkml.times import KmlDateTime

from gcs_planner.report.exports.fields import deg, dumps, utc, utc_text
from gcs_planner.report.record import MissionRecord
from swarm_common.area import SearchArea
from swarm_common.grid import GridFrame

__all__ = ["REPORTED", "CELL_CENTRES", "Track", "flown_tracks", "paths_geojson", "paths_kml"]

REPORTED = "reported positions"
CELL_CENTRES = "cell centres"
# matplotlib's tab10, as KML's aabbggrr
_COLOURS = ("ffb47708", "ff0e7fff", "ff2ca02c", "ff2827d6", "ffbd6794", "ff4b568c", "ffc277e3",
            "ff7f7f7f", "ff22bdbc", "ffcfbe17")


@dataclass(frozen=True)
class Track:
    """One UAV's track: points (t or None, lat, lon, height above launch), in time order,
    and the time of its last report (which may repeat the last point's position)."""

    sysid: int
    source: str  # REPORTED or CELL_CENTRES
    points: tuple[tuple[float | None, float, float, float], ...]
    last_t: float | None = None


def flown_tracks(record: MissionRecord, grid: GridFrame, altitude: float,
                 tracks: Mapping[int, Sequence[tuple[float, float, float, float]]] | None
                 ) -> list[Track]:
    """The tracks to export: `tracks` (sysid -> [(t, lat, lon, height)], a live run's or a
    log's) without repeated points, or else the record's cell centres at `altitude`."""
    out = []
    if tracks is not None:
        for sysid in sorted(tracks):
            pts: list[tuple] = []
            for t, lat, lon, h in tracks[sysid]:
                p = (t, deg(lat), deg(lon), round(h, 1))
                if pts and pts[-1][1:] == p[1:]:
                    continue
                pts.append(p)
            last_t = tracks[sysid][-1][0] if tracks[sysid] else None
            out.append(Track(sysid=sysid, source=REPORTED, points=tuple(pts), last_t=last_t))
        return out
    for sysid, v in sorted(record.vehicles.items()):
        pts = []
        for n, cell in enumerate(v.path):
            if n and cell == v.path[n - 1]:
                continue  # a hold: no move
            ll = grid.latlon_of_cell(cell)
            pts.append((None, deg(ll.lat), deg(ll.lon), float(altitude)))
        out.append(Track(sysid=sysid, source=CELL_CENTRES, points=tuple(pts)))
    return out


def _span(track: Track) -> tuple[float | None, float | None]:
    if not track.points or track.points[0][0] is None:
        return None, None
    return track.points[0][0], track.last_t


def paths_geojson(tracks: Sequence[Track], title: str) -> str:
    """One Feature per UAV: a LineString of (lon, lat) (a Point if it has one position);
    heights are in paths.kml (GeoJSON's third coordinate is above the ellipsoid, not the
    launch point)."""
    features = []
    for tr in tracks:
        if not tr.points:
            continue
        coords = [[lon, lat] for _, lat, lon, _ in tr.points]
        geometry = ({"type": "LineString", "coordinates": coords} if len(coords) > 1
                    else {"type": "Point", "coordinates": coords[0]})
        t0, t1 = _span(tr)
        features.append({"type": "Feature", "geometry": geometry, "properties": {
            "uav": tr.sysid, "source": tr.source, "points": len(coords),
            "start_utc": utc_text(t0), "end_utc": utc_text(t1)}})
    return dumps({"type": "FeatureCollection", "name": title, "features": features},
                 compact=True)


def outline_placemark(area: SearchArea, name: str = "search area") -> Placemark:
    """The area's outline as an unfilled KML Polygon on the ground."""
    ring = [(deg(p.lon), deg(p.lat)) for p in area.outline]
    return Placemark(name=name, style_url=StyleUrl(url="#area"),
                     kml_geometry=Polygon(geometry=geo.Polygon([*ring, ring[0]]),
                                          altitude_mode=AltitudeMode.clamp_to_ground))


def area_style() -> Style:
    return Style(id="area", styles=[LineStyle(color="ff000000", width=2),
                                    PolyStyle(fill=False, outline=True)])


def paths_kml(tracks: Sequence[Track], area: SearchArea, title: str) -> str:
    """A KML Document: the search area's outline, then one LineString per UAV (heights
    above the ground at launch, relativeToGround), each in its own colour."""
    styles = [area_style()] + [
        Style(id=f"uav{tr.sysid}", styles=[LineStyle(color=_COLOURS[n % len(_COLOURS)],
                                                     width=2)])
        for n, tr in enumerate(tracks)]
    marks = []
    for tr in tracks:
        if not tr.points:
            continue
        coords = [(lon, lat, h) for _, lat, lon, h in tr.points]
        shape = (LineString(geometry=geo.LineString(coords), tessellate=True,
                            altitude_mode=AltitudeMode.relative_to_ground) if len(coords) > 1
                 else Point(geometry=geo.Point(*coords[0]),
                            altitude_mode=AltitudeMode.relative_to_ground))
        t0, t1 = _span(tr)
        marks.append(Placemark(
            name=f"UAV {tr.sysid}", style_url=StyleUrl(url=f"#uav{tr.sysid}"),
            description=f"{tr.source}, {len(coords)} points", kml_geometry=shape,
            times=(TimeSpan(begin=KmlDateTime(utc(t0)), end=KmlDateTime(utc(t1)))
                   if t0 is not None else None),
            extended_data=ExtendedData(elements=[Data(name="uav", value=str(tr.sysid)),
                                                 Data(name="source", value=tr.source)])))
    doc = Document(name=title, styles=styles,
                   features=[outline_placemark(area), Folder(name="tracks", features=marks)])
    return KML(features=[doc]).to_string(prettyprint=True) + "\n"
