"""The runtime's links: each link's codec and counters, the bytes in and out, and where each
mission vehicle is heard.

`Links` decodes what arrives on a link (garbage and malformed packets are counted and
logged, never raised) and hands each packet on; it packs everything the ground station sends
with one sequence number across every link, queues it with its destination for
`outgoing_addressed`, and tells `on_traffic` (the tlog) of both directions. A mission UAV is
bound to the link its heartbeats come in on, and on a listening UDP link to the address they
come from (`bind`): everything for that UAV goes there only (`send_to`).

Sans-IO: the clock is passed in, nothing here touches a socket.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from swarm_common import signing
from swarm_common.ardupilot import GCS_COMPID, GCS_SYSID
from swarm_common.dialect import mavlink, new_codec, reset_parser

__all__ = ["Link", "Links"]

ML = mavlink()


@dataclass
class Link:
    """One link's codec, and what the live view and the end of a run count on it."""

    ident: int
    name: str
    codec: object
    datagram: bool = True
    last_heartbeat: float | None = None
    announced: bool = False
    garbage: int = 0
    # counters for the live view: packets in and out, packets missing by MAVLink sequence
    rx: int = 0
    tx: int = 0
    lost: int = 0
    last_seq: dict[tuple[int, int], int] = field(default_factory=dict)
    refused: int = 0  # packets dropped for signing: unsigned, badly signed or replayed


def _count(link: Link, msg) -> None:
    """One packet in; a gap in its sender's sequence counts the packets missing (as MAVProxy)."""
    link.rx += 1
    key = (msg.get_srcSystem(), msg.get_srcComponent())
    seq = msg.get_seq()
    last = link.last_seq.get(key)
    if last is not None:
        gap = (seq - last - 1) % 256
        if gap < 128:  # a larger "gap" is a duplicate or a reordering, not a loss
            link.lost += gap
    link.last_seq[key] = seq


class Links:
    """Every link of the ground station, the packets queued to send, and the vehicles'
    bindings to links and addresses."""

    def __init__(self, *, clock: Callable[[], float], log: Callable[[str], None],
                 on_traffic: Callable[[float, bytes], None] | None = None,
                 signing_key: bytes | None = None, setup_signing: bool = False,
                 signing_clock: Callable[[], float] | None = None):
        """`clock`: the runtime's time now; `on_traffic`: every packet in and out (the
        tlog); `signing_key`: sign every packet, and with `setup_signing` let unsigned
        heartbeats through (to find a vehicle to give the key to); `signing_clock`: Unix
        time now for the signing timestamps (the wall clock: the runtime's clock runs
        `--speedup` times faster, and a vehicle signing with the wall clock would look more
        than a minute behind), else `clock`."""
        self._clock = clock
        self._signing_clock = signing_clock or clock
        self.log = log
        self.on_traffic = on_traffic
        self.signing_key = signing_key
        self.setup_signing = setup_signing
        self.links: dict[int, Link] = {}
        self._out: list[tuple[int, bytes, object]] = []
        self._seq = 0
        # where each vehicle is heard: (link id, source address or None)
        self.vehicle_where: dict[int, tuple[int, object]] = {}
        self.vehicle_link: dict[int, int] = {}

    def add_link(self, ident: int, name: str, datagram: bool = True) -> None:
        """A link; `datagram` for UDP-like links whose every read is whole packets."""
        self.links[ident] = Link(ident, name, new_codec(GCS_SYSID, GCS_COMPID), datagram)
        if self.signing_key is not None:
            heartbeat = ML.MAVLINK_MSG_ID_HEARTBEAT

            def accept(mav, msgid, provisioning=self.setup_signing):
                return msgid in signing.ACCEPT_UNSIGNED or (provisioning and msgid == heartbeat)

            signing.enable(self.links[ident].codec, self.signing_key, link_id=ident,
                           now=self.signing_time(), accept=accept)

    def signing_time(self) -> float:
        """Unix time for the signing timestamps (see `signing_clock`)."""
        return self._signing_clock()

    # ------------------------------------------------------------------ sending
    def send(self, link_id: int, msg, dest: object = None) -> None:
        """Pack `msg` for `link_id` (to `dest` on a listening link) and queue it."""
        link = self.links[link_id]
        now = self._clock()
        signing.touch(link.codec, self.signing_time())
        # one sequence for the ground station whatever the link ("components increment
        # the value for each message sent"), so the tlog, which holds every link, shows
        # no loss in mavloss
        link.codec.seq = self._seq
        data = msg.pack(link.codec)
        self._seq = (self._seq + 1) % 256
        link.tx += 1
        self._out.append((link_id, data, dest))
        if self.on_traffic is not None and msg.get_type() != "SETUP_SIGNING":
            self.on_traffic(now, data)  # the key never goes to the log

    def send_to(self, sysid: int, msg) -> None:
        """`msg` to where `sysid` is heard; dropped while it is heard nowhere."""
        where = self.vehicle_where.get(sysid)
        if where is not None:
            self.send(where[0], msg, where[1])

    def outgoing_addressed(self) -> list[tuple[int, bytes, object]]:
        """(link id, bytes, destination): the destination is the address the vehicle's
        traffic comes from on a listening UDP link, None where the link has one peer."""
        out, self._out = self._out, []
        return out

    def heartbeats(self, now: float) -> None:
        """The ground station's heartbeat on every link, once a second."""
        for link in self.links.values():
            if link.last_heartbeat is None or now - link.last_heartbeat >= 1.0:
                link.last_heartbeat = now
                # one to each address our vehicles are heard from (None: the link's peer)
                dests = sorted({w[1] for w in self.vehicle_where.values()
                                if w[0] == link.ident}, key=repr) or [None]
                for dest in dests:
                    self.send(link.ident, ML.MAVLink_heartbeat_message(
                        ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, ML.MAV_STATE_ACTIVE,
                        3), dest)

    def announce(self, link_id: int, message: Callable[[], object], dest: object) -> None:
        """`message()` (the mission's SEARCH_MISSION) once per link, at the first vehicle
        heard on it."""
        link = self.links[link_id]
        if not link.announced:
            link.announced = True
            self.send(link_id, message(), dest)

    # ------------------------------------------------------------------ receiving
    def receive(self, link_id: int, data: bytes, now: float, source: object,
                handle: Callable[[int, object, object], None]) -> None:
        """Decode `data` from `link_id`; `handle(link_id, msg, source)` each whole packet.
        Never raises on what the network sends."""
        link = self.links[link_id]
        try:
            msgs = link.codec.parse_buffer(data) or []
        except Exception as exc:  # malformed input must never stop the ground station
            link.garbage += 1
            self._garbage(link, f"undecodable packet ({exc.__class__.__name__}: {exc})")
            msgs = []
        if link.datagram:
            if link.codec.buf_len() > 0:
                link.garbage += 1
                self._garbage(link, f"{link.codec.buf_len()} bytes of a torn packet")
            reset_parser(link.codec)
        for msg in msgs:
            if msg.get_type() == "BAD_DATA" and "signature" in str(getattr(msg, "reason", "")):
                link.refused += 1
                if link.refused <= 3 or link.refused % 100 == 0:
                    self.log(f"link {link.name}: dropped a packet unsigned, badly signed or "
                             f"replayed (#{link.refused})")
                continue
            if msg.get_type() == "BAD_DATA":
                link.garbage += 1
                self._garbage(link, f"{len(msg.get_msgbuf())} bytes of bad data "
                                    f"({getattr(msg, 'reason', '')})")
                continue
            _count(link, msg)
            if self.on_traffic is not None:
                self.on_traffic(now, bytes(msg.get_msgbuf()))
            try:
                handle(link_id, msg, source)
            except (ValueError, TypeError, KeyError, OverflowError) as exc:
                self.log(f"link {link.name}: malformed {msg.get_type()} from system "
                         f"{msg.get_srcSystem()}: {exc}")

    def _garbage(self, link: Link, what: str) -> None:
        if link.garbage <= 3 or link.garbage % 100 == 0:
            self.log(f"link {link.name}: ignoring {what} (#{link.garbage})")

    # ------------------------------------------------------------------ bindings
    def bind(self, sysid: int, link_id: int, source: object) -> None:
        """A heartbeat of mission UAV `sysid` on `link_id` from `source`: bind it there."""
        if self.vehicle_where.get(sysid) != (link_id, source):
            if sysid in self.vehicle_where:
                self.log(f"UAV {sysid}: now heard on link {self.links[link_id].name}"
                         + (f" from {source}" if source else ""))
            self.vehicle_link[sysid] = link_id
            self.vehicle_where[sysid] = (link_id, source)

    def heard_at(self) -> list[tuple[int, object]]:
        """Every (link id, address) a vehicle is heard on, once each, in a fixed order."""
        return sorted(set(self.vehicle_where.values()), key=repr)

    @property
    def refused_packets(self) -> int:
        """Packets dropped for signing (unsigned, badly signed, replayed), every link."""
        return sum(link.refused for link in self.links.values())
