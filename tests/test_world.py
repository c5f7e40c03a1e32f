"""The simulator's world: sensor statistics, threat discovery, incursions."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_common.grid import GridFrame
from swarm_common.world import World, sensor_rng, threat_report


@pytest.fixture()
def world(paper_mission):
    return World(GridFrame(paper_mission.grid, paper_mission.origin), paper_mission.sensor,
                 paper_mission.truth)


def test_targets_land_in_their_cells(world):
    assert world.has_target.sum() == 18
    assert world.has_target[8, 15] and world.has_target[95, 95]


def test_sensor_rates_match_pd_and_pf(world):
    rng = sensor_rng(1, 1)
    hits = misses = alarms = looks = 0
    for _ in range(4000):
        scan = world.scan((8, 14), rng)  # (8, 15) holds a target, within R
        on = world.has_target[scan.cells_i, scan.cells_j]
        hits += int(scan.detected[on].sum())
        misses += int((~scan.detected[on]).sum())
        alarms += int(scan.detected[~on].sum())
        looks += int((~on).sum())
    assert hits / (hits + misses) == pytest.approx(0.9, abs=0.015)
    assert alarms / looks == pytest.approx(0.1, abs=0.005)


def test_scan_footprint_and_determinism(world):
    a = world.scan((50, 50), sensor_rng(3, 7))
    b = world.scan((50, 50), sensor_rng(3, 7))
    assert a.cells_i.size == 29
    assert np.array_equal(a.detected, b.detected)
    c = world.scan((0, 0), sensor_rng(3, 7))  # clipped at the corner, same stream use
    assert c.cells_i.size == 11


def test_threats_are_seen_before_they_can_be_entered(world):
    # threat 1 at (20 km, 70 km), radius 6 km: seen from 9 km away, i.e. 3 km from its edge
    assert world.threats_in_view(20000.0, 79000.0) == (0,)
    assert world.threats_in_view(20000.0, 79100.0) == ()
    assert world.threat_at(20000.0, 75900.0) == 0
    assert world.threat_at(20000.0, 76100.0) is None


def test_threat_report_round_trips_to_a_few_centimetres(world):
    lat_e7, lon_e7, radius = threat_report(world.grid, world.threats[2])
    from swarm_common.geo import LatLon

    x, y = world.grid.xy_of_latlon(LatLon(lat_e7 * 1e-7, lon_e7 * 1e-7))
    assert (x, y) == pytest.approx((60000.0, 30000.0), abs=0.05)
    assert radius == 6000.0
