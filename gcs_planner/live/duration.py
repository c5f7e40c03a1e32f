"""How long a live flight of a mission will take, told before it starts.

A rough model of the vehicles' own time, from the mission alone: the boot (EKF ready), the
climb to the search altitude, one round per step lasting a move of one cell from rest to
rest with the airframe's acceleration and speed (diagonal moves take longer, but a vehicle
is sent on as it arrives, before it stops), the flight home from the middle of the area
and the landing. On the paper's map scaled 1:10 it says 3,112 s where `make demo` flew
3,080 s (benchmarks/RESULTS.md); on the small mission 747 s for 783 s flown; unscaled,
19,354 s (5.4 h: 32 minutes at 10x). Pure arithmetic: no clock.
"""

from __future__ import annotations

import math

from swarm_common.mission import Mission

__all__ = ["flight_seconds", "move_seconds"]

LAND_ALT_LOW_M = 10.0  # ArduCopter lands its last 10 m at LAND_SPEED


def move_seconds(distance: float, speed: float, accel: float) -> float:
    """A move from rest to rest: accelerate, cruise at `speed` if it gets there, brake."""
    if distance <= 0:
        return 0.0
    if distance >= speed * speed / accel:
        return distance / speed + speed / accel
    return 2.0 * math.sqrt(distance / accel)


def flight_seconds(mission: Mission) -> float:
    """About how many seconds of the vehicles' time the whole mission takes."""
    v = mission.vehicle
    alt = mission.flight.altitude
    c = mission.grid.cell_size
    boot = max(v.ekf_ready_s, v.arm_ready_s or 0.0) + alt / v.climb_rate
    search = mission.steps * move_seconds(c, v.speed, v.accel)
    half_diagonal = 0.5 * math.hypot(mission.grid.cols * c, mission.grid.rows * c)
    descent = v.descent_rate or v.climb_rate
    home = (move_seconds(half_diagonal, v.speed, v.accel)
            + max(alt - LAND_ALT_LOW_M, 0.0) / descent + min(alt, LAND_ALT_LOW_M) / v.land_speed)
    return boot + search + home
