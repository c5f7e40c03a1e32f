"""The plan as each vehicle's geofence: one `FenceUpload` per vehicle (protocol/fence.py),
the threats learned so far, and sending the fence again whenever a new threat is seen.

The search area goes up as an inclusion polygon at a vehicle's first heartbeat; every threat
reported later is added as an exclusion circle, to every vehicle that holds a fence or is
being given one. A vehicle taken over is never sent another fence item.
Sans-IO: packets go out through `Links`, the time comes in with each call.
"""

from __future__ import annotations

from collections.abc import Callable

from gcs_planner.live.links import Links
from gcs_planner.live.protocol.fence import FenceUpload, plan_fence
from gcs_planner.live.protocol.vehicle import VehicleLink
from gcs_planner.methods.acoapf.agent import KnownThreat
from swarm_common.ardupilot import GCS_SYSID
from swarm_common.grid import GridFrame

__all__ = ["FENCE_REPLIES", "Fencing"]

# the vehicle's side of a fence upload (gcs_planner/live/protocol/fence.py)
FENCE_REPLIES = {"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"}


class Fencing:
    """Every vehicle's fence upload, and the threats they are built from."""

    def __init__(self, *, grid: GridFrame, vehicles: dict[int, VehicleLink], net: Links,
                 log: Callable[[str], None], say: Callable[[str], None], upload: bool,
                 timeout: float, retries: int):
        """`say`: a line for the operator (STATUSTEXT); `upload`: whether to upload at all,
        `timeout` and `retries` for each step of an upload (the planner's command ones)."""
        self.grid = grid
        self.vehicles = vehicles
        self.net = net
        self.log = log
        self.say = say
        # the plan as each vehicle's geofence (protocol/fence.py), and what was learned
        self.threats_seen: dict[int, tuple[int, int, float]] = {}
        self.fences: dict[int, FenceUpload] = {}
        if upload:
            for sysid, v in self.vehicles.items():
                self.fences[sysid] = FenceUpload(
                    sysid=sysid, compid=v.compid, timeout=timeout,
                    retries=retries, log=log, on_done=self._fence_done)

    def heard(self, sysid: int, now: float) -> None:
        """A heartbeat of `sysid`: a fence for it, if it has none and none is on its way."""
        fence = self.fences.get(sysid)
        if fence is not None and fence.stored is None and not fence.busy:
            fence.want(plan_fence(self.grid, self.threats_seen), now)

    def threat(self, sysid: int, msg, t: KnownThreat, now: float) -> None:
        """A SEARCH_THREAT of `sysid` (`t`, in the mission frame): a new one goes into
        every fence."""
        if msg.threat_id not in self.threats_seen:
            self.threats_seen[msg.threat_id] = (int(msg.lat), int(msg.lon), float(msg.radius))
            self.log(f"UAV {sysid}: threat {msg.threat_id} at ({t.x:.0f}, {t.y:.0f}) m, "
                     f"radius {t.radius:.0f} m")
            self.say(f"threat at {t.x:.0f},{t.y:.0f} m r {t.radius:.0f} m (UAV {sysid})")
            items = plan_fence(self.grid, self.threats_seen)
            for fence in self.fences.values():
                if fence.stored is not None or fence.busy:
                    fence.want(items, now)

    def reply(self, sysid: int, msg, now: float) -> None:
        """The vehicle's side of an upload (one of `FENCE_REPLIES`), if addressed to us."""
        fence = self.fences.get(sysid)
        if fence is not None and msg.target_system in (0, GCS_SYSID):
            fence.handle(msg, now)

    def tick(self, now: float) -> None:
        """Time-outs and retries; what each upload has to send, to its vehicle."""
        for sysid, fence in self.fences.items():
            fence.tick(now)
            if fence.outbox:
                msgs, fence.outbox = fence.outbox, []
                if not self.vehicles[sysid].taken_over:  # never commanded again
                    for msg in msgs:
                        self.net.send_to(sysid, msg)

    def _fence_done(self, sysid: int, items) -> None:
        circles = len(items) - 4
        self.log(f"UAV {sysid}: fence stored (search area, {circles} threat circle(s))")
        self.say(f"fence to UAV {sysid}: area + {circles} threats")
