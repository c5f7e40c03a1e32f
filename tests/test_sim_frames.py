"""Each vehicle's local frame is its own launch point, and the ground truth is one place."""

from __future__ import annotations

import pytest

from swarm_common.geo import LatLon
from swarm_common.grid import GridFrame, VehicleFrame
from vehicle_sim.testing import Lockstep, small_mission


def _frame_from_origin(ls: Lockstep, sysid: int) -> VehicleFrame:
    """What a ground station builds from the GPS_GLOBAL_ORIGIN it received."""
    origin = ls.of_type(sysid, "GPS_GLOBAL_ORIGIN")[0]
    grid = GridFrame(ls.fleet.mission.grid, ls.fleet.mission.origin)
    return VehicleFrame(grid, LatLon(origin.latitude * 1e-7, origin.longitude * 1e-7))


def _fly_both_to(ls: Lockstep, cell: tuple[int, int], alt: float) -> None:
    for sysid in (1, 2):
        ls.fly_to_altitude(sysid, alt)
    for sysid in (1, 2):
        n, e = _frame_from_origin(ls, sysid).local_of_cell(cell)
        ls.send(sysid, ls.gcs.goto_local(sysid, n, e, -alt))
    vs = ls.fleet.vehicles
    assert ls.run_until(lambda: vs[1].vehicle.settled and vs[2].vehicle.settled, 3000)
    ls.advance(1.0)


@pytest.mark.parametrize("mission", [
    small_mission(),
    # 1 km cells over 20 km: the flat-earth formulas differ from a plain offset by metres
    small_mission(grid={"cols": 20, "rows": 20, "cell_size": 1000.0},
                  sensor={"radius": 2000.0, "p_detect": 0.9, "p_false": 0.1},
                  uavs=[{"sysid": 1, "cell": [0, 0]}, {"sysid": 2, "cell": [19, 3]}],
                  vehicle={"ekf_ready_s": 3.0, "speed": 20.0},
                  truth={"targets": [], "threats": []}),
], ids=["50m-cells", "1km-cells"])
def test_local_targets_reach_the_same_ground_place_for_different_origins(mission):
    ls = Lockstep(mission)
    grid = GridFrame(mission.grid, mission.origin)
    cell = (mission.grid.cols // 2, mission.grid.rows // 2)
    _fly_both_to(ls, cell, 20.0)
    want = grid.latlon_of_cell(cell)
    locals_ = []
    for sysid in (1, 2):
        gp = ls.of_type(sysid, "GLOBAL_POSITION_INT")[-1]
        assert abs(gp.lat - want.lat * 1e7) <= 1 and abs(gp.lon - want.lon * 1e7) <= 1
        assert gp.relative_alt == 20000 and gp.alt == round((mission.origin.alt + 20) * 1000)
        x, y = ls.fleet.vehicles[sysid].position_xy
        assert (x, y) == pytest.approx(grid.center_xy(cell), abs=0.02)  # 1e-7 degree origin
        lp = ls.of_type(sysid, "LOCAL_POSITION_NED")[-1]
        locals_.append((lp.x, lp.y))
    # the same place, but not the same local coordinates: the origins differ
    assert locals_[0] != pytest.approx(locals_[1], abs=1.0)


def test_launch_point_is_the_centre_of_the_launch_cell():
    mission = small_mission()
    ls = Lockstep(mission)
    ls.advance(4.0)
    grid = GridFrame(mission.grid, mission.origin)
    for uav in mission.uavs:
        origin = ls.of_type(uav.sysid, "GPS_GLOBAL_ORIGIN")[0]
        home = ls.of_type(uav.sysid, "HOME_POSITION")[0]
        ll = grid.latlon_of_cell(uav.cell)
        assert (origin.latitude, origin.longitude) == (round(ll.lat * 1e7), round(ll.lon * 1e7))
        assert (home.x, home.y, home.z) == (0.0, 0.0, 0.0)
        gp = ls.of_type(uav.sysid, "GLOBAL_POSITION_INT")[-1]
        assert (gp.lat, gp.lon, gp.relative_alt) == (origin.latitude, origin.longitude, 0)
