"""Whose packet it is, and whether the runtime takes it: the signing check (and giving a
vehicle the key), a second source for a bound system id, systems not in the mission, and
other ground stations heard or seen commanding our vehicles.

`Dispatch.admit` is the gate every decoded packet passes before the runtime routes it to a
vehicle's parts; what it turns away is reported (once where it would repeat), never raised.
Sans-IO: the clock is passed in.
"""

from __future__ import annotations

from collections.abc import Callable

from gcs_planner.live.links import Links
from gcs_planner.live.protocol.vehicle import State, VehicleLink
from swarm_common import signing
from swarm_common.ardupilot import GCS_SYSID
from swarm_common.dialect import enum_name, mavlink

__all__ = ["Dispatch"]

ML = mavlink()

# what another station sends to command a vehicle (seen on a shared link)
_COMMANDING = {"COMMAND_LONG", "COMMAND_INT", "SET_MODE", "SET_POSITION_TARGET_LOCAL_NED",
               "SET_POSITION_TARGET_GLOBAL_INT", "MISSION_ITEM_INT", "MISSION_COUNT"}


class Dispatch:
    """Who is heard on the links, and what of it is taken."""

    def __init__(self, *, vehicles: dict[int, VehicleLink], net: Links,
                 clock: Callable[[], float], log: Callable[[str], None],
                 heartbeat_timeout: float, signing_key: bytes | None = None,
                 setup_signing: bool = False):
        """`vehicles`: the mission's, by system id; `net`: the links (names, bindings,
        sending); `heartbeat_timeout`: how long a bound vehicle's silence lets another
        source take its place."""
        self.vehicles = vehicles
        self.net = net
        self._clock = clock
        self.log = log
        self.heartbeat_timeout = heartbeat_timeout
        self.signing_key = signing_key
        self.setup_signing = setup_signing
        self.signed: set[int] = set()  # vehicles heard signing with our key
        self._provisioned_at: dict[int, float] = {}
        self._provision_where: dict[int, tuple[int, object]] = {}  # first heard, per sysid
        self.second_sources: dict[int, int] = {}  # sysid -> packets from a second source
        self._told: set[tuple] = set()  # reports given once
        self._unknown: set[int] = set()
        # other ground stations heard (system id -> link name): who may have taken a vehicle
        self.other_gcs: dict[int, str] = {}

    def admit(self, link_id: int, msg, source: object = None) -> VehicleLink | None:
        """The mission vehicle `msg` (from `source` on `link_id`) is from, if it is taken;
        None for anything else (a stranger, another station, a second source, unsigned)."""
        src = msg.get_srcSystem()
        v = self.vehicles.get(src)
        mtype = msg.get_type()
        name = self.net.links[link_id].name
        if v is None and mtype in _COMMANDING and getattr(msg, "target_system", 0) in \
                self.vehicles:
            self._tell_once(("commands", src, msg.target_system),
                            f"link {name}: system {src} is commanding UAV {msg.target_system}"
                            f" ({mtype}): another ground station")
            # (with signing on, only a packet signed with our key gets this far)
            self.vehicles[msg.target_system].seen_command(
                mtype, f"system {src} component {msg.get_srcComponent()} on {name}")
        if v is not None and self.signing_key is not None and not self._signing_ok(
                link_id, msg, source):
            return None
        if v is not None:
            where, bound = (link_id, source), self.net.vehicle_where.get(src)
            if bound is not None and bound != where and msg.get_srcComponent() == v.compid \
                    and not (
                    mtype == "HEARTBEAT" and msg.type != ML.MAV_TYPE_GCS
                    and v.state is not State.CONNECTING and v.silent()):
                self.second_sources[src] = self.second_sources.get(src, 0) + 1
                self._tell_once(("second", src, where),
                                f"UAV {src}: a second source for system id {src} on link "
                                f"{name}{f' from {source}' if source else ''} (it is heard "
                                f"on {self.net.links[bound[0]].name}"
                                f"{f' from {bound[1]}' if bound[1] else ''}): two vehicles "
                                "with one system id, or a forger; ignored")
                return None
            if mtype == "COMMAND_ACK" and msg.target_system not in (0, GCS_SYSID):
                self._tell_once(("acked", src, msg.target_system),
                                f"UAV {src} acknowledged {enum_name('MAV_CMD', msg.command)} "
                                f"of system {msg.target_system}: another ground station "
                                "commands it")
        if mtype == "HEARTBEAT" and msg.type == ML.MAV_TYPE_GCS and src not in self.other_gcs:
            # our own heartbeats never come back to us: any GCS heard is another station
            self.other_gcs[src] = self.net.links[link_id].name
            if src == GCS_SYSID:
                self.log(f"link {self.net.links[link_id].name}: another ground station with "
                         f"our system id {GCS_SYSID} is on this link")
        if v is None:
            if src != GCS_SYSID and src not in self._unknown:
                self._unknown.add(src)
                kind = ("another ground station" if mtype == "HEARTBEAT"
                        and msg.type == ML.MAV_TYPE_GCS else "not in the mission")
                self.log(f"link {self.net.links[link_id].name}: system {src} is {kind}; "
                         "it is never commanded")
            return None
        return v

    def _signing_ok(self, link_id: int, msg, source: object) -> bool:
        """With a key: a vehicle's packet counts only when signed. An unsigned heartbeat (let
        through only while provisioning) finds the vehicle to give the key to."""
        src = msg.get_srcSystem()
        if msg.get_signed():
            if src not in self.signed:
                self.signed.add(src)
                self.log(f"UAV {src}: signing with our key")
            return True
        if msg.get_msgId() in signing.ACCEPT_UNSIGNED:
            return True
        link = self.net.links[link_id]
        if self.setup_signing and src not in self.signed:
            # the key goes only where this system id was first heard: a second claimant
            # (another address or link) never gets it. Provision over a link you trust.
            where = self._provision_where.setdefault(src, (link_id, source))
            if where != (link_id, source):
                link.refused += 1
                self._tell_once(("provision", src, link_id, source),
                                f"UAV {src}: unsigned packets from a second source on link "
                                f"{link.name}{f' from {source}' if source else ''} while it "
                                "is given the key; that source gets no key")
                return False
            now = self._clock()
            last = self._provisioned_at.get(src)
            if last is None or now - last >= 1.0:
                self._provisioned_at[src] = now
                self.log(f"UAV {src}: giving it the signing key (SETUP_SIGNING)")
                self.net.send(link_id, ML.MAVLink_setup_signing_message(
                    src, 0, list(self.signing_key),
                    signing.timestamp_of(self.net.signing_time())), source)
            return False
        link.refused += 1
        self._tell_once(("unsigned", src), f"UAV {src}: dropping its unsigned packets (signing "
                                           "is on)")
        return False

    def _tell_once(self, key: tuple, line: str) -> None:
        if key not in self._told:
            self._told.add(key)
            self.log(line)
