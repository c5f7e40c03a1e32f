"""The planner's plan as a geofence: the search area and the threats it has learned.

Every vehicle gets the same FENCE mission (MAVLink mission protocol, mission_type FENCE):
the search area as one inclusion polygon (its four corners, MAV_CMD_NAV_FENCE_POLYGON_
VERTEX_INCLUSION) and every threat learned so far as an exclusion circle
(MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, the reported centre and radius). Any ground station
draws them; ArduCopter's fence (FENCE_ENABLE, FENCE_ACTION) and its path planner
(OA_TYPE = 2, Dijkstra, which routes around exclusion zones) can use them. The planner
only uploads: enabling the fence is the operator's choice (it has an altitude and a home
circle too, FENCE_TYPE, which a mission may not fit).

`FenceUpload` is one vehicle's uploader, sans-IO: `want(items, now)` asks for a list to
be on the vehicle (a newer list replaces one not yet sent; one being sent is finished
first, then the newer one goes), `handle(msg, now)` takes the vehicle's MISSION_REQUEST_INT
/ MISSION_REQUEST / MISSION_ACK of mission_type FENCE, `tick(now)` re-sends MISSION_COUNT
after `timeout` seconds of silence (up to `retries` times), and `outbox` holds what to send.

What a MISSION_ACK means depends on when it comes, as ArduPilot's `MissionItemProtocol`
sends them (vehicle-sim does the same). Every request is answered, a re-sent one too (the
item may have been lost), so a planner that answers late sends an item twice; the vehicle
answers the second copy MAV_MISSION_INVALID_SEQUENCE and goes on asking for the next item:
that ack ends nothing. MAV_MISSION_OPERATION_CANCELLED (the vehicle had no item for 8 s of
its own time: a starved planner, or a lost burst) and MAV_MISSION_ERROR before the last
item went out (an item that arrived after the vehicle stopped receiving) mean the vehicle
dropped the upload: it starts again, up to `retries` times; one of these before the vehicle
has asked for an item of the current attempt answers an item of an earlier one, and an
ACCEPTED before the last item went out is an earlier upload's: both are ignored. Every
other ack is the vehicle's verdict (NO_SPACE or DENIED to the MISSION_COUNT, an item it
cannot take, ERROR to the whole list). Results are logged by their enum names
(`MAV_MISSION_NO_SPACE`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from swarm_common.dialect import enum_name, mavlink
from swarm_common.grid import GridFrame

__all__ = ["FenceItem", "FenceUpload", "mission_result_name", "plan_fence"]

ML = mavlink()
FENCE = ML.MAV_MISSION_TYPE_FENCE
# the vehicle dropped the upload (it stays ready for a new MISSION_COUNT): start again
_DROPPED = {ML.MAV_MISSION_OPERATION_CANCELLED, ML.MAV_MISSION_ERROR}


def mission_result_name(result: int) -> str:
    """`MAV_MISSION_INVALID_SEQUENCE` for 13; a number outside the enum as `MAV_MISSION_RESULT
    99`."""
    return enum_name("MAV_MISSION_RESULT", result)


@dataclass(frozen=True)
class FenceItem:
    """One fence item: command, param1 (vertex count or radius), lat/lon in degE7."""

    command: int
    param1: float
    lat: int
    lon: int


def plan_fence(grid: GridFrame, threats: dict[int, tuple[int, int, float]]
               ) -> tuple[FenceItem, ...]:
    """The search area's corners as an inclusion polygon, then the threats (ident ->
    (lat_e7, lon_e7, radius)) as exclusion circles, by ident."""
    w = grid.cols * grid.cell_size
    h = grid.rows * grid.cell_size
    items = []
    for x, y in ((0.0, 0.0), (0.0, h), (w, h), (w, 0.0)):
        ll = grid.latlon_of_xy(x, y)
        items.append(FenceItem(ML.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 4.0,
                               int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7))))
    for ident in sorted(threats):
        lat, lon, radius = threats[ident]
        items.append(FenceItem(ML.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, float(radius), lat, lon))
    return tuple(items)


@dataclass
class FenceUpload:
    sysid: int
    compid: int
    timeout: float
    retries: int
    log: Callable[[str], None]
    outbox: list = field(default_factory=list)
    on_done: Callable[[int, tuple[FenceItem, ...]], None] | None = None
    stored: tuple[FenceItem, ...] | None = None     # what the vehicle acknowledged last
    failed: tuple[FenceItem, ...] | None = None     # refused or unanswered: not asked again
    _sending: tuple[FenceItem, ...] | None = None
    _next: tuple[FenceItem, ...] | None = None
    _last: float = 0.0
    _tries: int = 0
    _asked: bool = False  # the vehicle asked for an item of the current attempt
    _sent_last: bool = False  # ... and the last item went out in it
    _cancelled: int = 0  # attempts the vehicle dropped (cancelled) in this upload
    _answered: tuple[int, float] | None = None  # the last request answered, and when

    @property
    def busy(self) -> bool:
        return self._sending is not None

    def want(self, items: tuple[FenceItem, ...], now: float) -> None:
        if items == self.failed or items == (
                self._next if self._next is not None else
                self._sending if self._sending is not None else self.stored):
            return
        if self._sending is not None:
            self._next = items
            return
        self._start(items, now)

    def _start(self, items: tuple[FenceItem, ...], now: float) -> None:
        self._sending, self._next, self._tries, self._cancelled = items, None, 0, 0
        self._count(now)

    def _count(self, now: float) -> None:
        self._last = now
        self._asked = self._sent_last = False
        self._answered = None
        self.outbox.append(ML.MAVLink_mission_count_message(self.sysid, self.compid,
                                                            len(self._sending), FENCE))

    def handle(self, msg, now: float) -> None:
        if self._sending is None or getattr(msg, "mission_type", 0) != FENCE:
            return
        mtype = msg.get_type()
        if mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = msg.seq
            if not 0 <= seq < len(self._sending) or self._answered == (seq, now):
                return  # (the same request read again in one batch: it asked again while
                # we were late; one answer will do)
            self._answered = (seq, now)
            self._last = now
            self._asked = True
            self._sent_last = self._sent_last or seq == len(self._sending) - 1
            it = self._sending[seq]
            # MISSION_ITEM_INT whichever request came (MISSION_REQUEST is deprecated and
            # ArduPilot sends it; answered with the float MISSION_ITEM, the coordinates
            # would lose their last digits in float32)
            self.outbox.append(ML.MAVLink_mission_item_int_message(
                self.sysid, self.compid, seq, ML.MAV_FRAME_GLOBAL, it.command, 0, 1,
                it.param1, 0, 0, 0, it.lat, it.lon, 0, FENCE))
        elif mtype == "MISSION_ACK":
            self._ack(msg.type, now)

    def _ack(self, result: int, now: float) -> None:
        if result == ML.MAV_MISSION_INVALID_SEQUENCE:
            return  # a duplicate item: the vehicle goes on and asks for the one it wants
        if result == ML.MAV_MISSION_ACCEPTED:
            if self._sent_last:
                self._finish(now, stored=True)
            return  # an earlier upload's
        if result in _DROPPED and not (result == ML.MAV_MISSION_ERROR and self._sent_last):
            if not self._asked:
                return  # the answer to an item of an earlier attempt
            self._cancelled += 1
            name = mission_result_name(result)
            if self._cancelled > self.retries:
                self.log(f"UAV {self.sysid}: fence upload cancelled by the vehicle ({name}) "
                         f"{self._cancelled} times; given up")
                self._finish(now, stored=False)
                return
            self.log(f"UAV {self.sysid}: fence upload cancelled by the vehicle ({name}); "
                     "sending it again")
            self._count(now)
            return
        self.log(f"UAV {self.sysid}: fence upload refused ({mission_result_name(result)})")
        self._finish(now, stored=False)

    def _finish(self, now: float, stored: bool) -> None:
        sent, self._sending = self._sending, None
        if stored:
            self.stored = sent
            if self.on_done is not None:
                self.on_done(self.sysid, sent)
        else:
            self.failed = sent
        if self._next is not None:
            self._start(self._next, now)

    def tick(self, now: float) -> None:
        if self._sending is None or now - self._last < self.timeout:
            return
        if self._tries >= self.retries:
            self.log(f"UAV {self.sysid}: fence upload unanswered, given up")
            self._finish(now, stored=False)
            return
        self._tries += 1
        self._count(now)
