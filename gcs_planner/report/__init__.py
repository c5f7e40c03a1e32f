"""What a search did: the mission record, the one summary shared by headless runs, live
runs and replays, and the figures.

May import `methods` (for its types) and `swarm_common`; never `offline`, `live`, `view`
or `cli`.
"""
