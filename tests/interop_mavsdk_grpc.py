"""Run inside a private network namespace by tests/test_interop_gcs.py (mavsdk_server, which
mavsdk-grpc starts, listens for gRPC on every interface; in the namespace nothing outside
can reach it): vehicle-sim with the given one-UAV mission, MAVSDK's gRPC binding flying it.
Prints "all done" and exits 0 when every step worked; stops everything it started."""

from __future__ import annotations

import asyncio
import math
import socket
import subprocess
import sys


def _free(kind: int) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


async def _first(stream, pred):
    async for value in stream:
        if pred(value):
            return value
    raise AssertionError("stream ended")


async def fly(udp: int, grpc_port: int) -> None:
    from mavsdk_grpc import System
    from mavsdk_grpc.mission_raw import MissionItem

    drone = System(port=grpc_port)
    await drone.connect(system_address=f"udpin://127.0.0.1:{udp}")
    await _first(drone.core.connection_state(), lambda s: s.is_connected)
    gps = await _first(drone.telemetry.gps_info(), lambda g: g.fix_type.value >= 3)
    assert gps.num_satellites >= 6
    home = await _first(drone.telemetry.home(), lambda h: not math.isnan(h.latitude_deg))
    print("gps", gps, "home", home.latitude_deg, home.longitude_deg, flush=True)
    await drone.action.arm()
    await drone.action.set_takeoff_altitude(20.0)
    await drone.action.takeoff()
    p = await _first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 19.5)
    lat = p.latitude_deg + 0.0005
    await drone.action.goto_location(lat, p.longitude_deg, p.absolute_altitude_m, float("nan"))
    await _first(drone.telemetry.position(), lambda q: abs(q.latitude_deg - lat) < 2e-6)
    print("goto done", flush=True)
    items = [MissionItem(k, 6 if k else 0, 16, int(k == 0), 1, 0, 0, 0, 0,
                         int(round((lat + k * 1e-4) * 1e7)), int(round(p.longitude_deg * 1e7)),
                         20.0 if k else 584.0, 0) for k in range(3)]
    await drone.mission_raw.upload_mission(items)
    got = await drone.mission_raw.download_mission()
    assert [(i.x, i.y, i.z) for i in got[1:]] == [(i.x, i.y, i.z) for i in items[1:]], got
    fence = [MissionItem(k, 0, 5001, 0, 1, 4.0, 0, 0, 0, int(round((p.latitude_deg + a) * 1e7)),
                         int(round((p.longitude_deg + b) * 1e7)), 0.0, 1)
             for k, (a, b) in enumerate([(-0.01, -0.01), (-0.01, 0.01), (0.01, 0.01),
                                         (0.01, -0.01)])]
    await drone.mission_raw.upload_geofence(fence)
    got = await drone.mission_raw.download_geofence()
    assert [(i.command, i.x, i.y) for i in got] == [(i.command, i.x, i.y) for i in fence], got
    await drone.geofence.clear_geofence()
    assert await drone.mission_raw.download_geofence() == []
    print("mission and fence done", flush=True)
    await drone.action.return_to_launch()
    await _first(drone.telemetry.position(), lambda q: q.relative_altitude_m < 15.5)
    await drone.action.land()
    await _first(drone.telemetry.armed(), lambda a: not a)
    print("all done", flush=True)


def main() -> int:
    from gcs_planner.live.sitl import in_netns

    if not in_netns():
        print("run me through gcs_planner.live.sitl.netns_argv", file=sys.stderr)
        return 2
    udp, grpc_port = _free(socket.SOCK_DGRAM), _free(socket.SOCK_STREAM)
    sim = subprocess.Popen([sys.executable, "-m", "vehicle_sim.cli", sys.argv[1], "--speedup",
                            "5", "--out", f"udpout:127.0.0.1:{udp}"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        asyncio.run(asyncio.wait_for(fly(udp, grpc_port), 180))
    finally:
        sim.terminate()
        try:
            sim.wait(10)
        except subprocess.TimeoutExpired:
            sim.kill()
            sim.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
