"""The browser view of a search (`--view [HOST:]PORT` on run, demo and replay).

`state` turns the runtime's state (or a log at a given time) into whole JSON-ready frames,
with the helpers in `frames`; both are pure. `server` is the edge: an aiohttp server on a
thread of its own that serves the page shipped in `static/` and sends frames over a
WebSocket, never making the decision loop wait.

May import `methods`, `report`, `offline` and `swarm_common`; never `live` or `cli` (the
command line hands the live runtime to the view).
"""
