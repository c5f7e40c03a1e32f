"""Everything that decides a move: the paper's ACOAPF ant (`acoapf/`), `sweep`, the
baselines, homing, the shared decision batch, and `registry.make_agents`.

Pure numpy, no I/O, no clock. May import `swarm_common` only (never `report`, `offline`,
`live`, `view` or `cli`).
"""
