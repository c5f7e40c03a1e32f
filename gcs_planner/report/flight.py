"""Figures of the flight itself, from the vehicles' reported positions (live run and replay).

The decision-level summary scores the cells the UAVs were sent to; these score what they
flew: the closest any two airborne vehicles came (in 3-D: homing UAVs fly on their own
levels above the search), losses of separation (closer than d_min horizontally while
within LEVEL_BAND_M of each other's height, i.e. on the same level), entries into threat
discs, distance flown, and the time spent moving over the ground faster than MOVING_MPS
(pymavlink's `mavflighttime.py` calls that "time in air"; the figures agree with it run on
each vehicle's share of the tlog, see the README).
Input is each vehicle's GLOBAL_POSITION_INT track in mission-frame metres, as the live
runtime received it and as the tlog holds it, so both give the same figures.
"""

from __future__ import annotations

import math

from swarm_common.mission import Truth

__all__ = ["flight_figures"]

AIRBORNE_M = 5.0  # below this height a vehicle is on the ground, not flying
LEVEL_BAND_M = 5.0  # vehicles closer than this in height fly at the same level
FRESH_S = 1.0  # two positions this close in time are compared
MOVING_MPS = 3.0  # faster than this over the ground a vehicle is moving (mavflighttime's 3)


def flight_figures(tracks: dict[int, list[tuple[float, float, float, float]]],
                   truth: Truth | None, d_min: float) -> dict:
    """tracks: sysid -> [(t, x, y, height above launch)], each in time order."""
    samples = sorted((t, s, x, y, alt) for s, pts in tracks.items() for t, x, y, alt in pts)
    last: dict[int, tuple[float, float, float, float]] = {}
    best = math.inf
    close_pairs: set[tuple[int, int]] = set()
    events = 0
    for t, s, x, y, alt in samples:
        last[s] = (t, x, y, alt)
        if alt < AIRBORNE_M:
            continue
        for o, (to, xo, yo, alto) in last.items():
            if o == s or alto < AIRBORNE_M or t - to > FRESH_S:
                continue
            horizontal = math.hypot(x - xo, y - yo)
            best = min(best, math.hypot(horizontal, alt - alto))
            pair = (min(s, o), max(s, o))
            if horizontal < d_min - 1e-9 and abs(alt - alto) < LEVEL_BAND_M:
                if pair not in close_pairs:
                    close_pairs.add(pair)
                    events += 1
            else:
                close_pairs.discard(pair)
    distance = 0.0
    moving_us = 0
    for pts in tracks.values():
        for (t0, x0, y0, _), (t1, x1, y1, _) in zip(pts, pts[1:], strict=False):
            step = math.hypot(x1 - x0, y1 - y0)
            distance += step
            # in whole microseconds, as the tlog holds the times: live and replay agree
            dt_us = round(t1 * 1e6) - round(t0 * 1e6)
            if dt_us > 0 and step * 1e6 > MOVING_MPS * dt_us:
                moving_us += dt_us
    moving = moving_us / 1e6
    out = {
        "flown_min_separation_m": None if best == math.inf else best,
        "flown_separation_violations": events,
        "flown_distance_km": distance / 1000.0,
        "flown_moving_s": moving,
        "flown_threat_incursions": None,
    }
    if truth is not None:
        entries = 0
        for pts in tracks.values():
            inside = [False] * len(truth.threats)
            for _, x, y, alt in pts:
                for k, th in enumerate(truth.threats):
                    now_in = alt >= AIRBORNE_M and math.hypot(x - th.x, y - th.y) < th.radius
                    if now_in and not inside[k]:
                        entries += 1
                    inside[k] = now_in
        out["flown_threat_incursions"] = entries
    return out
