"""Links that trust no one: a forger on the port gets nothing back, a second source for one
system id is reported and ignored, a taken port is refused, listening needs a host.

Real UDP on loopback, ephemeral ports; every socket is closed by its test.
"""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from gcs_planner import cli
from gcs_planner.live.runtime import Runtime
from gcs_planner.live.transport import LinkError, open_link
from swarm_common.dialect import mavlink, new_codec

ML = mavlink()


def _heartbeat(sysid: int) -> bytes:
    codec = new_codec(sysid, 1)
    return codec.heartbeat_encode(ML.MAV_TYPE_QUADROTOR, ML.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4,
                                  ML.MAV_STATE_STANDBY, 3).pack(codec)


def _udp() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


def _drain(s: socket.socket) -> list[bytes]:
    out = []
    while True:
        try:
            out.append(s.recv(65535))
        except BlockingIOError:
            return out


def test_a_listening_link_answers_only_its_vehicle(small_mission):
    """A vehicle and a forger write to one udpin port; the forger sends 300 random packets
    and spoofed sysid-1 heartbeats. Only the vehicle gets anything back; UAV 1 stays bound
    to the vehicle's address; the second source is reported once and counted."""
    link = open_link("udpin:127.0.0.1:0")
    vehicle, forger = _udp(), _udp()
    lines: list[str] = []
    rt = Runtime(small_mission, 1, log=lines.append)
    rt.add_link(0, link.name, datagram=True)
    port = link.local_port
    vehicle_address = vehicle.getsockname()
    rng = np.random.default_rng(5)
    try:
        t = 1000.0
        for k in range(300):
            if k % 10 == 0:
                vehicle.sendto(_heartbeat(1), ("127.0.0.1", port))
            junk = rng.bytes(int(rng.integers(1, 280)))
            forger.sendto(_heartbeat(1) if k % 15 == 0 else junk, ("127.0.0.1", port))
            time.sleep(0.001)
            for data, source in link.recv_from():
                rt.receive(0, data, t, source)
            rt.tick(t)
            for _, data, dest in rt.outgoing_addressed():
                link.send(data, dest)
            t += 0.1
        time.sleep(0.05)
        to_vehicle, to_forger = _drain(vehicle), _drain(forger)
    finally:
        link.close()
        vehicle.close()
        forger.close()
    assert to_forger == []
    assert len(to_vehicle) >= 20  # GCS heartbeats at 1 Hz, stream requests ...
    assert rt.vehicle_where[1] == (0, vehicle_address)
    assert rt.second_sources[1] >= 20
    assert sum("a second source for system id 1" in line for line in lines) == 1
    assert not any("now heard on" in line for line in lines)


def test_two_vehicles_with_one_system_id_are_reported(small_mission):
    """Two fleets with the same ids on one link: the second is reported, never obeyed."""
    lines: list[str] = []
    rt = Runtime(small_mission, 1, log=lines.append)
    rt.add_link(0, "shared")
    rt.receive(0, _heartbeat(2), 1.0, ("127.0.0.1", 5001))
    rt.receive(0, _heartbeat(2), 1.1, ("127.0.0.1", 5002))
    assert rt.vehicle_where[2] == (0, ("127.0.0.1", 5001))
    assert any("UAV 2: a second source for system id 2" in line and "5002" in line
               for line in lines)


def test_another_ground_station_commanding_our_vehicle_is_reported(small_mission):
    lines: list[str] = []
    rt = Runtime(small_mission, 1, log=lines.append)
    rt.add_link(0, "mesh")
    rt.receive(0, _heartbeat(1), 1.0)
    other = new_codec(250, 190)
    land = other.command_long_encode(1, 1, ML.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
    rt.receive(0, land.pack(other), 1.1)
    vehicle = new_codec(1, 1)
    ack = vehicle.command_ack_encode(ML.MAV_CMD_NAV_LAND, 0, 0, 0, 250, 190)
    rt.receive(0, ack.pack(vehicle), 1.2)
    assert any("system 250 is commanding UAV 1 (COMMAND_LONG)" in line for line in lines)
    assert any("UAV 1 acknowledged MAV_CMD_NAV_LAND of system 250" in line for line in lines)


def test_a_taken_port_is_refused_and_the_planner_exits_2(capsys, small_mission):
    first = open_link("udpin:127.0.0.1:0")
    port = first.local_port
    try:
        with pytest.raises(LinkError, match="already in use"):
            open_link(f"udpin:127.0.0.1:{port}")
        code = cli.main(["run", "missions/small.yaml", "--connect",
                         f"udpin:127.0.0.1:{port}"])
        assert code == 2
        err = capsys.readouterr().err
        assert f"port {port} is already in use" in err
    finally:
        first.close()


def test_listening_needs_an_explicit_host():
    with pytest.raises(LinkError, match="give the host"):
        open_link("udpin::14999")


def test_vehicle_sim_udpin_keeps_answering_its_ground_station_not_a_stranger():
    """vehicle-sim listening: the first ground station heard keeps the link; a stranger
    writing to the port afterwards gets nothing back."""
    from vehicle_sim.fleet import Fleet
    from vehicle_sim.server import links_for
    from vehicle_sim.testing import GroundStation
    from vehicle_sim.testing import small_mission as sim_mission

    fleet = Fleet(sim_mission(), seed=1)
    (link,) = links_for(fleet, ["udpin:127.0.0.1:0"], 14550)
    gcs, forger = _udp(), _udp()
    hb = GroundStation().heartbeat()
    try:
        addr = link.local_address
        gcs.sendto(hb, addr)
        now = 0.0
        for k in range(40):
            now += 0.1
            if k % 5 == 0:
                forger.sendto(hb, addr)
            time.sleep(0.002)
            link.read(now)
            fleet.step(now)
            link.flush()
        time.sleep(0.05)
        to_gcs, to_forger = _drain(gcs), _drain(forger)
    finally:
        link.close()
        gcs.close()
        forger.close()
    assert to_gcs and to_forger == []
