"""Links at the edge: pymavlink connection strings, and an in-memory loopback pair.

A link moves raw bytes; parsing is the runtime's (one codec per link). `open_link` takes
pymavlink's connection strings (`udpin:0.0.0.0:14550`, `udpout:127.0.0.1:14551`,
`tcp:127.0.0.1:5760`, `tcpin:...`, a serial device such as `/dev/ttyUSB0` or
`/dev/ttyUSB0,57600`) and uses pymavlink's own transports for the socket or port, only for
their bytes in and out.
"""

from __future__ import annotations

import collections

import numpy as np

from swarm_common import SwarmError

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

    def recv(self, limit: int = 256) -> list[bytes]:
        out = []
        for _ in range(limit):
            try:
                data = self.conn.recv()
            except OSError:
                break
            if not data:
                break
            out.append(bytes(data) if not isinstance(data, str) else data.encode("latin-1"))
        return out

    def send(self, data: bytes) -> None:
        try:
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

    def send(self, data: bytes) -> None:
        self.sent += 1
        if self.drop and self.rng.random() < self.drop:
            self.dropped += 1
            return
        self.peer.inbox.append(bytes(data))

    def recv(self, limit: int | None = None) -> list[bytes]:
        out = list(self.inbox)
        self.inbox.clear()
        return out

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


def open_link(url: str) -> MavutilLink:
    return MavutilLink(url)
