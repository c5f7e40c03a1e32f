"""The searched part of the area as polygons (GeoJSON), for GIS tools.

A cell is searched when it lies in the footprint of some scan of the record (the summary's
coverage, Eq. 2) and belongs to the area (`swarm_common.area`). The searched cells' squares
are merged with shapely (`unary_union`) in the mission frame, where they are exact, the
merged outlines' corners (each a cell corner) turned into lat/lon, and the result clipped
to the area's outline (a polygon area cuts its edge cells; the rectangle's outline runs
straight between its corners, within a hundredth of a cell of the grid's edge). Holes
(cells never searched inside a searched region) stay holes. Coordinates to 1e-7 degree.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import mapping
from shapely.geometry.polygon import orient

from gcs_planner.report.evidence import footprint_cells
from gcs_planner.report.exports.fields import deg, dumps
from gcs_planner.report.record import MissionRecord
from swarm_common.area import SearchArea
from swarm_common.grid import GridFrame

__all__ = ["coverage_geojson", "searched_cells", "searched_polygons"]


def searched_cells(record: MissionRecord, area: SearchArea) -> np.ndarray:
    """bool (cols, rows): the area's cells inside some scan's footprint."""
    seen = np.zeros((record.cols, record.rows), dtype=bool)
    by_radius: dict[float, list] = {}
    for s in record.scans:
        by_radius.setdefault(s.radius, []).append(s.cell)
    for i, j in footprint_cells(record, by_radius):
        seen[i, j] = True
    return seen & area.cells


def searched_polygons(seen: np.ndarray, grid: GridFrame):
    """The searched cells merged, in lon/lat: a shapely geometry (empty if none)."""
    i, j = np.nonzero(seen)
    c = grid.cell_size
    merged = shapely.unary_union(shapely.box(i * c, j * c, (i + 1) * c, (j + 1) * c))

    def to_lonlat(xy: np.ndarray) -> np.ndarray:
        out = np.empty_like(xy)
        for n, (x, y) in enumerate(xy):
            ll = grid.latlon_of_xy(float(x), float(y))
            out[n] = (ll.lon, ll.lat)
        return out

    return shapely.transform(merged, to_lonlat)


def _polygons(geom) -> shapely.MultiPolygon:
    """The polygons of `geom` (any clip result), exteriors counter-clockwise, to 1e-7 deg."""
    geom = shapely.set_precision(geom, 1e-7)
    parts = [g for g in getattr(geom, "geoms", [geom]) if g.geom_type == "Polygon"
             and not g.is_empty]
    parts += [p for g in getattr(geom, "geoms", []) if g.geom_type == "MultiPolygon"
              for p in g.geoms]
    multi = shapely.MultiPolygon([orient(p, 1.0) for p in parts])
    return shapely.transform(multi, lambda a: np.round(a, 7))


def coverage_geojson(record: MissionRecord, area: SearchArea, grid: GridFrame,
                     title: str) -> str:
    """Two Features: the area (role "area") and the searched part of it (role "searched",
    a MultiPolygon, with the cells searched, the area's cells and their ratio)."""
    seen = searched_cells(record, area)
    ring = [[deg(p.lon), deg(p.lat)] for p in area.outline]
    searched = _polygons(searched_polygons(seen, grid).intersection(shapely.Polygon(ring)))
    n, total = int(np.count_nonzero(seen)), area.n_cells
    cell_km2 = (grid.cell_size / 1000.0) ** 2
    return dumps({"type": "FeatureCollection", "name": title, "features": [
        {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring + [ring[0]]]},
         "properties": {"role": "area", "cells": total, "area_km2": round(total * cell_km2, 6)}},
        {"type": "Feature",
         "geometry": (mapping(searched) if not searched.is_empty
                      else {"type": "MultiPolygon", "coordinates": []}),
         "properties": {"role": "searched", "cells": n, "area_km2": round(n * cell_km2, 6),
                        "coverage": n / total if total else 0.0}},
    ]})
