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
  else TEMPORARILY_REJECTED; any other param5 is ACCEPTED and does nothing. param6 is
  MAVLink's command identity: the same non-zero identity again from the same station is
  the same shot, so its scan is resent, not drawn anew (as vehicle-sim's autopilot does);
- **resends**: it keeps the reports of its last `KEPT_SCANS` scans, and
  MAV_CMD_REQUEST_MESSAGE(SEARCH_SCAN, param2 = scan_seq, or -1 for the latest) addressed
  to it is ACCEPTED and that scan's SEARCH_THREAT(s) and SEARCH_SCAN part(s) are sent
  again (same scan_seq, same detections; FAILED when it has no such scan), so a lost
  datagram never costs a new sensor draw;
- **signing** (MAVLink 2, `swarm_common.signing`): off until a key is set, by the caller (a
  payload provisioned with the vehicle's key) or by a SETUP_SIGNING for its system (target
  component 0, all of them, or its own), which it also forwards to the autopilot. With a
  key it signs what it sends, and from the ground station's side it takes and forwards
  only packets signed with the key (RADIO_STATUS and RADIO unsigned, ArduPilot's accept
  list); the rest are dropped and counted in `refused_unsigned`. It sits on the
  autopilot's first serial port (SITL's SERIAL0), which ArduPilot treats as USB and never
  checks, so it must not carry a stranger's packets there. The autopilot's side is a wire:
  forwarded as it comes. The signing timestamp follows the clock given to `touch(now)`;
- `drop` (0..1, seeded) loses that fraction of the scan report datagrams (each
  SEARCH_THREAT and SEARCH_SCAN part, resends too), as a flaky camera link would: the
  sensor's draws are the same, the GCS just does not hear them and asks again.
"""

from __future__ import annotations

import collections
from typing import Any

import numpy as np

from swarm_common import signing
from swarm_common.dialect import mavlink, new_codec
from swarm_common.geo import LatLon
from swarm_common.grid import GridFrame
from swarm_common.mission import Mission, MissionError
from swarm_common.world import World, sensor_rng
from vehicle_sim.sensor import SearchSensor

__all__ = ["CAMERA_COMPID", "KEPT_SCANS", "Payload"]

_m = mavlink()
CAMERA_COMPID = _m.MAV_COMP_ID_CAMERA  # 100
AUTOPILOT_COMPID = 1
KEPT_SCANS = 16  # scans whose reports are kept to be resent (as vehicle_sim.autopilot)


class Payload:
    """The search payload of vehicle `sysid`."""

    def __init__(self, mission: Mission, sysid: int, *, seed: int = 1,
                 compid: int = CAMERA_COMPID, drop: float = 0.0,
                 signing_key: bytes | None = None, now: float = 0.0):
        """`signing_key`: start with signing on (a provisioned payload); `now` is the Unix
        time its signing timestamps start from (then moved on by `touch`)."""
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
        self.reports_dropped = 0  # scan report datagrams lost on purpose (`drop`)
        self.resends = 0  # scans sent again, asked for by scan_seq or command identity
        # the reports of the last KEPT_SCANS scans by scan_seq, to be resent on request
        self.kept_scans: collections.OrderedDict[int, list[Any]] = collections.OrderedDict()
        self.shots: dict[tuple[int, int], tuple[int, int]] = {}  # source -> (identity, seq)
        self.signing_key: bytes | None = None
        self.refused_unsigned = 0  # from the GCS side: unsigned, badly signed or replayed
        self.now = now
        self._autopilot_timestamp = 0  # the latest signing timestamp the autopilot sent
        if signing_key is not None:
            self._set_signing(signing_key, signing.timestamp_of(now))
        self.forwarded = {"to_gcs": 0, "to_autopilot": 0}
        self.junk_bytes = 0

    # ------------------------------------------------------------------ bytes in
    def from_autopilot(self, data: bytes) -> None:
        """Bytes from the autopilot's link (a stream: frames may be split anywhere)."""
        for msg in self._parse(self._from_ap, data):
            buf = bytes(msg.get_msgbuf())
            self.to_gcs.append(buf)
            self.forwarded["to_gcs"] += 1
            if len(buf) > 13 and buf[0] == 0xFD and buf[2] & 1:  # signed (MAVLink 2 flag)
                self._autopilot_timestamp = max(self._autopilot_timestamp,
                                                int.from_bytes(buf[-12:-6], "little"))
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
            mtype = msg.get_type()
            if mtype == "SETUP_SIGNING" and tsys == self.sysid and tcomp in (0, self.compid):
                self._on_setup_signing(msg)
            if tsys == self.sysid and tcomp == self.compid:
                if mtype == "COMMAND_LONG":
                    self._command(msg)
                continue  # addressed to this component only
            self.to_autopilot.append(bytes(msg.get_msgbuf()))
            self.forwarded["to_autopilot"] += 1

    def outgoing(self) -> tuple[list[bytes], list[bytes]]:
        """(for the GCS, for the autopilot) since the last call."""
        out = (self.to_gcs, self.to_autopilot)
        self.to_gcs, self.to_autopilot = [], []
        return out

    def touch(self, now: float) -> None:
        """The clock (Unix seconds): signing timestamps never fall behind it."""
        self.now = now
        if self.signing_key is not None:
            signing.touch(self.codec, now)
            # and the GCS side's: a new stream is taken only if at most a minute behind it
            signing.touch(self._from_gcs, now)

    def _parse(self, codec: Any, data: bytes) -> list[Any]:
        try:
            msgs = codec.parse_buffer(data) or []
        except _m.MAVError:
            self.junk_bytes += len(data)
            return []
        good = []
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")):
                    self.refused_unsigned += 1
                else:
                    self.junk_bytes += len(msg.get_msgbuf())
            else:
                good.append(msg)
        return good

    # ------------------------------------------------------------------ signing
    def _set_signing(self, key: bytes | None, timestamp: int) -> None:
        """Sign what it sends and check what the GCS side sends; None turns it off."""
        self.signing_key = key
        for codec in (self.codec, self._from_gcs):
            if key is None:
                signing.disable(codec)
            else:
                signing.enable(codec, key, link_id=0, now=self.now)
                codec.signing.timestamp = max(codec.signing.timestamp, timestamp)

    def _on_setup_signing(self, msg: Any) -> None:
        """SETUP_SIGNING for this system: the key is the vehicle's, so the payload's too (it
        is forwarded to the autopilot as well); all zeros turns signing off."""
        key = bytes(msg.secret_key)
        if not any(key) and msg.initial_timestamp == 0:
            self._set_signing(None, 0)
        else:
            self._set_signing(key, int(msg.initial_timestamp))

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

    def _scan(self, cell: tuple[int, int], ms: int, lat_e7: int, lon_e7: int) -> int:
        """Take a scan, keep its reports, send them; its scan_seq."""
        scan = self.sensor.take(cell, ms / 1000.0)
        self.scans_taken += 1
        seq = scan.seq & 0xFFFF
        self.kept_scans[seq] = self.sensor.messages(self.codec, scan, ms, lat_e7, lon_e7)
        while len(self.kept_scans) > KEPT_SCANS:
            self.kept_scans.popitem(last=False)
        self._report(seq)
        return seq

    def _report(self, seq: int) -> None:
        """Send scan `seq`'s kept reports (each datagram may be lost, see `drop`)."""
        for msg in self.kept_scans[seq]:
            if self.drop and self._drop_rng.random() < self.drop:
                self.reports_dropped += 1
                continue
            self._emit(msg)

    def _resend(self, seq: int) -> None:
        self.resends += 1
        self._report(seq)

    def _command(self, msg: Any) -> None:
        if msg.command == _m.MAV_CMD_DO_DIGICAM_CONTROL:
            self._digicam(msg)
        elif msg.command == _m.MAV_CMD_REQUEST_MESSAGE:
            self._request_message(msg)
        else:
            self._ack(msg, _m.MAV_RESULT_UNSUPPORTED)

    def _digicam(self, msg: Any) -> None:
        """Shoot (param5 = 1); a shot asked for again with its identity (param6) by the same
        station is resent, not taken again."""
        if msg.param5 != 1:
            self._ack(msg, _m.MAV_RESULT_ACCEPTED)  # zoom, focus and the like
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        identity = int(msg.param6) if 0 < msg.param6 < 256 else 0
        last = self.shots.get(src)
        if identity and last is not None and last[0] == identity and last[1] in self.kept_scans:
            self._ack(msg, _m.MAV_RESULT_ACCEPTED)
            self._resend(last[1])
            return
        cell = None
        if self._last_pos is not None:
            x, y, alt, ms = self._last_pos
            cell = self.sensor.cell_in_view(x, y, alt, self._flying(alt))
        if cell is None:
            self._ack(msg, _m.MAV_RESULT_TEMPORARILY_REJECTED)
            return
        ll = self.grid.latlon_of_xy(x, y)
        self._ack(msg, _m.MAV_RESULT_ACCEPTED)
        seq = self._scan(cell, ms, int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7)))
        if identity:
            self.shots[src] = (identity, seq)

    def _request_message(self, msg: Any) -> None:
        """REQUEST_MESSAGE(SEARCH_SCAN, scan_seq or -1 the latest): that scan again."""
        if msg.param1 != _m.MAVLINK_MSG_ID_SEARCH_SCAN:
            self._ack(msg, _m.MAV_RESULT_FAILED)  # it has no other message to give
            return
        seq = int(msg.param2) if msg.param2 == msg.param2 and abs(msg.param2) < 2**31 else None
        if seq == -1 and self.kept_scans:
            seq = next(reversed(self.kept_scans))
        if seq not in self.kept_scans:
            self._ack(msg, _m.MAV_RESULT_FAILED)
            return
        self._ack(msg, _m.MAV_RESULT_ACCEPTED)
        self._resend(seq)

    def _ack(self, msg: Any, result: int) -> None:
        self._emit(self.codec.command_ack_encode(msg.command, result, 0, 0,
                                                 msg.get_srcSystem(), msg.get_srcComponent()))

    def _heartbeat(self) -> None:
        hb = self.codec.heartbeat_encode(_m.MAV_TYPE_CAMERA, _m.MAV_AUTOPILOT_INVALID, 0, 0,
                                         _m.MAV_STATE_ACTIVE)
        data = self._pack(hb)
        self.to_gcs.append(data)
        self.to_autopilot.append(data)

    def _emit(self, msg: Any) -> None:
        self.to_gcs.append(self._pack(msg))

    def _pack(self, msg: Any) -> bytes:
        """Pack (signed, with a fresh timestamp, when signing is on) and advance the
        sequence; a resent report is packed anew, so it is never refused as a replay."""
        if self.signing_key is not None:
            # never behind the timestamps of the ground station (those it accepted) or of
            # the autopilot, whose clock (SITL's GPS time at --speedup) may run ahead: a
            # receiver takes a new stream at most a minute behind its own timestamp
            self.codec.signing.timestamp = max(self.codec.signing.timestamp,
                                               self._from_gcs.signing.timestamp,
                                               self._autopilot_timestamp)
        data = msg.pack(self.codec)
        self.codec.seq = (self.codec.seq + 1) % 256
        return data
