"""What both sides do with a pymavlink connection (`mavutil.mavlink_connection`)."""

from __future__ import annotations

__all__ = ["read_pending"]


def read_pending(conn, limit: int = 256) -> list[bytes]:
    """Up to `limit` chunks the connection has ready, without blocking: what `conn.recv()`
    returns (bytes, or latin-1 text on some pymavlink links) until it has nothing, or
    fails (a closed or refused link reads as nothing)."""
    out: list[bytes] = []
    for _ in range(limit):
        try:
            data = conn.recv()
        except OSError:
            break
        if not data:
            break
        out.append(bytes(data) if not isinstance(data, str) else data.encode("latin-1"))
    return out
