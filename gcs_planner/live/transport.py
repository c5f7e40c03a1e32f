"""Links at the edge: pymavlink connection strings, and an in-memory loopback pair.

A link moves raw bytes; parsing is the runtime's (one codec per link). `open_link` takes
pymavlink's connection strings (`udpin:0.0.0.0:14550`, `udpout:127.0.0.1:14551`,
`tcp:127.0.0.1:5760`, `tcpin:...`, a serial device such as `/dev/ttyUSB0` or
`/dev/ttyUSB0,57600`) and uses pymavlink's own transports for the socket or port, only for
their bytes in and out.

Listening links trust no one. `udpin:` reports each datagram's source address
(`recv_from`) and sends only to the address it is given (`send(data, dest)`): the runtime
names the address its vehicle's traffic comes from, so a stranger who writes to the port
gets nothing back (pymavlink's own udpin answers every address that ever wrote to it). A
port already taken, by a second ground station say, is refused (pymavlink binds with
SO_REUSEADDR, which would let two planners share one port silently). Listening on
anything but loopback needs the host spelt out (`udpin:0.0.0.0:14550`, never `udpin::P`).
"""

from __future__ import annotations

import collections
import errno
import socket

import numpy as np

from swarm_common import SwarmError
from swarm_common.links import read_pending

__all__ = ["LinkError", "LoopbackEnd", "MavutilLink", "loopback_pair", "open_link"]


class LinkError(SwarmError):
    """A link could not be opened (bad connection string, port in use, no such device)."""


class MavutilLink:
    """A pymavlink transport (UDP, TCP or serial), used for its bytes only."""

    def __init__(self, url: str):
        from pymavlink import mavutil

        device, baud = url, 57600
        if "," in url and not url.startswith(("udp", "tcp")):
            device, _, rate = url.partition(",")
            try:
                baud = int(rate)
            except ValueError:
                raise LinkError(f"{url}: bad baud rate {rate!r}") from None
        kind, _, rest = url.partition(":")
        self.listening = kind in ("udpin", "udp", "tcpin")
        if kind in ("udpin", "udp"):  # TCP refuses a second listener by itself
            _check_free(url, rest)
        try:
            self.conn = mavutil.mavlink_connection(device, baud=baud, source_system=255,
                                                   source_component=190, autoreconnect=True)
        except Exception as exc:  # pymavlink raises a mix of OSError, ValueError, serial errors
            raise LinkError(f"cannot open link {url!r}: {exc}") from None
        self.name = url
        self.datagram = device.startswith("udp")

    @property
    def local_port(self) -> int | None:
        port = getattr(self.conn, "port", None)
        try:
            return port.getsockname()[1]
        except (AttributeError, OSError):
            return None

    def fileno(self) -> int | None:
        fd = getattr(self.conn, "fd", None)
        return fd if isinstance(fd, int) and fd >= 0 else None

    def recv_from(self, limit: int = 256) -> list[tuple[bytes, object]]:
        """Datagrams with their source address (UDP listening links), else (bytes, None)."""
        if not (self.datagram and self.listening):
            return [(data, None) for data in self.recv(limit)]
        out = []
        for _ in range(limit):
            try:
                data, addr = self.conn.port.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                continue  # e.g. ICMP port unreachable reported on some systems
            out.append((data, addr))
        return out

    def recv(self, limit: int = 256) -> list[bytes]:
        return read_pending(self.conn, limit)

    def send(self, data: bytes, dest: object = None) -> None:
        """Send; on a UDP listening link only to `dest` (nowhere without one)."""
        try:
            if self.datagram and self.listening:
                if dest is not None:
                    self.conn.port.sendto(data, dest)
                return
            self.conn.write(data)
        except OSError:
            pass  # a link that cannot take the bytes now; heartbeats and retries cover it

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass


class LoopbackEnd:
    """One end of an in-memory link; `drop` loses that fraction of packets (seeded)."""

    def __init__(self, name: str, drop: float = 0.0, rng: np.random.Generator | None = None):
        self.name = name
        self.drop = drop
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.inbox: collections.deque[bytes] = collections.deque()
        self.peer: LoopbackEnd | None = None
        self.sent = self.dropped = 0
        self.datagram = True

    def send(self, data: bytes, dest: object = None) -> None:
        self.sent += 1
        if self.drop and self.rng.random() < self.drop:
            self.dropped += 1
            return
        self.peer.inbox.append(bytes(data))

    def recv(self, limit: int | None = None) -> list[bytes]:
        out = list(self.inbox)
        self.inbox.clear()
        return out

    def recv_from(self, limit: int | None = None) -> list[tuple[bytes, object]]:
        return [(data, None) for data in self.recv(limit)]

    def fileno(self) -> None:
        return None

    def close(self) -> None:
        self.inbox.clear()


def loopback_pair(name: str, drop: float = 0.0, seed: int = 0) -> tuple[LoopbackEnd, LoopbackEnd]:
    """(ground-station end, vehicle end), joined in memory."""
    rng = np.random.default_rng(seed)
    a, b = LoopbackEnd(f"{name}/gcs", drop, rng), LoopbackEnd(f"{name}/vehicle", drop, rng)
    a.peer, b.peer = b, a
    return a, b


def _check_free(url: str, rest: str) -> None:
    """LinkError unless HOST:PORT is spelt out and nobody else listens there."""
    host, _, port = rest.rpartition(":")
    if not host:
        raise LinkError(f"{url}: give the host to listen on (udpin:127.0.0.1:PORT for this "
                        "machine only, udpin:0.0.0.0:PORT for every interface)")
    try:
        number = int(port)
    except ValueError:
        raise LinkError(f"{url}: bad port {port!r}") from None
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind((host, number))  # no SO_REUSEADDR: fails if anyone holds the port
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise LinkError(f"{url}: port {number} is already in use (another ground station "
                            "or MAVProxy on it?)") from None
        raise LinkError(f"cannot listen on {url!r}: {exc.strerror or exc}") from None
    finally:
        probe.close()


def open_link(url: str) -> MavutilLink:
    return MavutilLink(url)
