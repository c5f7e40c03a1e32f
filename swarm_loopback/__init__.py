"""The in-process loopback harness: planner and simulator joined by in-memory MAVLink links.

The one package that imports both halves (`gcs_planner` and `vehicle_sim`), for tests and
benchmarks; neither half imports it.
"""

from swarm_loopback.lockstep import EPOCH, LockstepResult, run_lockstep

__all__ = ["EPOCH", "LockstepResult", "run_lockstep"]
