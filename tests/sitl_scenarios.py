"""Scenarios against real ArduCopter SITL, run inside a private network namespace.

Each scenario is run by `tests/test_sitl.py` as a child process in its own `unshare -n`
(see `gcs_planner.sitl`), prints one JSON object with what it measured on its last line, and
stops every process it started. Run one by hand as root:

    python -m gcs_planner.sitl exec -- .venv/bin/python tests/sitl_scenarios.py boot
"""

from __future__ import annotations

import json
import sys
import tempfile
import time

from pymavlink import mavutil

from gcs_planner.sitl import Sitl, find_arducopter, in_netns

HOME = (-35.363262, 149.165237, 584.0, 0.0)


def connect(url: str, timeout: float = 20.0):
    """A pymavlink connection that waits for SITL to accept."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return mavutil.mavlink_connection(url, source_system=254, source_component=190)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def read_param(conn, sysid: int, name: str, timeout: float = 10.0) -> float | None:
    deadline = time.monotonic() + timeout
    conn.mav.param_request_read_send(sysid, 1, name.encode(), -1)
    sent = time.monotonic()
    while time.monotonic() < deadline:
        msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if msg is not None and msg.param_id == name:
            return msg.param_value
        if time.monotonic() - sent > 1.0:
            conn.mav.param_request_read_send(sysid, 1, name.encode(), -1)
            sent = time.monotonic()
    return None


def scenario_boot() -> dict:
    """One SITL: it boots, answers as its system id, and takes extra parameters."""
    with tempfile.TemporaryDirectory() as d:
        sitl = Sitl.start(find_arducopter(), workdir=d, instance=2, sysid=7, home=HOME,
                          params={"FS_GCS_TIMEOUT": 7})
        try:
            sitl.wait_listening()
            conn = connect(sitl.url)
            hb = conn.wait_heartbeat(timeout=20)
            out = {"sysid": hb.get_srcSystem(), "autopilot": hb.autopilot,
                   "FS_GCS_TIMEOUT": read_param(conn, 7, "FS_GCS_TIMEOUT"),
                   "FS_GCS_ENABLE": read_param(conn, 7, "FS_GCS_ENABLE")}
            conn.close()
            return out
        finally:
            sitl.stop()


SCENARIOS = {"boot": scenario_boot}


def main(argv: list[str]) -> int:
    if not in_netns():
        print("run inside a private network namespace (see gcs_planner.sitl)", file=sys.stderr)
        return 2
    if find_arducopter() is None:
        print("no ArduCopter SITL binary", file=sys.stderr)
        return 2
    result = SCENARIOS[argv[0]](*argv[1:])
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
