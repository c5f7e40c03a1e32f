"""The ground station: connects to every vehicle over MAVLink and runs a search decision
loop per vehicle.

Packages, bottom to top (each imports only those below it and `swarm_common`):
`methods` (what decides a move), `report` (record and summary of a mission), `offline`
(headless runs, benchmarks, logs and replays), `live` (the runtime on real links), `view`
(the browser view), `cli` (the command line). Nothing here imports the simulator: the
planner knows it only through MAVLink. See docs/architecture.md.
"""
