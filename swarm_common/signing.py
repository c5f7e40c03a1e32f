"""MAVLink 2 message signing, as both halves use it: the key, the codec set-up, the rules.

pymavlink's generated codec does the signing itself (`MAVLink.signing`: SHA-256 over key,
header, payload and CRC, 48-bit signature; a per-stream timestamp that must grow, so a
replayed packet is refused; a new stream at most a minute behind is taken). This module
only wires it up the way the MAVLink signing guide and ArduPilot do:

- the key is 32 bytes from a file (never the command line, never a log): 64 hex digits, or
  any other text taken as a passphrase and hashed with SHA-256, as MAVProxy's
  `signing setup PASSPHRASE` does;
- the timestamp is in 10 microsecond units since 1 January 2015 GMT, from the clock passed
  in (ArduPilot takes it from GPS time), never going back;
- every link has its own link id; outgoing packets are signed;
- once a key is set, unsigned and badly signed packets are refused, except RADIO_STATUS and
  RADIO, which radios inject unsigned (ArduPilot's accept list, `GCS_Signing.cpp`).

Pure: no I/O except reading the key file, bounded.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from swarm_common import SwarmError
from swarm_common.dialect import mavlink

__all__ = ["ACCEPT_UNSIGNED", "SigningError", "disable", "enable", "load_key", "timestamp_of",
           "touch"]

_ML = mavlink()
EPOCH_2015 = 1420070400  # 2015-01-01T00:00:00Z in Unix seconds
ACCEPT_UNSIGNED = frozenset({_ML.MAVLINK_MSG_ID_RADIO_STATUS, _ML.MAVLINK_MSG_ID_RADIO})


class SigningError(SwarmError, ValueError):
    """A key file that cannot be used; the message names the file, never the key."""


def load_key(path: str | Path) -> bytes:
    """The 32-byte secret key in `path`: 64 hex digits, or a passphrase (SHA-256 of it)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(4097)
    except OSError as exc:
        raise SigningError(f"{path}: cannot read the signing key: {exc.strerror or exc}") \
            from None
    if len(data) > 4096:
        raise SigningError(f"{path}: a signing key file is at most 4096 bytes")
    text = data.strip()
    if not text:
        raise SigningError(f"{path}: the signing key file is empty")
    try:
        if len(text) == 64:
            return bytes.fromhex(text.decode("ascii"))
    except (UnicodeDecodeError, ValueError):
        pass
    return hashlib.sha256(text).digest()


def timestamp_of(unix_seconds: float) -> int:
    """MAVLink signing time: 10 microsecond units since 2015-01-01 GMT."""
    return max(0, int((unix_seconds - EPOCH_2015) * 100_000))


def enable(codec: Any, key: bytes, *, link_id: int, now: float,
           accept: Iterable[int] | Callable[[Any, int], bool] = ACCEPT_UNSIGNED) -> None:
    """Sign what `codec` packs and refuse unsigned or badly signed packets it parses, except
    the message ids in `accept` (or those a callback(codec, msgid) accepts)."""
    if len(key) != 32:
        raise SigningError("a signing key is 32 bytes")
    s = codec.signing
    s.secret_key = bytes(key)
    s.link_id = link_id % 256
    s.sign_outgoing = True
    s.timestamp = max(s.timestamp, timestamp_of(now))
    if callable(accept):
        s.allow_unsigned_callback = accept
    else:
        ids = frozenset(accept)
        s.allow_unsigned_callback = lambda mav, msgid: msgid in ids


def disable(codec: Any) -> None:
    """Back to no signing (SETUP_SIGNING with an all-zero key and timestamp)."""
    s = codec.signing
    s.secret_key = None
    s.sign_outgoing = False
    s.allow_unsigned_callback = None


def touch(codec: Any, now: float) -> None:
    """Move the signing timestamp up to the clock (it also grows by one per packet)."""
    s = codec.signing
    if s.secret_key is not None:
        s.timestamp = max(s.timestamp, timestamp_of(now))
