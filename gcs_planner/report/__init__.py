"""What a search did: the mission record, the one summary shared by headless runs, live
runs and replays, the figures, and the exports for the ground team (exports/: built as
text, written by the command line).

May import `methods` (for its types) and `swarm_common`; never `offline`, `live`, `view`
or `cli`.
"""
