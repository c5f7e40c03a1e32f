"""`Fleet`: every UAV of a mission as `SimVehicle`s over one shared ground truth.

Sans-IO like its vehicles: a test or the UDP server feeds it bytes and sim time and drains
packets. Two ways in: `receive(sysid, data, now)` is that vehicle's own link (one SITL
instance per vehicle), `receive_shared(data, now)` is one link that every vehicle hears
(a mesh radio); each vehicle keeps a separate parser per link and ignores what is
addressed to another system id.
"""

from __future__ import annotations

from collections.abc import Callable

from swarm_common.grid import GridFrame
from swarm_common.mission import Mission, MissionError
from swarm_common.world import World
from vehicle_sim import SimError
from vehicle_sim.autopilot import OWN_LINK, SHARED_LINK, SimVehicle

__all__ = ["OWN_LINK", "SHARED_LINK", "Fleet"]


class Fleet:
    """The mission's vehicles, keyed by system id in ascending order."""

    def __init__(self, mission: Mission, seed: int = 1, start_time: float = 0.0,
                 signing_key: bytes | None = None, builtin_sensor: bool = True,
                 signing_clock: Callable[[], float] | None = None):
        """`builtin_sensor` False: the vehicles have no search sensor of their own (their
        scans come from payloads, `vehicle_sim.payload`), as ArduCopters. `signing_clock`:
        Unix time now for the signing timestamps (the edge gives the wall clock; without
        it, sim time from `start_time`)."""
        if mission.truth is None:
            raise MissionError(f"mission {mission.name!r}: truth: missing; the simulator needs "
                               "the ground truth (targets and threats)")
        self.mission = mission
        self.seed = seed
        self.grid = GridFrame(mission.grid, mission.origin)
        self.world = World(self.grid, mission.sensor, mission.truth, mission.events)
        self.vehicles: dict[int, SimVehicle] = {
            u.sysid: SimVehicle(mission, u, self.world, seed=seed, boot_time=start_time,
                                signing_key=signing_key, builtin_sensor=builtin_sensor,
                                signing_clock=signing_clock)
            for u in sorted(mission.uavs, key=lambda u: u.sysid)
        }

    def __getitem__(self, sysid: int) -> SimVehicle:
        try:
            return self.vehicles[sysid]
        except KeyError:
            raise SimError(f"no vehicle with system id {sysid} in mission "
                           f"{self.mission.name!r}") from None

    def step(self, now: float) -> None:
        for v in self.vehicles.values():
            v.step(now)

    def receive(self, sysid: int, data: bytes, now: float) -> None:
        """Bytes on vehicle `sysid`'s own link."""
        self[sysid].receive(data, now, OWN_LINK)

    def receive_shared(self, data: bytes, now: float) -> None:
        """Bytes on the shared link: every vehicle hears them."""
        for v in self.vehicles.values():
            v.receive(data, now, SHARED_LINK)

    def outgoing(self) -> dict[int, list[bytes]]:
        """Each vehicle's packets since the last call (empty lists included)."""
        return {sysid: v.outgoing() for sysid, v in self.vehicles.items()}

    @property
    def alive(self) -> list[int]:
        return [s for s, v in self.vehicles.items() if v.alive]
