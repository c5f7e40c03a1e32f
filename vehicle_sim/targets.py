"""SET_POSITION_TARGET_* messages -> what GUIDED does with them, as ArduCopter decides.

`GCS_MAVLINK_Copter::handle_message_set_position_target_local_ned` (and `_global_int`):

- outside GUIDED the message is ignored; nothing is acknowledged, ever;
- LOCAL_NED is in the vehicle's own local frame (from its EKF origin); LOCAL_OFFSET_NED is
  an offset from where the vehicle is; BODY_NED and BODY_OFFSET_NED are offsets rotated by
  the vehicle's yaw. Any other frame, a force-set request, a velocity that is not a number
  or is above 1000 m/s, or a mask that leaves nothing usable makes GUIDED stop where it
  can (`ModeGuided::init(true)`);
- the type_mask position bits: position is used only if none of x, y, z is ignored; with
  a velocity too the position is flown (the feed-forward velocity is not modelled); a
  velocity alone is a velocity target (it times out after GUID_TIMEOUT); an acceleration
  alone is not modelled and stops the vehicle (deliberate difference, documented).

The result is an `Intent` for `Vehicle` to apply; this module only computes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from swarm_common.geo import LatLon, latlon_to_ne
from vehicle_sim.kinematics import Body

__all__ = ["Intent", "from_global_int", "from_local_ned"]

# MAV_FRAME
LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED = 1, 7, 8, 9
GLOBAL, GLOBAL_RELATIVE_ALT, GLOBAL_INT, GLOBAL_RELATIVE_ALT_INT = 0, 3, 5, 6
GLOBAL_TERRAIN_ALT, GLOBAL_TERRAIN_ALT_INT = 10, 11
_LOCAL_FRAMES = (LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED)
_BODY_FRAMES = (BODY_NED, BODY_OFFSET_NED)

# POSITION_TARGET_TYPEMASK groups
POS_IGNORE = 1 | 2 | 4
VEL_IGNORE = 8 | 16 | 32
ACC_IGNORE = 64 | 128 | 256
FORCE_SET = 512
YAW_IGNORE = 1024


@dataclass(frozen=True)
class Intent:
    """What to do: 'stop', 'position' (n, e, d) or 'velocity' (vn, ve, vd); optional yaw."""

    kind: str
    a: float = 0.0
    b: float = 0.0
    c: float = 0.0
    yaw: float | None = None


STOP = Intent("stop")


def _finite(*xs: float) -> bool:
    return all(math.isfinite(x) for x in xs)


def _rotate(body: Body, x: float, y: float) -> tuple[float, float]:
    c, s = math.cos(body.yaw), math.sin(body.yaw)
    return x * c - y * s, x * s + y * c


def _decide(mask: int, pos: tuple[float, float, float] | None,
            vel: tuple[float, float, float] | None, yaw: float | None) -> Intent:
    pos_ignore = bool(mask & POS_IGNORE)
    vel_ignore = bool(mask & VEL_IGNORE)
    acc_ignore = bool(mask & ACC_IGNORE)
    if not pos_ignore and (pos is None or not _finite(*pos)):
        return STOP
    if not pos_ignore:
        return Intent("position", *pos, yaw=yaw)   # with or without a velocity
    if not vel_ignore:
        return Intent("velocity", *vel, yaw=yaw) if vel is not None else STOP
    if not acc_ignore:
        return STOP  # acceleration-only targets are not modelled
    return STOP


def _velocity(msg: Any, mask: int, body: Body, rotate: bool
              ) -> tuple[float, float, float] | None | Intent:
    if mask & VEL_IGNORE:
        return None
    vx, vy, vz = float(msg.vx), float(msg.vy), float(msg.vz)
    if not _finite(vx, vy, vz) or max(abs(vx), abs(vy), abs(vz)) > 1000.0:
        return STOP
    if rotate:
        vx, vy = _rotate(body, vx, vy)
    return vx, vy, vz


def from_local_ned(msg: Any, body: Body, position_ok: bool) -> Intent:
    """SET_POSITION_TARGET_LOCAL_NED in GUIDED -> Intent."""
    frame = msg.coordinate_frame
    mask = int(msg.type_mask)
    if frame not in _LOCAL_FRAMES:
        return STOP
    if mask & FORCE_SET and not mask & ACC_IGNORE:
        return STOP
    body_frame = frame in _BODY_FRAMES
    pos = None
    if not mask & POS_IGNORE:
        x, y, z = float(msg.x), float(msg.y), float(msg.z)
        if body_frame:
            x, y = _rotate(body, x, y)
        if frame != LOCAL_NED:
            if not position_ok:
                return STOP
            x, y, z = x + body.n, y + body.e, z + body.d
        pos = (x, y, z)
    vel = _velocity(msg, mask, body, body_frame)
    if isinstance(vel, Intent):
        return vel
    yaw = None
    if not mask & YAW_IGNORE and math.isfinite(msg.yaw):
        yaw = float(msg.yaw) + (body.yaw if body_frame else 0.0)
    return _decide(mask, pos, vel, yaw)


def from_global_int(msg: Any, body: Body, origin: LatLon, ground_alt: float) -> Intent:
    """SET_POSITION_TARGET_GLOBAL_INT in GUIDED -> Intent (flat ground at `ground_alt`)."""
    mask = int(msg.type_mask)
    if mask & FORCE_SET and not mask & ACC_IGNORE:
        return STOP
    pos = None
    if not mask & POS_IGNORE:
        lat, lon = int(msg.lat_int), int(msg.lon_int)
        if abs(lat) > 900000000 or abs(lon) > 1800000000:
            return STOP
        frame = msg.coordinate_frame
        alt = float(msg.alt)
        if frame in (GLOBAL, GLOBAL_INT):
            alt -= ground_alt
        elif frame not in (GLOBAL_RELATIVE_ALT, GLOBAL_RELATIVE_ALT_INT, GLOBAL_TERRAIN_ALT,
                           GLOBAL_TERRAIN_ALT_INT):
            return STOP
        n, e = latlon_to_ne(origin, LatLon(lat * 1e-7, lon * 1e-7))
        pos = (n, e, -alt)
    vel = _velocity(msg, mask, body, False)
    if isinstance(vel, Intent):
        return vel
    yaw = None
    if not mask & YAW_IGNORE and math.isfinite(msg.yaw):
        yaw = float(msg.yaw)
    return _decide(mask, pos, vel, yaw)
