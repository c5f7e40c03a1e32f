"""The ground station on real links: the sans-IO runtime and its parts, the per-vehicle
protocol (`protocol/`), transports, the live run, resume, playback, SITL and the demo.

May import `methods`, `report`, `offline` (tlog, log reading) and `swarm_common`; never
`view` or `cli`.
"""
