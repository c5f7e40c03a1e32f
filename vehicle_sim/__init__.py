"""vehicle-sim: simulated ArduCopter-like vehicles over MAVLink, with the search sensor.

Layout (sans-IO core, sockets at the edge):

- `world`: ground truth and the seeded sensor model;
- `kinematics`, `vehicle`: the point-mass copter and ArduCopter's mode/arming state machine;
- `params`, `telemetry`, `targets`, `sensor`: parameters, outgoing messages and streams,
  SET_POSITION_TARGET handling, the scan rule and SEARCH_* reports;
- `autopilot.SimVehicle` (with its message handlers in `handlers`): one vehicle's MAVLink
  behaviour; `fleet.Fleet`: all of them; `testing`: a fake ground station and a lockstep
  harness for tests;
- `server`, `cli`: UDP links and the `vehicle-sim` command (the only modules with sockets
  or a wall clock).

This package never imports `gcs_planner`. Importing it is cheap: the MAVLink dialect is
loaded by the modules that need it.
"""

from swarm_common import SwarmError

__all__ = ["SimError"]


class SimError(SwarmError):
    """The simulator was used wrongly (unknown system id, bad link URL, ...)."""
