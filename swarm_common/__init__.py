"""What the planner and the simulator share: the mission file, geodesy, the grid, the dialect,
the world model (truth and sensor, for the simulator and the headless run) and ArduCopter's
numbers both sides agree on.

`vehicle_sim` must never import `gcs_planner` (the simulator cannot peek at the planner, and
the planner cannot peek at the ground truth through the simulator). Both still read the one
mission file and speak one MAVLink dialect, so those live here, in a package that imports
neither.
"""

__all__ = ["SwarmError"]


class SwarmError(Exception):
    """Base of every error this project raises on purpose."""
