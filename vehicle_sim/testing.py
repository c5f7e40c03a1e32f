"""Helpers for tests that fly the simulator in lockstep: a fake ground station, a harness.

Shipped with the package (as PettingZoo ships its API tests) so the planner's tests can use
the same fakes. No sockets, no clock: `Lockstep` owns a simulated clock and a `Fleet`, and
`GroundStation` is a MAVLink codec with a system id (255 by default, ArduPilot's
SYSID_MYGCS) that encodes what a GCS would send and decodes what the vehicles answer.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from swarm_common.dialect import mavlink, new_codec
from swarm_common.mission import Mission, mission_from_dict
from vehicle_sim.fleet import Fleet

__all__ = ["GroundStation", "Lockstep", "small_mission"]


def small_mission(**sections: Any) -> Mission:
    """A 10 x 10 grid of 50 m cells with two UAVs launched far apart; override any section.

    Altitude 20 m (scans from 18 m), EKF ready 3 s after boot, one target, one threat.
    """
    data: dict[str, Any] = {
        "name": "small",
        "grid": {"cols": 10, "rows": 10, "cell_size": 50.0},
        "sensor": {"radius": 100.0, "p_detect": 0.9, "p_false": 0.1},
        "uavs": [{"sysid": 1, "cell": [1, 0], "heading": 0.0},
                 {"sysid": 2, "cell": [7, 6], "heading": 90.0}],
        "flight": {"altitude": 20.0},
        "vehicle": {"ekf_ready_s": 3.0},
        "truth": {"targets": [{"x": 120.0, "y": 80.0}, {"x": 330.0, "y": 270.0}],
                  "threats": [{"x": 420.0, "y": 60.0, "radius": 40.0}]},
    }
    data.update(sections)
    return mission_from_dict(data, "small")


class GroundStation:
    """Encodes a GCS's packets and decodes the vehicles' (one parser per vehicle link)."""

    def __init__(self, sysid: int = 255, compid: int = 190):
        self.m = mavlink()
        self.sysid = sysid
        self.codec = new_codec(sysid, compid)
        self._parsers: dict[Any, Any] = {}

    def pack(self, msg: Any) -> bytes:
        return msg.pack(self.codec)

    def heartbeat(self) -> bytes:
        m = self.m
        return self.pack(self.codec.heartbeat_encode(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID,
                                                     0, 0, m.MAV_STATE_ACTIVE))

    def command(self, target: int, command: int, *params: float, component: int = 1) -> bytes:
        p = list(params) + [0.0] * (7 - len(params))
        return self.pack(self.codec.command_long_encode(target, component, command, 0, *p))

    def set_mode(self, target: int, mode: int) -> bytes:
        return self.command(target, self.m.MAV_CMD_DO_SET_MODE,
                            self.m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)

    def arm(self, target: int, arm: bool = True, force: bool = False) -> bytes:
        magic = (2989.0 if arm else 21196.0) if force else 0.0
        return self.command(target, self.m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if arm else 0.0,
                            magic)

    def takeoff(self, target: int, alt: float) -> bytes:
        return self.command(target, self.m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt)

    def goto_local(self, target: int, north: float, east: float, down: float,
                   frame: int | None = None, type_mask: int = 0b0000110111111000) -> bytes:
        frame = self.m.MAV_FRAME_LOCAL_NED if frame is None else frame
        return self.pack(self.codec.set_position_target_local_ned_encode(
            0, target, 1, frame, type_mask, north, east, down, 0, 0, 0, 0, 0, 0, 0, 0))

    def param_set(self, target: int, name: str, value: float, kind: int = 9) -> bytes:
        return self.pack(self.codec.param_set_encode(target, 1, name.encode(), value, kind))

    def param_read(self, target: int, name: str) -> bytes:
        return self.pack(self.codec.param_request_read_encode(target, 1, name.encode(), -1))

    def decode(self, link: Any, packets: list[bytes]) -> list[Any]:
        parser = self._parsers.get(link)
        if parser is None:
            parser = self._parsers[link] = new_codec(self.sysid, 191)
        out = []
        for p in packets:
            out.extend(parser.parse_buffer(p) or [])
        return out


class Lockstep:
    """A fleet stepped by the test's own clock; collects every decoded message per sysid."""

    def __init__(self, mission: Mission, seed: int = 1, dt: float = 0.1,
                 gcs: GroundStation | None = None, start_time: float = 0.0):
        self.fleet = Fleet(mission, seed=seed, start_time=start_time)
        self.gcs = gcs or GroundStation()
        self.dt = dt
        self.start_time = start_time
        self.now = start_time
        self._steps = 0   # the clock counts steps, so it does not drift at large times
        self.inbox: dict[int, list[Any]] = {s: [] for s in self.fleet.vehicles}
        self.heartbeats = False  # send a GCS heartbeat to every vehicle once a second

    def _collect(self) -> list[tuple[int, Any]]:
        new = []
        for sysid, packets in self.fleet.outgoing().items():
            msgs = self.gcs.decode(sysid, packets)
            self.inbox[sysid].extend(msgs)
            new.extend((sysid, m) for m in msgs)
        return new

    def send(self, sysid: int, data: bytes) -> list[Any]:
        """Deliver `data` to vehicle `sysid` now; the messages it answered with."""
        self.fleet.receive(sysid, data, self.now)
        return [m for s, m in self._collect() if s == sysid]

    def advance(self, seconds: float) -> list[tuple[int, Any]]:
        """Run the clock forward; every (sysid, message) produced meanwhile."""
        out = []
        end = self.now + seconds
        while self.now < end - 1e-6:
            before = int(self._steps * self.dt + 1e-9)
            self._steps += 1
            elapsed = round(self._steps * self.dt, 9)
            self.now = self.start_time + elapsed
            if self.heartbeats and int(elapsed + 1e-9) != before:
                for sysid in self.fleet.vehicles:
                    self.fleet.receive(sysid, self.gcs.heartbeat(), self.now)
            self.fleet.step(self.now)
            out.extend(self._collect())
        return out

    def run_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Advance until `predicate()` holds (checked every dt) or `timeout` sim seconds."""
        end = self.now + timeout
        while not predicate():
            if self.now >= end:
                return False
            self.advance(self.dt)
        return True

    def acks(self, sysid: int, command: int) -> list[int]:
        return acks(self.inbox[sysid], command)

    def texts(self, sysid: int) -> list[str]:
        return [m.text for m in self.inbox[sysid] if m.get_type() == "STATUSTEXT"]

    def of_type(self, sysid: int, name: str) -> list[Any]:
        return [m for m in self.inbox[sysid] if m.get_type() == name]

    def fly_to_altitude(self, sysid: int, alt: float | None = None) -> None:
        """GUIDED, arm (after the EKF is ready) and take off to `alt` (default: mission's)."""
        v = self.fleet.vehicles[sysid]
        alt = self.fleet.mission.flight.altitude if alt is None else alt
        self.run_until(lambda: v.ekf_ready, 60.0)
        self.send(sysid, self.gcs.set_mode(sysid, 4))
        self.send(sysid, self.gcs.arm(sysid))
        self.send(sysid, self.gcs.takeoff(sysid, alt))
        if not self.run_until(lambda: abs(v.position_ned[2] + alt) < 1e-6, 120.0):
            raise AssertionError(f"vehicle {sysid} did not reach {alt} m")


def acks(msgs, command: int) -> list[int]:
    """The results of the COMMAND_ACKs for `command` among `msgs`, in order."""
    return [m.result for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == command]
