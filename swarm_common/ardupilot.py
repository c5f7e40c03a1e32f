"""ArduCopter's numbers that both sides agree on: the ground station's identity, the modes.

The planner flies as system 255 (ArduPilot's default SYSID_MYGCS, so the vehicles' GCS
failsafe counts its heartbeats) and component MAV_COMP_ID_MISSIONPLANNER; vehicle-sim's
parameters default to the same id. `COPTER_MODES` names ArduCopter's custom modes as its
HEARTBEAT reports them (the ones this project meets).
"""

from __future__ import annotations

from swarm_common.dialect import mavlink

__all__ = ["COPTER_MODES", "GCS_COMPID", "GCS_SYSID"]

GCS_SYSID = 255
GCS_COMPID = mavlink().MAV_COMP_ID_MISSIONPLANNER

COPTER_MODES = {0: "STABILIZE", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
                9: "LAND", 16: "POSHOLD", 17: "BRAKE", 21: "SMART_RTL"}
