"""The exports of a run, read back with each format's own reader: csv, shapely (GeoJSON),
fastkml (KML, validated against its schema), gpxpy (GPX) and the keys QGroundControl's Plan
File Format documents (search.plan); for a headless run, a lockstep run and a demo flown
over UDP against vehicle-sim, whose log's replay exports the same files."""

from __future__ import annotations

import csv
import dataclasses
import datetime as dt
import json
import math
import subprocess
import sys
from pathlib import Path

import gpxpy
import numpy as np
import pytest
import shapely
from fastkml import KML
from shapely.geometry import Point, shape

from gcs_planner.cli import main
from gcs_planner.methods.acoapf.equations import bayes_update
from gcs_planner.offline.headless import simulate
from gcs_planner.report.evidence import fuse
from gcs_planner.report.exports import EXPORT_FILES, build_exports
from swarm_common.area import search_area
from swarm_common.grid import GridFrame, footprint_offsets
from swarm_common.mission import dump_mission, load_mission
from swarm_loopback import run_lockstep

EARTH_M = 6_371_008.8  # mean radius


def metres(lat1, lon1, lat2, lon2) -> float:
    """Great-circle distance (haversine), independent of the planner's flat-earth formulas."""
    p1, p2 = math.radians(lat1), math.radians(lat2)
    a = (math.sin((p2 - p1) / 2) ** 2
         + math.cos(p1) * math.cos(p2) * math.sin(math.radians(lon2 - lon1) / 2) ** 2)
    return 2 * EARTH_M * math.asin(math.sqrt(a))


def same_shape(a, b) -> bool:
    """The same outline to the exports' 1e-7 degree (about a centimetre)."""
    return shapely.hausdorff_distance(a, b) < 2e-7


# ---------------------------------------------------------------------------- the readers

def read_csv(folder: Path) -> list[dict]:
    with open(folder / "targets.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def read_geojson(path: Path) -> list[tuple]:
    """(shapely geometry, properties) of every feature of a FeatureCollection."""
    data = json.loads(path.read_text())
    assert data["type"] == "FeatureCollection"
    out = []
    for f in data["features"]:
        assert f["type"] == "Feature"
        geom = shape(f["geometry"])
        assert geom.is_valid, shapely.is_valid_reason(geom)
        out.append((geom, f["properties"]))
    return out


def kml_placemarks(path: Path) -> dict[str, list]:
    """Folder name (or "" at the document's top) -> its Placemarks; fastkml validates the
    file against the KML 2.2 schema as it parses."""
    k = KML.parse(path, validate=True)
    (doc,) = list(k.features)
    out: dict[str, list] = {}
    for f in doc.features:
        if hasattr(f, "features"):
            out[f.name] = list(f.features)
        else:
            out.setdefault("", []).append(f)
    return out


PLAN_KEYS = {  # QGroundControl's Plan File Format: what it documents as required
    "top": {"fileType": str, "version": int, "groundStation": str, "mission": dict,
            "geoFence": dict, "rallyPoints": dict},
    "mission": {"version": int, "firmwareType": int, "globalPlanAltitudeMode": int,
                "vehicleType": int, "cruiseSpeed": (int, float), "hoverSpeed": (int, float),
                "items": list, "plannedHomePosition": list},
    "geoFence": {"version": int, "circles": list, "polygons": list},
    "circle": {"version": int, "circle": dict, "inclusion": bool},
    "polygon": {"version": int, "polygon": list, "inclusion": bool},
    "rallyPoints": {"version": int, "points": list},
}


def check_keys(obj: dict, kind: str) -> None:
    for key, types in PLAN_KEYS[kind].items():
        assert key in obj, f"{kind}: {key} missing"
        assert isinstance(obj[key], types) and not (types is int and isinstance(obj[key], bool)
                                                    ), f"{kind}.{key}: {obj[key]!r}"


def read_plan(folder: Path) -> dict:
    plan = json.loads((folder / "search.plan").read_text())
    check_keys(plan, "top")
    assert plan["fileType"] == "Plan" and plan["version"] == 1
    check_keys(plan["mission"], "mission")
    assert plan["mission"]["version"] == 2 and plan["mission"]["items"] == []
    assert len(plan["mission"]["plannedHomePosition"]) == 3
    fence = plan["geoFence"]
    check_keys(fence, "geoFence")
    assert fence["version"] == 2
    for c in fence["circles"]:
        check_keys(c, "circle")
        assert c["version"] == 1 and len(c["circle"]["center"]) == 2 and c["circle"]["radius"] > 0
    for p in fence["polygons"]:
        check_keys(p, "polygon")
        assert p["version"] == 1 and len(p["polygon"]) >= 3
        assert all(len(v) == 2 for v in p["polygon"])
        # clockwise, as the format asks: negative shoelace area in (lon, lat)
        ring = [(lon, lat) for lat, lon in p["polygon"]]
        assert shapely.Polygon(ring).exterior.is_ccw is False
    check_keys(plan["rallyPoints"], "rallyPoints")
    assert plan["rallyPoints"]["version"] == 2
    assert all(len(p) == 3 for p in plan["rallyPoints"]["points"])
    return plan


# ---------------------------------------------------------------------------- the checks

def check_exports(folder: Path, mission, summary: dict, *, clock: bool,
                  tracks_from: str) -> list[dict]:
    """Read every export back and check it against the run; the CSV rows."""
    assert sorted(p.name for p in folder.iterdir() if p.name in EXPORT_FILES) == \
        sorted(EXPORT_FILES)
    grid = GridFrame(mission.grid, mission.origin)
    cell = mission.grid.cell_size
    rows = read_csv(folder)
    confirmed = [r for r in rows if r["status"] == "confirmed"]
    sighted = [r for r in rows if r["status"] == "sighted"]
    assert len(confirmed) == len(summary["confirmed_cells"])
    assert {(int(r["cell_i"]), int(r["cell_j"])) for r in confirmed} == \
        {tuple(c) for c in summary["confirmed_cells"]}
    assert all(float(r["posterior"]) > mission.acoapf.prior for r in sighted)
    # every confirmed target within one cell of a true target, in lat/lon
    assert summary["false_targets"] == 0
    truth = [grid.latlon_of_xy(t.x, t.y) for t in mission.truth.targets]
    for r in confirmed:
        lat, lon = float(r["lat"]), float(r["lon"])
        nearest = min(metres(lat, lon, t.lat, t.lon) for t in truth)
        assert nearest <= cell, (r["name"], nearest)
    # the times: a wall clock in a live run or a log, none headless
    for r in rows:
        if clock:
            assert r["utc"].endswith("Z") and float(r["mission_time_s"]) >= 0
        else:
            assert r["utc"] == "" and r["mission_time_s"] == ""
    if clock and confirmed:
        steps = [int(r["step"]) for r in confirmed]
        times = [float(r["mission_time_s"]) for r in confirmed]
        assert [t for _, t in sorted(zip(steps, times, strict=True))] == sorted(times)

    # GeoJSON: the same points and fields
    feats = read_geojson(folder / "targets.geojson")
    assert [p["name"] for _, p in feats] == [r["name"] for r in rows]
    for (geom, props), r in zip(feats, rows, strict=True):
        assert geom.geom_type == "Point"
        assert geom.x == pytest.approx(float(r["lon"]), abs=1e-7)
        assert geom.y == pytest.approx(float(r["lat"]), abs=1e-7)
        assert props["posterior"] == pytest.approx(float(r["posterior"]), abs=1e-6)
        assert props["looks"] == int(r["looks"]) and props["detections"] == int(r["detections"])
        assert (props["utc"] or "") == r["utc"]

    # KML: a folder each, the fields as ExtendedData, a TimeStamp where there is a clock
    marks = kml_placemarks(folder / "targets.kml")
    (conf_folder,) = [k for k in marks if k.startswith("confirmed targets")]
    (sight_folder,) = [k for k in marks if k.startswith("sighted, not confirmed")]
    assert [p.name for p in marks[conf_folder]] == [r["name"] for r in confirmed]
    assert [p.name for p in marks[sight_folder]] == [r["name"] for r in sighted]
    by_name = {r["name"]: r for r in rows}
    for p in marks[conf_folder] + marks[sight_folder]:
        r = by_name[p.name]
        data = {d.name: d.value for d in p.extended_data.elements}
        assert data["status"] == r["status"] and data["uav"] == r["uav"]
        assert float(data["posterior"]) == pytest.approx(float(r["posterior"]), abs=1e-6)
        assert p.geometry.x == pytest.approx(float(r["lon"]), abs=1e-7)
        assert p.geometry.y == pytest.approx(float(r["lat"]), abs=1e-7)
        assert (p.times is not None) == clock

    # GPX: one waypoint per row, with the UTC time where there is one
    with open(folder / "targets.gpx", encoding="utf-8") as f:
        gpx = gpxpy.parse(f)
    assert [w.name for w in gpx.waypoints] == [r["name"] for r in rows]
    for w, r in zip(gpx.waypoints, rows, strict=True):
        assert w.latitude == pytest.approx(float(r["lat"]), abs=1e-7)
        assert w.longitude == pytest.approx(float(r["lon"]), abs=1e-7)
        assert w.type == ("confirmed target" if r["status"] == "confirmed"
                          else "sighted, not confirmed")
        if clock:
            want = dt.datetime.fromisoformat(r["utc"].replace("Z", "+00:00"))
            assert abs((w.time - want).total_seconds()) < 1.0
        else:
            assert w.time is None

    # paths: one track per UAV, over the area, in GeoJSON and KML alike
    area = shapely.Polygon([(p.lon, p.lat) for p in search_area(mission).outline])
    near = area.buffer(2 * cell / 111_000.0)  # a track may stray by the approach to a cell
    paths = read_geojson(folder / "paths.geojson")
    assert sorted(p["uav"] for _, p in paths) == [u.sysid for u in mission.uavs]
    for geom, props in paths:
        assert props["source"] == tracks_from
        assert geom.geom_type == "LineString" and near.contains(geom)
    tracks = kml_placemarks(folder / "paths.kml")
    assert [p.name for p in tracks["tracks"]] == [f"UAV {p['uav']}" for _, p in paths]
    for p, (geom, _) in zip(tracks["tracks"], paths, strict=True):
        coords = np.asarray(p.geometry.coords)
        assert np.allclose(coords[:, :2], np.asarray(geom.coords), atol=1e-7)
    (outline,) = tracks[""]
    assert same_shape(shapely.Polygon(np.asarray(outline.geometry.exterior.coords)[:, :2]),
                      area)

    # coverage: the searched part of the area, which holds every confirmed target
    cov = {props["role"]: (geom, props) for geom, props in
           read_geojson(folder / "coverage.geojson")}
    searched, props = cov["searched"]
    assert props["coverage"] == pytest.approx(summary["coverage"], abs=1e-12)
    assert searched.area / cov["area"][0].area == pytest.approx(summary["coverage"], abs=2e-3)
    assert cov["area"][0].buffer(1e-7).contains(searched)  # to the 1e-7 degree written
    for r in confirmed:
        assert searched.buffer(1e-9).contains(Point(float(r["lon"]), float(r["lat"])))

    # the plan: the area as the inclusion fence, rally points at the homes
    plan = read_plan(folder)
    (fence,) = plan["geoFence"]["polygons"]
    assert fence["inclusion"] is True
    assert same_shape(shapely.Polygon([(lon, lat) for lat, lon in fence["polygon"]]), area)
    assert all(c["inclusion"] is False for c in plan["geoFence"]["circles"])
    rally = plan["rallyPoints"]["points"]
    assert len(rally) == len(mission.uavs)
    for (lat, lon, alt), u in zip(rally, mission.uavs, strict=True):
        home = grid.latlon_of_cell(tuple(u.cell))
        assert metres(lat, lon, home.lat, home.lon) < 1.0
        assert alt == mission.flight.altitude
    return rows


def write(files: dict[str, str], folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    return folder


# ---------------------------------------------------------------------------- the runs

@pytest.fixture(scope="module")
def small20():
    return dataclasses.replace(load_mission("small"), steps=20)


def test_a_headless_run_exports_through_simulate(small20, tmp_path, capsys):
    path = tmp_path / "m.yaml"
    dump_mission(small20, path)
    out = tmp_path / "exports"
    assert main(["simulate", str(path), "--seed", "2", "--export", str(out)]) == 0
    assert f"exports: {out / 'targets.csv'}" in capsys.readouterr().out
    summary = simulate(small20, 2).summary
    rows = check_exports(out, small20, summary, clock=False, tracks_from="cell centres")
    assert sum(r["status"] == "confirmed" for r in rows) == 3
    # the cell-centre track: one point per step, the record's cells
    (geom, _), *_ = read_geojson(out / "paths.geojson")
    grid = GridFrame(small20.grid, small20.origin)
    path1 = [c for n, c in enumerate(summary["paths"]["1"])
             if n == 0 or c != summary["paths"]["1"][n - 1]]  # holds add no point
    assert len(geom.coords) == len(path1)
    for (lon, lat), c in zip(geom.coords, path1, strict=True):
        ll = grid.latlon_of_cell(tuple(c))
        assert (lat, lon) == pytest.approx((ll.lat, ll.lon), abs=1e-7)
    # the same run exports the same files, to the byte
    again = simulate(small20, 2)
    assert build_exports(again.record, again.summary, small20) == \
        {name: (out / name).read_text() for name in EXPORT_FILES}


def test_the_fused_evidence_is_eq6_applied_scan_by_scan(small20):
    m = small20
    r = simulate(m, 3)
    ev = fuse(r.record, m.sensor.p_detect, m.sensor.p_false, m.acoapf.prior)
    p = np.full((m.grid.cols, m.grid.rows), m.acoapf.prior)
    looks = np.zeros(p.shape, dtype=int)
    for s in r.record.scans:
        oi, oj = footprint_offsets(s.radius, m.grid.cell_size)
        i, j = oi + s.cell[0], oj + s.cell[1]
        keep = (i >= 0) & (i < m.grid.cols) & (j >= 0) & (j < m.grid.rows)
        i, j = i[keep], j[keep]
        hit = np.zeros(i.size, dtype=bool)
        dets = set(s.detections)
        hit[:] = [(a, b) in dets for a, b in zip(i, j, strict=True)]
        p[i, j] = bayes_update(p[i, j], hit, m.sensor.p_detect, m.sensor.p_false)
        looks[i, j] += 1
    assert np.array_equal(ev.looks, looks)
    assert np.allclose(ev.posterior, p, rtol=0, atol=1e-9)
    # every confirmed cell was confirmed at p >= 0.9999 and the evidence still says so
    for c in r.summary["confirmed_cells"]:
        assert ev.posterior[tuple(c)] >= m.acoapf.confirm_threshold


def test_a_lockstep_run_exports_the_headless_targets_with_times(small20, tmp_path):
    live = run_lockstep(small20, 2)
    out = write(build_exports(live.record, live.summary, small20, live.runtime.tracks),
                tmp_path / "lockstep")
    rows = check_exports(out, small20, live.summary, clock=True,
                         tracks_from="reported positions")
    headless = simulate(small20, 2)
    base = write(build_exports(headless.record, headless.summary, small20), tmp_path / "h")
    timeless = [{k: v for k, v in r.items() if k not in ("utc", "mission_time_s")}
                for r in rows]
    assert timeless == [{k: v for k, v in r.items() if k not in ("utc", "mission_time_s")}
                        for r in read_csv(base)]
    # the fake clock starts at a fixed time: the UTC of a confirmation is the run's clock
    from swarm_loopback.lockstep import EPOCH

    for r in rows:
        when = dt.datetime.fromisoformat(r["utc"].replace("Z", "+00:00")).timestamp()
        assert EPOCH < when < EPOCH + live.sim_seconds + 1
    # the flown track starts on the ground at home and climbs to the search altitude
    (track, *_) = kml_placemarks(out / "paths.kml")["tracks"]
    heights = np.asarray(track.geometry.coords)[:, 2]
    assert heights[0] < 5.0 and heights.max() >= 0.9 * small20.flight.altitude


def test_a_demo_exports_into_its_folder_and_its_replay_exports_the_same(small20, tmp_path):
    path = tmp_path / "small20.yaml"
    dump_mission(small20, path)
    out = tmp_path / "demo"
    p = subprocess.run([sys.executable, "-m", "gcs_planner.cli", "demo", str(path), "--speedup",
                        "25", "--out", str(out), "--seed", "2"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    for name in EXPORT_FILES:
        assert str(out / name) in p.stdout
    summary = json.loads((out / "summary.json").read_text())
    flown = load_mission(out / "mission.yaml")
    rows = check_exports(out, flown, summary, clock=True, tracks_from="reported positions")
    assert sum(r["status"] == "confirmed" for r in rows) == 3
    replayed = tmp_path / "replayed"
    p = subprocess.run([sys.executable, "-m", "gcs_planner.cli", "replay",
                        str(out / "mission.tlog"), "--mission", str(out / "mission.yaml"),
                        "--export", str(replayed)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-3000:]
    for name in EXPORT_FILES:
        assert (replayed / name).read_bytes() == (out / name).read_bytes(), name


def test_replay_export_needs_the_mission(tmp_path):
    p = subprocess.run([sys.executable, "-m", "gcs_planner.cli", "replay", "x.tlog", "--export",
                        str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "--export needs --mission" in p.stderr


def test_sitl_hands_export_on_to_run():
    from gcs_planner.cli import build_parser
    from gcs_planner.cli.sitl import PASSED_ON

    assert "export" in PASSED_ON
    args = build_parser().parse_args(["run", "small", "--export", "out"])
    assert args.export == "out"
