"""Run inside a private network namespace by tests/test_fence_upload.py: one ArduCopter SITL
(`gcs_planner.live.sitl`), the planner's fence uploader (`gcs_planner.live.protocol.fence`) on a
pymavlink link to it, then the fence read back with MISSION_REQUEST_LIST / _INT. Prints one
JSON line: what was sent and what came back; stops SITL whatever happens."""

from __future__ import annotations

import json
import sys
import tempfile
import time

from pymavlink import mavutil

from gcs_planner.live.protocol.fence import FenceUpload, plan_fence
from gcs_planner.live.sitl import Sitl, find_arducopter, in_netns
from swarm_common.grid import GridFrame
from swarm_common.mission import load_mission

FENCE = 1


def main() -> int:
    if not in_netns():
        print("run me through gcs_planner.live.sitl.netns_argv", file=sys.stderr)
        return 2
    mission = load_mission(sys.argv[1])
    grid = GridFrame(mission.grid, mission.origin)
    threats = {}
    for k, th in enumerate(mission.truth.threats):
        ll = grid.latlon_of_xy(th.x, th.y)
        threats[k] = (int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7)), float(th.radius))
    items = plan_fence(grid, threats)
    home = grid.latlon_of_cell(mission.uavs[0].cell)
    with tempfile.TemporaryDirectory() as d:
        sitl = Sitl.start(find_arducopter(), workdir=d, instance=0, sysid=1,
                          home=(home.lat, home.lon, mission.origin.alt, 0.0), speedup=5)
        try:
            sitl.wait_listening()
            conn = mavutil.mavlink_connection(sitl.url, source_system=255, source_component=190)
            conn.wait_heartbeat(timeout=60)
            logs: list[str] = []
            kinds: set[str] = set()
            up = FenceUpload(sysid=1, compid=1, timeout=2.0, retries=5, log=logs.append)
            up.want(items, time.monotonic())
            deadline = time.monotonic() + 60
            while up.busy and time.monotonic() < deadline:
                for msg in up.outbox:
                    conn.mav.send(msg)
                up.outbox.clear()
                msg = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST",
                                            "MISSION_ACK"], blocking=True, timeout=0.2)
                if msg is not None:
                    kinds.add(msg.get_type())
                    up.handle(msg, time.monotonic())
                up.tick(time.monotonic())
            for msg in up.outbox:
                conn.mav.send(msg)
            got = []
            conn.mav.mission_request_list_send(1, 1, FENCE)
            count = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=10)
            for seq in range(count.count if count is not None else 0):
                for _ in range(5):
                    conn.mav.mission_request_int_send(1, 1, seq, FENCE)
                    it = conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=2)
                    if it is not None and it.seq == seq:
                        got.append([it.command, it.param1, it.x, it.y])
                        break
            conn.mav.mission_ack_send(1, 1, 0, FENCE)
            print(json.dumps({
                "sent": [[i.command, i.param1, i.lat, i.lon] for i in items],
                "stored": up.stored is not None, "logs": logs, "requests": sorted(kinds),
                "count": count.count if count is not None else None, "got": got}))
        finally:
            sitl.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
