"""Point-mass multicopter kinematics in the vehicle's own local NED frame.

How it works: the body has a position (north, east, down, metres from its EKF origin, which
is its launch point on the ground) and a velocity. Each call advances one fixed tick `dt`.
Horizontal and vertical motion are controlled separately, as ArduCopter's position
controller does:

- towards a position target, the commanded speed is the largest one from which the body can
  still stop on the target with the acceleration limit, computed for the discrete tick (the
  speed after this tick must leave room for stopping in whole ticks at `accel * dt` less per
  tick), capped by the speed limit; the velocity then moves towards that commanded velocity
  by at most `accel * dt`. On a straight approach this never overshoots, and the last tick
  lands exactly on the target and stops;
- towards a velocity target, the velocity moves towards it by at most `accel * dt`;
- vertically, the same with separate climb and descent limits, or a commanded descent rate
  (landing).

Ground is at down = 0 (every vehicle launches on flat ground at the mission's altitude);
the body never goes below it. Nothing here knows about modes or MAVLink.
"""

from __future__ import annotations

import math

__all__ = ["GRAVITY", "Body", "wrap_pi"]

GRAVITY = 9.80665
_SNAP = 1e-6  # metres / metres per second treated as zero


def wrap_pi(angle: float) -> float:
    """Angle in (-pi, pi]."""
    a = math.fmod(angle + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def _safe_speed(dist: float, accel: float, dt: float) -> float:
    """Largest speed for the coming tick from which the body can still stop within `dist`."""
    if dist <= 0.0:
        return 0.0
    adt = accel * dt
    stop = adt * (math.sqrt(0.25 + 2.0 * dist / (adt * dt)) - 0.5)
    return min(stop, dist / dt)


class Body:
    """Position, velocity and yaw of one vehicle; integrates one tick at a time."""

    __slots__ = ("n", "e", "d", "vn", "ve", "vd", "yaw", "yaw_rate", "an", "ae")

    def __init__(self) -> None:
        self.n = self.e = self.d = 0.0
        self.vn = self.ve = self.vd = 0.0
        self.yaw = 0.0
        self.yaw_rate = 0.0
        self.an = self.ae = 0.0  # horizontal acceleration of the last tick (for attitude)

    # ------------------------------------------------------------------ queries
    @property
    def alt(self) -> float:
        """Metres above the ground (= above home and EKF origin)."""
        return -self.d

    @property
    def ground_speed(self) -> float:
        return math.hypot(self.vn, self.ve)

    @property
    def on_ground(self) -> bool:
        return self.d >= -1e-3

    def stopping_point(self, accel: float) -> tuple[float, float]:
        """Where the body stops horizontally if it brakes now at `accel`."""
        v = self.ground_speed
        if v < _SNAP:
            return self.n, self.e
        k = v / (2.0 * accel)
        return self.n + self.vn * k, self.e + self.ve * k

    def stopping_down(self, accel: float) -> float:
        """Down coordinate where a vertical brake at `accel` ends (not below ground)."""
        return min(self.d + self.vd * abs(self.vd) / (2.0 * accel), 0.0)

    # ------------------------------------------------------------------ horizontal
    def _accelerate_xy(self, wn: float, we: float, accel: float, dt: float) -> None:
        dvn, dve = wn - self.vn, we - self.ve
        dv = math.hypot(dvn, dve)
        lim = accel * dt
        if dv > lim:
            dvn *= lim / dv
            dve *= lim / dv
        self.vn += dvn
        self.ve += dve
        self.an, self.ae = dvn / dt, dve / dt

    def fly_to_xy(self, tn: float, te: float, speed: float, accel: float, dt: float) -> bool:
        """One tick towards (tn, te); True once the body rests on it."""
        dn, de = tn - self.n, te - self.e
        dist = math.hypot(dn, de)
        if dist < _SNAP and abs(self.vn) < _SNAP and abs(self.ve) < _SNAP:
            self.n, self.e, self.vn, self.ve, self.an, self.ae = tn, te, 0.0, 0.0, 0.0, 0.0
            return True
        v = min(speed, _safe_speed(dist, accel, dt))
        wn, we = (dn / dist * v, de / dist * v) if dist > 0.0 else (0.0, 0.0)
        self._accelerate_xy(wn, we, accel, dt)
        step_n, step_e = self.vn * dt, self.ve * dt
        progress = (step_n * dn + step_e * de) / dist if dist > 0.0 else 0.0
        if progress >= dist - _SNAP and math.hypot(self.vn, self.ve) <= 2.0 * accel * dt:
            # final tick: arrive and stop (the residual speed is below two ticks of braking)
            self.n, self.e, self.vn, self.ve = tn, te, 0.0, 0.0
            return True
        self.n += step_n
        self.e += step_e
        return False

    def fly_velocity_xy(self, wn: float, we: float, speed: float, accel: float,
                        dt: float) -> None:
        """One tick holding a horizontal velocity target (limited to `speed`)."""
        w = math.hypot(wn, we)
        if w > speed:
            wn, we = wn * speed / w, we * speed / w
        self._accelerate_xy(wn, we, accel, dt)
        self.n += self.vn * dt
        self.e += self.ve * dt

    def drift_xy(self, decel: float, dt: float) -> None:
        """Uncontrolled horizontal motion (falling): decays at `decel`."""
        self._accelerate_xy(0.0, 0.0, decel, dt)
        self.n += self.vn * dt
        self.e += self.ve * dt

    # ------------------------------------------------------------------ vertical
    def _accelerate_z(self, w: float, accel: float, dt: float) -> None:
        lim = accel * dt
        self.vd += max(-lim, min(lim, w - self.vd))

    def _integrate_z(self, dt: float) -> None:
        self.d += self.vd * dt
        if self.d > 0.0:
            self.d = 0.0
            self.vd = min(self.vd, 0.0)

    def fly_to_down(self, td: float, up: float, down: float, accel: float, dt: float) -> bool:
        """One tick towards down coordinate `td` (clamped to the ground); True once there."""
        td = min(td, 0.0)
        diff = td - self.d
        dist = abs(diff)
        if dist < _SNAP and abs(self.vd) < _SNAP:
            self.d, self.vd = td, 0.0
            return True
        v = min(down if diff > 0.0 else up, _safe_speed(dist, accel, dt))
        self._accelerate_z(math.copysign(v, diff), accel, dt)
        if self.vd * diff > 0.0 and abs(self.vd * dt) >= dist - _SNAP \
                and abs(self.vd) <= 2.0 * accel * dt:
            self.d, self.vd = td, 0.0
            return True
        self._integrate_z(dt)
        return False

    def descend(self, rate: float, accel: float, dt: float) -> None:
        """One tick descending at `rate` m/s (positive down) until the ground."""
        self._accelerate_z(rate, accel, dt)
        self._integrate_z(dt)

    def fall(self, dt: float) -> None:
        """One tick of free fall (motors stopped in the air)."""
        self.vd += GRAVITY * dt
        self._integrate_z(dt)

    # ------------------------------------------------------------------ yaw
    def turn_to(self, yaw: float, rate: float, dt: float) -> None:
        """Yaw towards `yaw` (radians) at up to `rate` rad/s."""
        err = wrap_pi(yaw - self.yaw)
        if err == 0.0:
            self.yaw_rate = 0.0
            return
        step = max(-rate * dt, min(rate * dt, err))
        self.yaw = wrap_pi(self.yaw + step)
        self.yaw_rate = step / dt

    def hold_yaw(self) -> None:
        self.yaw_rate = 0.0
