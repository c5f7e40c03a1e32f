"""The UDP edge: MAVLink links for a `Fleet`, and the real-time (or sped-up) runner.

Link URLs are pymavlink's connection strings for UDP:

- `udpout:HOST:PORT`: send to HOST:PORT from an ephemeral local port and take whatever
  arrives on that socket as the ground station's replies (what SITL's `--serial0
  udpclient:` does). The ground station listens (`udpin:...` or MAVProxy's
  `--master=udp:...`);
- `udpin:HOST:PORT`: listen on HOST:PORT and send to the ground station's address: the
  first address heard from, kept while it keeps talking (another address takes over only
  after `PEER_SILENCE_S` of silence), so a stranger writing to the port gets nothing back;
  nothing is sent before a ground station has spoken.

`--port-base P` (the default layout) gives vehicle k (0-based, in system-id order) its own
`udpout:127.0.0.1:P+k`, like one SITL instance per vehicle. With one `--out URL` every
vehicle shares that link (a mesh radio: each vehicle hears every packet and answers only
what is addressed to it); with one URL per vehicle, vehicle k uses the k-th.

The runner steps the fleet at a fixed simulated rate at up to `speedup` x the wall clock:
slower when this process cannot keep up or its ground station falls silent, never in a
jump (`Runner`). It reads every socket without blocking through one selector. Bad
datagrams never raise: the core counts and drops what does not parse, and a bug in the
handling of one packet is reported on stderr instead of stopping the fleet.
"""

from __future__ import annotations

import selectors
import socket
import sys
import time
import traceback
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import ClassVar

from vehicle_sim import SimError
from vehicle_sim.autopilot import TICK, SimVehicle
from vehicle_sim.fleet import OWN_LINK, SHARED_LINK, Fleet

__all__ = ["Endpoint", "Link", "Runner", "TcpLink", "links_for", "parse_url", "sitl_tcp_urls"]

MAX_DATAGRAM = 65535
MAX_READS_PER_SOCKET = 64
PEER_SILENCE_S = 5.0  # a udpin link moves to another address only after this much silence
MAX_CATCH_UP_S = 0.5  # sim seconds the clock may move on in one turn of the loop (10 ticks)
GCS_LEAD_S = 4.0  # sim seconds the clock may run past a silent GCS's last heartbeat (Runner)
HELD_POLL_S = 0.01  # wall seconds between polls while the clock waits for the GCS
REPORT_WALL_S = 10.0  # wall seconds between reports of a clock running slow


@dataclass(frozen=True)
class Endpoint:
    """A parsed link URL."""

    kind: str  # "udpout" or "udpin"
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_url(url: str) -> Endpoint:
    """`udpout:HOST:PORT`, `udpin:HOST:PORT` (`udp:` is taken as `udpin:`, as pymavlink) or
    `tcpin:HOST:PORT` (listen for TCP clients, as SITL's SERIAL0 does)."""
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in ("udpout", "udpin", "udp", "tcpin"):
        raise SimError(f"{url!r}: expected udpout:HOST:PORT, udpin:HOST:PORT or "
                       "tcpin:HOST:PORT")
    kind, host, port_s = parts
    try:
        port = int(port_s)
    except ValueError:
        raise SimError(f"{url!r}: port {port_s!r} is not a number") from None
    if not 0 <= port <= 65535 or (kind == "udpout" and port == 0):
        raise SimError(f"{url!r}: port {port} is out of range")
    if not host:
        raise SimError(f"{url!r}: host is missing")
    return Endpoint("udpin" if kind == "udp" else kind, host, port)


@dataclass
class _SocketLink:
    """What the UDP and the TCP link share: an IPv4 socket of `_kind`, set up by `_open` (and
    closed again if that fails), and the vehicles behind it."""

    _kind: ClassVar[int]

    endpoint: Endpoint
    vehicles: list[SimVehicle]
    shared: bool
    sock: socket.socket = field(init=False)

    def __post_init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, self._kind)
        try:
            self._open()
        except OSError:
            self.sock.close()
            raise

    def _open(self) -> None:
        """Bind the new socket (and the like)."""
        raise NotImplementedError

    @property
    def local_address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def _deliver(self, data: bytes, now: float, link: Hashable) -> None:
        """Hand `data` to every vehicle, as heard on `link` (each link has its own parser)."""
        for v in self.vehicles:
            try:
                v.receive(data, now, link)
            except Exception:  # a bug, not bad input: report it and keep flying
                traceback.print_exc(file=sys.stderr)


@dataclass
class Link(_SocketLink):
    """One UDP socket and the vehicles behind it."""

    _kind = socket.SOCK_DGRAM

    peer: tuple[str, int] | None = field(init=False, default=None)
    peer_heard: float = field(init=False, default=0.0)  # monotonic time the peer last spoke

    def _open(self) -> None:
        ep = self.endpoint
        self.sock.setblocking(False)
        if ep.kind == "udpin":
            self.sock.bind((ep.host, ep.port))
        else:
            self.peer = (socket.gethostbyname(ep.host), ep.port)
            local = "127.0.0.1" if self.peer[0].startswith("127.") else ""
            self.sock.bind((local, 0))

    def deliver(self, data: bytes, now: float) -> None:
        self._deliver(data, now, SHARED_LINK if self.shared else OWN_LINK)

    def read(self, now: float) -> int:
        """Deliver the datagrams waiting on the socket; how many there were."""
        count = 0
        for _ in range(MAX_READS_PER_SOCKET):
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                continue  # e.g. ICMP port unreachable reported on some systems
            count += 1
            if self.endpoint.kind == "udpin":
                heard = time.monotonic()
                if self.peer is None or addr == self.peer or \
                        heard - self.peer_heard > PEER_SILENCE_S:
                    self.peer, self.peer_heard = addr, heard
            self.deliver(data, now)
        return count

    def flush(self) -> int:
        """Send what the vehicles produced; packets with nowhere to go are dropped."""
        sent = 0
        for v in self.vehicles:
            packets = v.outgoing()
            if self.peer is None:
                continue
            for p in packets:
                try:
                    self.sock.sendto(p, self.peer)
                    sent += 1
                except OSError:
                    pass  # full buffer or unreachable: UDP drops, like a radio
        return sent

    def close(self) -> None:
        self.sock.close()


MAX_CLIENT_BACKLOG = 1 << 20  # bytes queued for a TCP client that does not read: then dropped


@dataclass
class TcpLink(_SocketLink):
    """A listening TCP socket, as SITL's SERIAL0 (`tcpin:`): every client that connects gets
    everything the vehicles send, and what each client sends goes to the vehicles (each
    client with its own parser, a byte stream). A client that goes away, or stops reading
    for 1 MiB, is dropped; others may connect at any time."""

    _kind = socket.SOCK_STREAM

    clients: dict[int, tuple[socket.socket, bytearray]] = field(init=False, default_factory=dict)

    def _open(self) -> None:
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((self.endpoint.host, self.endpoint.port))
        self.sock.listen(4)
        self.sock.setblocking(False)

    def read(self, now: float) -> int:
        """Accept new clients and deliver what every client sent; how many reads had data."""
        while True:
            try:
                conn, _ = self.sock.accept()
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.clients[conn.fileno()] = (conn, bytearray())
        count = 0
        for fd, (conn, _) in list(self.clients.items()):
            for _ in range(MAX_READS_PER_SOCKET):
                try:
                    data = conn.recv(MAX_DATAGRAM)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    data = b""
                if not data:
                    self._drop(fd)
                    break
                count += 1
                self._deliver(data, now, ("tcp", self.endpoint.port, fd))
        return count

    def _drop(self, fd: int) -> None:
        conn, _ = self.clients.pop(fd)
        conn.close()

    def flush(self) -> int:
        packets = [p for v in self.vehicles for p in v.outgoing()]
        for fd, (conn, buf) in list(self.clients.items()):
            for p in packets:
                buf += p
            try:
                sent = conn.send(buf) if buf else 0
                del buf[:sent]
            except (BlockingIOError, InterruptedError):
                pass
            except OSError:
                self._drop(fd)
                continue
            if len(buf) > MAX_CLIENT_BACKLOG:
                self._drop(fd)
        return len(packets) if self.clients else 0

    def close(self) -> None:
        for fd in list(self.clients):
            self._drop(fd)
        self.sock.close()


def sitl_tcp_urls(count: int, host: str = "127.0.0.1") -> list[str]:
    """SITL's layout: vehicle k listens on tcpin:HOST:5760+10k (its SERIAL0)."""
    return [f"tcpin:{host}:{5760 + 10 * k}" for k in range(count)]


def links_for(fleet: Fleet, outs: list[str] | None, port_base: int) -> list[Link]:
    """The fleet's links: one per vehicle from `port_base`, or as `outs` says."""
    vehicles = list(fleet.vehicles.values())
    if outs:
        endpoints = [parse_url(u) for u in outs]
        if len(endpoints) == 1:
            pairs = [(endpoints[0], vehicles, True)]
        elif len(endpoints) == len(vehicles):
            pairs = [(ep, [v], False) for ep, v in zip(endpoints, vehicles, strict=True)]
        else:
            raise SimError(f"--out given {len(endpoints)} times for {len(vehicles)} vehicles: "
                           "give it once (a shared link) or once per vehicle")
    else:
        if not 1 <= port_base <= 65535 - len(vehicles) + 1:
            raise SimError(f"--port-base {port_base}: ports {port_base}.."
                           f"{port_base + len(vehicles) - 1} are out of range")
        pairs = [(Endpoint("udpout", "127.0.0.1", port_base + k), [v], False)
                 for k, v in enumerate(vehicles)]
    links: list[Link] = []
    try:
        for ep, vs, shared in pairs:
            links.append((TcpLink if ep.kind == "tcpin" else Link)(ep, vs, shared))
    except OSError:
        for link in links:
            link.close()
        raise
    return links


class Runner:
    """Runs a fleet on its links at up to `speedup` x the wall clock, never faster.

    How it works. The fleet has one clock, `sim`: each turn of the loop moves it on by the
    wall time passed since the last turn times `speedup`, but

    - by at most `MAX_CATCH_UP_S` of sim time per turn: after a stall (this process not
      scheduled, or stepping ten vehicles taking longer than the wall time they cover) the
      lost time stays lost and the clock runs slower (a real-time factor below `speedup`,
      as Gazebo reports it), instead of jumping ahead in a burst of ticks with no packet
      read in between, the burst making the next one longer;
    - and at most `GCS_LEAD_S` past the last heartbeat of a ground station that a vehicle's
      GCS failsafe watches, while that ground station has been silent for less than a
      failsafe's worth of wall time (FS_GCS_TIMEOUT / speedup): a starved planner slows the
      vehicles instead of looking dead to them (their GCS failsafe, DISARM_DELAY and the
      mission protocol's time-outs all count sim time). A ground station silent longer than
      that is gone: the clock runs on and the failsafe fires, in sim time, as it would.

    So sim time is always what the vehicles were stepped through, tick by tick, with packets
    read between; `sim_done() - start_sim` against the wall time is the achieved factor.
    """

    def __init__(self, fleet: Fleet, links: list[Link], *, speedup: float = 1.0,
                 step: float = TICK, clock: Callable[[], float] = time.monotonic):
        if not speedup > 0:
            raise SimError(f"speedup must be > 0, got {speedup!r}")
        self.fleet = fleet
        self.links = links
        self.speedup = speedup
        self.step_s = step
        self.clock = clock
        self.selector = selectors.DefaultSelector()
        for link in links:
            self.selector.register(link.sock, selectors.EVENT_READ, link)
        self.start_sim = min((v.boot_time for v in fleet.vehicles.values()), default=0.0)
        self.sim = self.start_sim  # the fleet's clock
        self._wall_last: float | None = None
        self._next_step = self.start_sim
        self._gcs_heard: dict[int, tuple[float, float]] = {}  # sysid -> (sim, wall) heard
        self._held = False
        self.datagrams_in = 0
        self.packets_out = 0
        # sim seconds the clock did not run: the machine too slow, or waiting for the GCS
        self.slow_s = 0.0
        self.held_s = 0.0

    def sim_now(self) -> float:
        """The fleet's clock (sim seconds)."""
        return self.sim

    def _gcs_hold(self, wall: float) -> float | None:
        """The sim time the clock may not pass yet for a silent ground station, if any."""
        hold = None
        for sysid, v in self.fleet.vehicles.items():
            watched = v.gcs_watched
            if watched is None:
                continue
            seen, timeout = watched
            heard = self._gcs_heard.get(sysid)
            if heard is None or heard[0] != seen:
                heard = self._gcs_heard[sysid] = (seen, wall)
            if wall - heard[1] >= timeout / self.speedup:
                continue  # silent for a failsafe's worth of wall time: gone, not busy
            limit = seen + min(GCS_LEAD_S, timeout / 2)
            hold = limit if hold is None else min(hold, limit)
        return hold

    def _advance(self) -> None:
        """Move the clock on by the wall time since the last turn (see the class)."""
        wall = self.clock()
        if self._wall_last is None:
            self._wall_last = wall
        due = (wall - self._wall_last) * self.speedup
        self._wall_last = wall
        step = min(due, MAX_CATCH_UP_S)
        self.slow_s += due - step
        target = self.sim + step
        hold = self._gcs_hold(wall)
        self._held = hold is not None and target >= hold
        if self._held:
            held = target - max(self.sim, hold)
            self.held_s += held
            target -= held
        self.sim = target

    def run_once(self, max_wait: float = 0.05) -> None:
        """Wait for datagrams until the next step is due (at most `max_wait` wall seconds),
        move the clock on, deliver them, step the fleet if due, send what it produced."""
        wait = min(max_wait, max(0.0, (self._next_step - self.sim) / self.speedup))
        if self._held:  # nothing to step until the ground station speaks: do not spin
            wait = min(max_wait, HELD_POLL_S)
        events = self.selector.select(wait)
        self._advance()
        now = self.sim
        for key, _ in events:
            if not isinstance(key.data, TcpLink):
                self.datagrams_in += key.data.read(now)
        for link in self.links:  # TCP clients are polled (the selector watches the listener)
            if isinstance(link, TcpLink):
                self.datagrams_in += link.read(now)
        if now >= self._next_step:
            self.fleet.step(now)
            self._next_step += self.step_s
            if self._next_step <= now:
                self._next_step = now + self.step_s
        for link in self.links:
            self.packets_out += link.flush()

    def sim_done(self) -> float:
        """Sim time the fleet has actually been stepped to (its slowest live vehicle)."""
        times = [v.time for v in self.fleet.vehicles.values() if v.alive]
        return min(times) if times else self.start_sim

    def run(self, should_stop: Callable[[], bool],
            report: Callable[[str], None] | None = None) -> None:
        """Run until `should_stop()`; every `REPORT_WALL_S` in which the clock ran below
        nine tenths of `speedup`, `report` gets a line saying how fast and why."""
        last = None
        while not should_stop():
            self.run_once()
            if report is None:
                continue
            wall = self.clock()
            if last is None:
                last = (wall, self.sim, self.held_s, self.slow_s)
            elif wall - last[0] >= REPORT_WALL_S:
                line = self.pace_line(wall - last[0], self.sim - last[1], self.held_s - last[2],
                                      self.slow_s - last[3])
                if (self.sim - last[1]) < 0.9 * self.speedup * (wall - last[0]):
                    report(line + f" over the last {wall - last[0]:.0f} s")
                last = (wall, self.sim, self.held_s, self.slow_s)

    def pace_line(self, wall_s: float, sim_s: float, held_s: float, slow_s: float) -> str:
        """`sim_s` of sim time in `wall_s` of wall time, as the real-time factor against the
        one asked and why the rest was not run."""
        factor = sim_s / wall_s if wall_s > 0 else 0.0
        asked = self.speedup * wall_s
        why = []
        if held_s > 0.01 * asked:
            why.append(f"{100 * held_s / asked:.0f} % waiting for a silent ground station")
        if slow_s > 0.01 * asked:
            why.append(f"{100 * slow_s / asked:.0f} % lost to a busy machine")
        return (f"{factor:.1f}x of the {self.speedup:g}x asked"
                + (f" ({', '.join(why)})" if why else ""))

    def close(self) -> None:
        self.selector.close()
        for link in self.links:
            link.close()
