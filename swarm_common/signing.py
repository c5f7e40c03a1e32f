"""MAVLink 2 message signing, as both halves use it: the key, the codec set-up, the rules.

pymavlink's generated codec signs what it packs (`MAVLink.signing`: SHA-256 over key,
header, payload and CRC, 48-bit signature) and checks what it parses, but its check records
a packet's timestamp for its (link id, system, component) stream *before* it compares the
signature: one forged packet with the largest timestamp, for each of the 256 link ids, makes
every real packet of that system look replayed from then on. So `enable` gives the codec
`check_signature` below instead, in the order of MAVLink's C library that ArduPilot runs
(`mavlink_signature_check` in `mavlink_helpers.h`): the signature first, and only a packet
signed with the key moves any stream state. Then the timestamp: it must grow
per stream (a replay is refused), and a new stream is taken only if it is at most a minute
behind the link's timestamp. This module wires it up the way the MAVLink signing guide and
ArduPilot do:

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

import functools
import hashlib
import hmac
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from swarm_common import SwarmError
from swarm_common.dialect import mavlink

__all__ = ["ACCEPT_UNSIGNED", "NEW_STREAM_WINDOW", "SigningError", "check_signature", "disable",
           "enable", "load_key", "timestamp_of", "touch"]

_ML = mavlink()
EPOCH_2015 = 1420070400  # 2015-01-01T00:00:00Z in Unix seconds
ACCEPT_UNSIGNED = frozenset({_ML.MAVLINK_MSG_ID_RADIO_STATUS, _ML.MAVLINK_MSG_ID_RADIO})
NEW_STREAM_WINDOW = 60 * 100_000  # a new stream may be this far behind (a minute, 10 us units)
_SIGNATURE_BLOCK = 13  # link id (1), timestamp (6), signature (6)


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


def check_signature(state: Any, msgbuf: bytes | bytearray, src_system: int,
                    src_component: int) -> bool:
    """Whether a signed packet (`msgbuf`, signature block last) is good for `state` (a codec's
    `MAVLinkSigning`): signed with its key, and not a replay. Nothing in `state` changes
    unless the signature is good; then the stream's timestamp and the link's move up to the
    packet's. Constant-time comparison of the signature."""
    key = state.secret_key
    if key is None or len(msgbuf) < _SIGNATURE_BLOCK + 12:  # a v2 header and CRC at least
        return False
    expected = hashlib.sha256(bytes(key) + bytes(msgbuf[:-6])).digest()[:6]
    if not hmac.compare_digest(expected, bytes(msgbuf[-6:])):
        return False  # forged or corrupt: no stream state is touched
    link_id = msgbuf[-_SIGNATURE_BLOCK]
    timestamp = int.from_bytes(msgbuf[-12:-6], "little")
    stream = (link_id, src_system, src_component)
    last = state.stream_timestamps.get(stream)
    if last is not None:
        if timestamp <= last:
            return False  # replayed (or reordered): the stream's timestamp must grow
    elif timestamp + NEW_STREAM_WINDOW < state.timestamp:
        return False  # a new stream more than a minute behind the link: an old recording
    state.stream_timestamps[stream] = timestamp
    state.timestamp = max(state.timestamp, timestamp)
    return True


def enable(codec: Any, key: bytes, *, link_id: int, now: float,
           accept: Iterable[int] | Callable[[Any, int], bool] = ACCEPT_UNSIGNED) -> None:
    """Sign what `codec` packs and refuse unsigned or badly signed packets it parses, except
    the message ids in `accept` (or those a callback(codec, msgid) accepts). The codec checks
    signatures with `check_signature` (the signature before any stream state)."""
    if len(key) != 32:
        raise SigningError("a signing key is 32 bytes")
    s = codec.signing
    s.secret_key = bytes(key)
    s.link_id = link_id % 256
    s.sign_outgoing = True
    s.timestamp = max(s.timestamp, timestamp_of(now))
    codec.check_signature = functools.partial(check_signature, s)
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
