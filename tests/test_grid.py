"""Cells, the mission frame, lat/lon and each vehicle's own local NED frame."""

from __future__ import annotations

import itertools

import pytest

from swarm_common.geo import LatLon, latlon_to_ne, ne_to_latlon
from swarm_common.grid import GridFrame, VehicleFrame, footprint_offsets


@pytest.fixture()
def frame(paper_mission):
    return GridFrame(paper_mission.grid, paper_mission.origin)


def test_axis_convention(frame):
    # the paper's x is east, y is north: cell (i, j) centre at ((i+.5) c, (j+.5) c)
    assert frame.center_xy((0, 0)) == (500.0, 500.0)
    assert frame.center_xy((8, 15)) == (8500.0, 15500.0)
    north, east = latlon_to_ne(frame.origin, frame.latlon_of_cell((8, 15)))
    assert north == pytest.approx(15500.0, abs=1e-6) and east == pytest.approx(8500.0, abs=1e-6)


@pytest.mark.parametrize("cell", [(0, 0), (99, 0), (0, 99), (99, 99), (50, 37), (1, 98)])
def test_cell_round_trips_including_edges(frame, cell):
    assert frame.cell_of_xy(*frame.center_xy(cell)) == cell
    assert frame.cell_of_latlon(frame.latlon_of_cell(cell)) == cell
    x, y = frame.center_xy(cell)
    # cell corners belong to the cell (half-open on the far sides)
    assert frame.cell_of_xy(x - 499.999, y - 499.999) == cell
    assert frame.cell_of_xy(x + 499.999, y + 499.999) == cell


def test_points_outside_the_area(frame):
    assert frame.cell_of_xy(-0.001, 10) is None
    assert frame.cell_of_xy(100000.0, 10) is None  # the far edge is outside
    assert frame.cell_of_xy(99999.999, 99999.999) == (99, 99)


def test_geo_inverse_is_exact():
    ref = LatLon(-35.363262, 149.165237)
    for north, east in itertools.product((-80000.0, 0.0, 123.4, 99999.0), (-5.0, 0.0, 99999.0)):
        p = ne_to_latlon(ref, north, east)
        n2, e2 = latlon_to_ne(ref, p)
        assert n2 == pytest.approx(north, abs=1e-6) and e2 == pytest.approx(east, abs=1e-6)


def test_geo_matches_ardupilot_scaling():
    # 1e-7 degree of latitude is LOCATION_SCALING_FACTOR = 0.011131884502145034 m
    ref = LatLon(0.0, 0.0)
    north, east = latlon_to_ne(ref, LatLon(1e-3, 1e-3))
    assert north == pytest.approx(1e4 * 0.011131884502145034)
    assert east == pytest.approx(1e4 * 0.011131884502145034, rel=1e-7)


def test_vehicle_frames_with_different_origins_agree_on_the_ground(frame):
    launch_a = frame.latlon_of_cell((5, 0))
    launch_b = frame.latlon_of_cell((95, 0))
    va, vb = VehicleFrame(frame, launch_a), VehicleFrame(frame, launch_b)
    assert va.local_of_cell((5, 0)) == pytest.approx((0.0, 0.0), abs=1e-6)
    for cell in [(0, 0), (99, 99), (50, 50), (5, 0), (95, 0)]:
        na, ea = va.local_of_cell(cell)
        nb, eb = vb.local_of_cell(cell)
        # the same cell is the same place on the ground from either origin
        pa = ne_to_latlon(launch_a, na, ea)
        pb = ne_to_latlon(launch_b, nb, eb)
        assert latlon_to_ne(pa, pb) == pytest.approx((0.0, 0.0), abs=1e-3)
        assert va.cell_of_local(na, ea) == cell and vb.cell_of_local(nb, eb) == cell
    # the two frames differ by about the offset between the origins (90 km east), but over
    # the paper's 100 km a plain offset would put the target ~250 m off: meridians converge
    na, ea = va.local_of_cell((50, 50))
    nb, eb = vb.local_of_cell((50, 50))
    assert na - nb == pytest.approx(0.0, abs=1.0)
    assert 90100.0 < ea - eb < 90400.0


def test_footprint_of_radius_three_cells():
    di, dj = footprint_offsets(3000.0, 1000.0)
    assert di.size == 29  # cells whose centre is within 3 cells of the centre
    assert set(zip(di.tolist(), dj.tolist(), strict=True)) >= {(0, 3), (3, 0), (2, 2), (-2, -2)}
    assert (3, 1) not in set(zip(di.tolist(), dj.tolist(), strict=True))
    # scaled missions give the same footprint
    assert footprint_offsets(300.0, 100.0)[0].size == 29


def test_footprint_clips_at_the_edges(frame):
    i, j = frame.footprint((0, 0), 3000.0)
    assert i.size == 11 and i.min() == 0 and j.min() == 0
