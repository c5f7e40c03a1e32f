"""The search payload for any autopilot: a MAVLink camera component between vehicle and GCS.

Against ArduCopter SITL or a real copter the search sensor cannot live inside the autopilot
(as it does in `SimVehicle`). `Payload` is that sensor as its own component of the vehicle
(MAV_COMP_ID_CAMERA, 100), sitting on the autopilot's link the way mavlink-router or
MAVProxy's `--out` sit between a vehicle and a ground station. Sans-IO: bytes from either
side go in, bytes for either side come out; `vehicle_sim.payload_link` puts it on sockets.

What it does:

- **forwards** every MAVLink frame both ways byte for byte (the autopilot's console text
  and bad data are dropped and counted), except what is addressed to this component;
- **heartbeats** as MAV_TYPE_CAMERA, one after each autopilot heartbeat (so at the
  vehicle's own rate, in the vehicle's time), to both sides;
- **scans** with the same sensor model and scan rule as vehicle-sim's built-in sensor
  (`vehicle_sim.sensor.SearchSensor`, the same `World.scan` and `sensor_rng(seed, sysid)`
  stream): the rule is evaluated at each GLOBAL_POSITION_INT of the autopilot (its lat/lon
  in the mission frame, relative_alt above home; flying = armed and off the ground), and
  each scan goes to the GCS as SEARCH_THREAT(s) then SEARCH_SCAN part(s) from this
  component;
- **triggers**: MAV_CMD_DO_DIGICAM_CONTROL addressed to (sysid, 100) with param5 = 1 is
  ACCEPTED and takes a scan at once if the scan condition holds at the last position,
  else TEMPORARILY_REJECTED; any other param5 is ACCEPTED and does nothing.
- `drop` (0..1, seeded) loses that fraction of scans after they are taken, as a flaky
  camera link would: the sensor's draws are the same, the GCS just never hears of them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from swarm_common.dialect import mavlink, new_codec
from swarm_common.geo import LatLon
from swarm_common.grid import GridFrame
from swarm_common.mission import Mission, MissionError
from vehicle_sim.sensor import SearchSensor
from vehicle_sim.world import World, sensor_rng

__all__ = ["CAMERA_COMPID", "Payload"]

_m = mavlink()
CAMERA_COMPID = _m.MAV_COMP_ID_CAMERA  # 100
AUTOPILOT_COMPID = 1


class Payload:
    """The search payload of vehicle `sysid`."""

    def __init__(self, mission: Mission, sysid: int, *, seed: int = 1,
                 compid: int = CAMERA_COMPID, drop: float = 0.0):
        if mission.truth is None:
            raise MissionError(f"mission {mission.name!r}: truth: missing; the payload needs "
                               "the ground truth (targets and threats)")
        if sysid not in {u.sysid for u in mission.uavs}:
            raise MissionError(f"mission {mission.name!r}: no UAV with system id {sysid}")
        if not 0.0 <= drop <= 1.0:
            raise MissionError(f"drop fraction must be within [0, 1], got {drop!r}")
        self.sysid = sysid
        self.compid = compid
        self.grid = GridFrame(mission.grid, mission.origin)
        world = World(self.grid, mission.sensor, mission.truth)
        self.sensor = SearchSensor(mission, world, sensor_rng(seed, sysid))
        uav = next(u for u in mission.uavs if u.sysid == sysid)
        if uav.home is not None:  # the launch scan where the vehicle stands
            self.sensor.launch_at(uav.cell, *self.grid.xy_of_latlon(LatLon(uav.home.lat,
                                                                           uav.home.lon)))
        self.drop = drop
        self._drop_rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xD809,
                                                                       int(sysid)]))
        self.codec = new_codec(sysid, compid)  # packs this component's own messages
        self._from_ap = new_codec(sysid, compid)
        self._from_gcs = new_codec(sysid, compid)
        self.to_gcs: list[bytes] = []
        self.to_autopilot: list[bytes] = []
        self.armed = False
        self.landed: bool | None = None
        self._last_pos: tuple[float, float, float, int] | None = None  # x, y, alt, ms
        self.scans_taken = 0
        self.scans_dropped = 0
        self.forwarded = {"to_gcs": 0, "to_autopilot": 0}
        self.junk_bytes = 0

    # ------------------------------------------------------------------ bytes in
    def from_autopilot(self, data: bytes) -> None:
        """Bytes from the autopilot's link (a stream: frames may be split anywhere)."""
        for msg in self._parse(self._from_ap, data):
            self.to_gcs.append(bytes(msg.get_msgbuf()))
            self.forwarded["to_gcs"] += 1
            if msg.get_srcSystem() != self.sysid or msg.get_srcComponent() != AUTOPILOT_COMPID:
                continue
            mtype = msg.get_type()
            if mtype == "HEARTBEAT":
                self.armed = bool(msg.base_mode & _m.MAV_MODE_FLAG_SAFETY_ARMED)
                self._heartbeat()
            elif mtype == "EXTENDED_SYS_STATE":
                self.landed = msg.landed_state == _m.MAV_LANDED_STATE_ON_GROUND
            elif mtype == "GLOBAL_POSITION_INT":
                self._position(msg)

    def from_gcs(self, data: bytes) -> None:
        """Bytes from the ground station's side."""
        for msg in self._parse(self._from_gcs, data):
            tsys = getattr(msg, "target_system", None)
            tcomp = getattr(msg, "target_component", None)
            if tsys == self.sysid and tcomp == self.compid:
                if msg.get_type() == "COMMAND_LONG":
                    self._command(msg)
                continue  # addressed to this component only
            self.to_autopilot.append(bytes(msg.get_msgbuf()))
            self.forwarded["to_autopilot"] += 1

    def outgoing(self) -> tuple[list[bytes], list[bytes]]:
        """(for the GCS, for the autopilot) since the last call."""
        out = (self.to_gcs, self.to_autopilot)
        self.to_gcs, self.to_autopilot = [], []
        return out

    def _parse(self, codec: Any, data: bytes) -> list[Any]:
        try:
            msgs = codec.parse_buffer(data) or []
        except _m.MAVError:
            self.junk_bytes += len(data)
            return []
        good = []
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self.junk_bytes += len(msg.get_msgbuf())
            else:
                good.append(msg)
        return good

    # ------------------------------------------------------------------ the sensor
    def _flying(self, alt: float) -> bool:
        if not self.armed:
            return False
        return not self.landed if self.landed is not None else alt > 0.5

    def _position(self, msg: Any) -> None:
        if not (msg.lat or msg.lon):  # 0, 0: no position yet
            return
        x, y = self.grid.xy_of_latlon(LatLon(msg.lat * 1e-7, msg.lon * 1e-7))
        alt = msg.relative_alt / 1000.0
        self._last_pos = (x, y, alt, msg.time_boot_ms)
        cell = self.sensor.tick(x, y, alt, self._flying(alt))
        if cell is not None:
            self._scan(cell, msg.time_boot_ms, msg.lat, msg.lon)

    def _scan(self, cell: tuple[int, int], ms: int, lat_e7: int, lon_e7: int) -> None:
        scan = self.sensor.take(cell, ms / 1000.0)
        self.scans_taken += 1
        if self.drop and self._drop_rng.random() < self.drop:
            self.scans_dropped += 1
            return
        for msg in self.sensor.messages(self.codec, scan, ms, lat_e7, lon_e7):
            self._emit(msg)

    def _command(self, msg: Any) -> None:
        result = _m.MAV_RESULT_ACCEPTED
        if msg.command != _m.MAV_CMD_DO_DIGICAM_CONTROL:
            result = _m.MAV_RESULT_UNSUPPORTED
        elif msg.param5 == 1:
            cell = None
            if self._last_pos is not None:
                x, y, alt, ms = self._last_pos
                cell = self.sensor.cell_in_view(x, y, alt, self._flying(alt))
            if cell is None:
                result = _m.MAV_RESULT_TEMPORARILY_REJECTED
            else:
                ll = self.grid.latlon_of_xy(x, y)
                self._ack(msg, result)
                self._scan(cell, ms, int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7)))
                return
        self._ack(msg, result)

    def _ack(self, msg: Any, result: int) -> None:
        self._emit(self.codec.command_ack_encode(msg.command, result, 0, 0,
                                                 msg.get_srcSystem(), msg.get_srcComponent()))

    def _heartbeat(self) -> None:
        hb = self.codec.heartbeat_encode(_m.MAV_TYPE_CAMERA, _m.MAV_AUTOPILOT_INVALID, 0, 0,
                                         _m.MAV_STATE_ACTIVE)
        data = hb.pack(self.codec)
        self.codec.seq = (self.codec.seq + 1) % 256
        self.to_gcs.append(data)
        self.to_autopilot.append(data)

    def _emit(self, msg: Any) -> None:
        self.to_gcs.append(msg.pack(self.codec))
        self.codec.seq = (self.codec.seq + 1) % 256
