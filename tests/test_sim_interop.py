"""What standard ground stations and log tools rely on: sequence numbers, GPS_RAW_INT,
SYSTEM_TIME, periodic HOME_POSITION (the lockstep fleet, no sockets)."""

from __future__ import annotations

import pytest

from vehicle_sim.testing import Lockstep, small_mission


def test_every_packet_of_a_vehicle_advances_its_sequence_number(ls):
    ls.advance(8.0)
    for sysid in (1, 2):
        seqs = [m.get_seq() for m in ls.inbox[sysid]]
        assert len(seqs) > 100
        assert all(b == (a + 1) % 256 for a, b in zip(seqs, seqs[1:], strict=False)), sysid
    # command answers ride the same counter
    before = ls.inbox[1][-1].get_seq()
    out = ls.send(1, ls.gcs.set_mode(1, 4))
    assert [m.get_seq() for m in out] == [(before + 1 + k) % 256 for k in range(len(out))]


def test_gps_raw_int_and_system_time_stream_by_default(ls):
    ls.advance(1.0)
    gps = ls.of_type(1, "GPS_RAW_INT")
    assert gps and all(g.fix_type == 1 and g.lat == 0 for g in gps)   # no fix before the EKF
    ls.fly_to_altitude(1)
    ls.send(1, ls.gcs.goto_local(1, 200.0, 0.0, -20.0))
    ls.advance(10.0)
    g = ls.of_type(1, "GPS_RAW_INT")[-1]
    gpi = ls.of_type(1, "GLOBAL_POSITION_INT")[-1]
    assert g.fix_type == 3 and g.satellites_visible >= 6
    assert abs(g.lat - gpi.lat) < 3000 and abs(g.lon - gpi.lon) < 3000   # within ~30 m
    assert g.vel == pytest.approx((gpi.vx**2 + gpi.vy**2) ** 0.5, abs=60)   # both cm/s
    assert g.cog == pytest.approx(0, abs=200) or g.cog > 35800           # flying north
    assert g.alt == gpi.alt or abs(g.alt - gpi.alt) < 2000
    st = ls.of_type(1, "SYSTEM_TIME")
    assert len(st) >= 10 and st[-1].time_boot_ms > st[0].time_boot_ms
    assert st[-1].time_unix_usec == pytest.approx(st[-1].time_boot_ms * 1000, abs=2e5)


def test_gps_time_follows_the_fleet_clock():
    ls = Lockstep(small_mission(), start_time=1.8e9)
    ls.advance(2.0)
    st = ls.of_type(1, "SYSTEM_TIME")[-1]
    assert st.time_unix_usec == pytest.approx((1.8e9 + st.time_boot_ms / 1000) * 1e6, abs=1)


def test_home_position_is_sent_periodically_once_set(ls):
    ls.advance(2.0)
    assert ls.of_type(1, "HOME_POSITION") == []            # no home before the EKF
    ls.advance(20.0)
    homes = ls.of_type(1, "HOME_POSITION")
    assert len(homes) >= 4
    assert {(h.latitude, h.longitude) for h in homes} == {(homes[0].latitude,
                                                           homes[0].longitude)}
