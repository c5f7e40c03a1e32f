"""Work without vehicles: the headless run, the Monte-Carlo bench, the tlog reader and
writer, and replays of a mission log (score, re-decide).

May import `methods`, `report` and `swarm_common`; never `live`, `view` or `cli`.
"""
