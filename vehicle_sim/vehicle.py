"""One simulated ArduCopter's flight state: modes, arming, takeoff, RTL, landing, failsafe.

Pure: no I/O, no clock. Time comes in as `t` (seconds of simulated time) and the vehicle
advances by `tick(t, dt)`. Messages a real autopilot would print go to `texts` as
(MAV_SEVERITY, text) for the MAVLink side to send.

How it works (ArduCopter's rules, `ArduCopter/mode.cpp`, `AP_Arming_Copter.cpp`):

- boot: attitude is good after `attitude_s`, the EKF has a horizontal position (and sets its
  origin and home, the launch point) after `ekf_ready_s`;
- mode changes: any mode while disarmed; when armed, modes that need a position (GUIDED,
  LOITER, RTL, BRAKE) are refused without one ("Mode change to X failed: requires
  position"). Entering a mode starts it from where the vehicle can stop;
- arming: refused before the EKF is ready (PreArm), in modes that cannot be armed
  ("Arm: RTL mode not armable") and during a GCS failsafe; a GCS disarm is refused while
  flying unless forced (21196). Armed and landed for DISARM_DELAY seconds, it disarms;
- takeoff (MAV_CMD_NAV_TAKEOFF): only armed, landed, in GUIDED or LOITER (ALT_HOLD if the
  pilot may navigate), and upwards;
- RTL: climb to RTL_ALT (within the RTL_CONE_SLOPE cone, never down), fly home, hover
  RTL_LOIT_TIME, then land (or descend to RTL_ALT_FINAL); LAND: descend at WPNAV_SPEED_DN
  (or LAND_SPEED_HIGH) down to LAND_ALT_LOW, then LAND_SPEED; the land detector needs one
  second on the ground, then LAND and RTL disarm at once.

Manual modes (STABILIZE, ALT_HOLD) have no pilot here: with the sticks centred the vehicle
holds where it is, which is what a pilot who lets go of a well-trimmed copter would see.
"""

from __future__ import annotations

import math
from enum import IntEnum

from vehicle_sim.kinematics import Body
from vehicle_sim.params import ParamStore

__all__ = ["ARMABLE", "Mode", "REQUIRES_POSITION", "Vehicle"]

INFO, WARNING, CRITICAL = 6, 4, 2  # MAV_SEVERITY

LAND_DETECTOR_S = 1.0      # LAND_DETECTOR_TRIGGER_SEC
LAND_PAUSE_S = 4.0         # LAND_WITH_DELAY_MS: a failsafe LAND holds before descending
BRAKE_DECEL = 7.5          # BRAKE_MODE_DECEL_RATE 750 cm/s/s
YAW_RATE = math.radians(60.0)  # AUTO_YAW_SLEW_RATE
RTL_ABS_MIN_CLIMB = 2.5    # m, RTL climbs at least this much inside the cone
AUTO_YAW_MIN_DIST = 2.0    # m: closer than this the vehicle keeps its heading


class Mode(IntEnum):
    """ArduCopter mode numbers (HEARTBEAT custom_mode) of the modes simulated."""

    STABILIZE = 0
    ALT_HOLD = 2
    GUIDED = 4
    LOITER = 5
    RTL = 6
    LAND = 9
    BRAKE = 17


REQUIRES_POSITION = frozenset({Mode.GUIDED, Mode.LOITER, Mode.RTL, Mode.BRAKE})
ARMABLE = frozenset({Mode.STABILIZE, Mode.ALT_HOLD, Mode.GUIDED, Mode.LOITER})
POSITION_CONTROLLED = frozenset({Mode.GUIDED, Mode.LOITER, Mode.RTL, Mode.BRAKE, Mode.LAND})

# sub-states
GUIDED_TAKEOFF, GUIDED_POS, GUIDED_VEL = "takeoff", "pos", "vel"
RTL_CLIMB, RTL_RETURN, RTL_LOITER, RTL_FINAL, RTL_LAND = (
    "climb", "return", "loiter", "final", "land")


class Vehicle:
    """Flight state of one vehicle. Positions are local NED metres from the EKF origin."""

    def __init__(self, params: ParamStore, *, boot_time: float, ekf_ready_s: float,
                 heading_deg: float = 0.0, arm_ready_s: float | None = None):
        self.params = params
        self.body = Body()
        self.body.yaw = math.radians(heading_deg)
        self.boot_time = boot_time
        self.ekf_ready_s = ekf_ready_s
        self.attitude_s = min(1.0, ekf_ready_s)
        # SITL passes its pre-arm checks ~20 s after its EKF origin: an option for its timings
        self.arm_ready_s = max(ekf_ready_s, arm_ready_s if arm_ready_s is not None else 0.0)
        self.mode = Mode.STABILIZE
        self.armed = False
        self.landed = True            # ArduCopter's ap.land_complete
        self.failsafe_gcs = False
        self.home_set = False
        self.home = (0.0, 0.0)        # north, east of home in the local frame
        self.texts: list[tuple[int, str]] = []
        self.mode_changed = False     # ArduCopter sends a HEARTBEAT on every mode change
        self.home_changed = False     # ... and HOME_POSITION whenever home moves
        # position controller targets
        self.tn = self.te = self.td = 0.0
        self.settled = True           # resting on its targets: nothing to integrate
        self.submode = GUIDED_POS
        self.takeoff_running = False
        self.vel_target = (0.0, 0.0, 0.0)
        self.vel_time = 0.0
        self.yaw_target: float | None = None
        self.speed_override: dict[str, float] = {}   # DO_CHANGE_SPEED, until a mode change
        self._override_rev = 0
        self._limits_key: tuple = ()
        self._limits: tuple[float, float, float, float, float] = (0.0,) * 5
        self.rtl_stage = RTL_CLIMB
        self.rtl_loiter_until = 0.0
        self.land_pause_until = 0.0
        self._ground_since: float | None = None
        self._disarm_timer = boot_time

    def place(self, north: float, east: float) -> None:
        """Stand the vehicle at (north, east) of its EKF origin before boot (its launch point)."""
        self.body.n, self.body.e = north, east
        self.home = (north, east)
        self.tn, self.te = north, east

    # ------------------------------------------------------------------ status
    def attitude_ok(self, t: float) -> bool:
        return t - self.boot_time >= self.attitude_s

    def position_ok(self, t: float) -> bool:
        return t - self.boot_time >= self.ekf_ready_s

    def prearm_ok(self, t: float) -> bool:
        return t - self.boot_time >= self.arm_ready_s

    @property
    def flying(self) -> bool:
        return self.armed and not self.landed

    def is_landing(self) -> bool:
        return self.mode == Mode.LAND or (self.mode == Mode.RTL and self.rtl_stage == RTL_LAND)

    def is_taking_off(self) -> bool:
        return self.takeoff_running

    def limits(self) -> tuple[float, float, float, float, float]:
        """(horizontal speed, climb, descent, horizontal accel, vertical accel) in SI units,
        from the parameters, the mode and DO_CHANGE_SPEED; cached until one of them changes."""
        key = (self.params.version, self.mode, self._override_rev)
        if key != self._limits_key:
            p, over = self.params, self.speed_override
            if self.mode == Mode.RTL and p["RTL_SPEED"] > 0:
                xy = p["RTL_SPEED"] / 100.0
            else:
                xy = over.get("xy", p["WPNAV_SPEED"] / 100.0)
            acc = BRAKE_DECEL if self.mode == Mode.BRAKE else p["WPNAV_ACCEL"] / 100.0
            self._limits = (xy, over.get("up", p["WPNAV_SPEED_UP"] / 100.0),
                            over.get("down", p["WPNAV_SPEED_DN"] / 100.0), acc,
                            p["WPNAV_ACCEL_Z"] / 100.0)
            self._limits_key = key
        return self._limits

    def speed_xy(self) -> float:
        return self.limits()[0]

    def speed_up(self) -> float:
        return self.limits()[1]

    def speed_down(self) -> float:
        return self.limits()[2]

    def _say(self, severity: int, text: str) -> None:
        self.texts.append((severity, text))

    # ------------------------------------------------------------------ targets
    def _hold_here(self, accel: float | None = None) -> None:
        """Targets at the point where the vehicle can stop (ArduCopter's stopping point)."""
        b = self.body
        a = accel if accel is not None else self.params["WPNAV_ACCEL"] / 100.0
        self.tn, self.te = b.stopping_point(a)
        self.td = b.stopping_down(self.params["WPNAV_ACCEL_Z"] / 100.0) if not self.landed \
            else b.d
        self.yaw_target = None
        self.settled = False

    def guided_stop(self) -> None:
        """`ModeGuided::init(true)`: what ArduCopter does with a target it cannot use."""
        if self.mode != Mode.GUIDED:
            return
        self.submode = GUIDED_POS
        self.takeoff_running = False
        self._hold_here()

    def guided_position(self, n: float, e: float, d: float, yaw: float | None) -> None:
        """A GUIDED position target in the local frame (ignored unless armed and flying)."""
        if self.mode != Mode.GUIDED or not self.flying:
            return
        self.submode = GUIDED_POS
        self.takeoff_running = False
        self.tn, self.te, self.td = n, e, d
        self.yaw_target = yaw
        self.settled = False

    def guided_velocity(self, vn: float, ve: float, vd: float, yaw: float | None,
                        t: float) -> None:
        if self.mode != Mode.GUIDED or not self.flying:
            return
        self.submode = GUIDED_VEL
        self.takeoff_running = False
        self.vel_target = (vn, ve, vd)
        self.vel_time = t
        self.yaw_target = yaw
        self.settled = False

    # ------------------------------------------------------------------ modes
    def set_mode(self, number: int, t: float, *, failsafe: bool = False) -> bool:
        """ArduCopter's `Copter::set_mode`; returns whether the vehicle is now in that mode."""
        try:
            mode = Mode(number)
        except ValueError:
            self._say(WARNING, f"No such mode {number}")
            return False
        if mode == self.mode:
            return True
        ignore_checks = not self.armed
        if not ignore_checks and mode in REQUIRES_POSITION and not self.position_ok(t):
            self._say(WARNING, f"Mode change to {mode.name} failed: requires position")
            return False
        if mode == Mode.RTL and not ignore_checks and not self.home_set:
            self._say(WARNING, "Mode change to RTL failed: init failed")
            return False
        self.mode = mode
        self.mode_changed = True
        self.takeoff_running = False
        self.speed_override.clear()
        self._override_rev += 1
        if mode == Mode.BRAKE:
            self._hold_here(BRAKE_DECEL)
        else:
            self._hold_here()
        self.submode = GUIDED_POS
        if mode == Mode.RTL:
            self._rtl_start()
        if mode == Mode.LAND:
            self.land_pause_until = t + LAND_PAUSE_S if failsafe else t
        return True

    def _rtl_start(self) -> None:
        b = self.body
        cur = b.alt
        target = self.params["RTL_ALT"] / 100.0
        slope = self.params["RTL_CONE_SLOPE"]
        if slope >= 0.5:
            dist = math.hypot(b.n - self.home[0], b.e - self.home[1])
            target = min(target, max(dist * slope, cur + RTL_ABS_MIN_CLIMB))
        self.td = -max(target, cur)
        self.rtl_stage = RTL_CLIMB

    # ------------------------------------------------------------------ arming
    def arm(self, t: float, *, force: bool = False) -> bool:
        if self.armed:
            return True
        needs_position = self.mode in REQUIRES_POSITION
        if not self.attitude_ok(t):
            self._say(CRITICAL, "PreArm: AHRS: not healthy")
            return False
        if needs_position and not self.position_ok(t):
            self._say(CRITICAL, "PreArm: AHRS: waiting for home")
            return False
        if not force and not self.prearm_ok(t):
            self._say(CRITICAL, "PreArm: Need Position Estimate")  # SITL's words then
            return False
        if not force:
            # ARMING_CHECK 0 leaves only the mandatory checks and the mode's say
            if self.params["ARMING_CHECK"] != 0 and self.failsafe_gcs:
                self._say(CRITICAL, "PreArm: GCS failsafe on")
                return False
            if self.mode not in ARMABLE:
                self._say(CRITICAL, f"Arm: {self.mode.name} mode not armable")
                return False
        self.armed = True
        self._say(INFO, "Arming motors")
        if self.home_set:
            # an unlocked home moves to where the vehicle arms
            here = (self.body.n, self.body.e)
            if here != self.home:
                self.home = here
                self.home_changed = True
        self._disarm_timer = t
        self._hold_here()
        self.mode_changed = True
        return True

    def disarm(self, t: float, *, force: bool = False, by_gcs: bool = True) -> bool:
        if not self.armed:
            return True
        if by_gcs and not force and not self.landed:
            return False
        self.armed = False
        self.landed = True            # ArduCopter sets land_complete on disarm, even aloft
        self.takeoff_running = False
        self._say(INFO, "Disarming motors")
        self.mode_changed = True
        return True

    def takeoff(self, alt: float, must_navigate: bool, t: float) -> bool:
        """`Mode::do_user_takeoff`: alt in metres above home."""
        if not self.armed or not self.landed:
            return False
        if self.mode in (Mode.GUIDED, Mode.LOITER):
            pass
        elif self.mode == Mode.ALT_HOLD and not must_navigate:
            pass
        else:
            return False
        if alt <= self.body.alt:
            return False
        b = self.body
        self.landed = False
        self._ground_since = None
        self.tn, self.te, self.td = b.n, b.e, -alt
        self.yaw_target = None
        self.takeoff_running = True
        self.submode = GUIDED_TAKEOFF if self.mode == Mode.GUIDED else GUIDED_POS
        self.settled = False
        return True

    # ------------------------------------------------------------------ ticking
    def tick(self, t: float, dt: float) -> None:
        b = self.body
        if not self.armed:
            if not b.on_ground:
                b.drift_xy(BRAKE_DECEL, dt)
                b.fall(dt)
            return
        if self.landed:
            if self.is_landing():
                self.disarm(t, by_gcs=False)
                return
            delay = self.params["DISARM_DELAY"]
            if delay > 0 and t - self._disarm_timer >= delay - 1e-9:
                self.disarm(t, by_gcs=False)
            return
        self._disarm_timer = t
        if self.mode == Mode.LAND or (self.mode == Mode.RTL and self.rtl_stage == RTL_LAND):
            self._land_tick(t, dt)
        elif self.mode == Mode.RTL:
            self._rtl_tick(t, dt)
        elif self.mode == Mode.GUIDED and self.submode == GUIDED_VEL:
            self._velocity_tick(t, dt)
        else:
            self._position_tick(dt)
        self._land_detector(t)

    def change_speed(self, kind: str, value: float) -> None:
        """DO_CHANGE_SPEED: 'xy', 'up' or 'down' in m/s, until the next mode change."""
        self.speed_override[kind] = value
        self._override_rev += 1
        self.settled = False

    def _accel(self) -> tuple[float, float]:
        lim = self.limits()
        return lim[3], lim[4]

    def _position_tick(self, dt: float) -> bool:
        """Fly to (tn, te, td); True once resting there."""
        if self.settled:
            return True
        b = self.body
        speed, up, down, a_xy, a_z = self.limits()
        if self.mode == Mode.BRAKE:
            speed = max(speed, b.ground_speed)
        at_xy = b.fly_to_xy(self.tn, self.te, speed, a_xy, dt)
        at_z = b.fly_to_down(self.td, up, down, a_z, dt)
        self._auto_yaw(dt)
        if at_z and self.takeoff_running:
            self.takeoff_running = False
        self.settled = at_xy and at_z and self.yaw_target is None
        return at_xy and at_z

    def _auto_yaw(self, dt: float) -> None:
        b = self.body
        if self.yaw_target is not None:
            b.turn_to(self.yaw_target, YAW_RATE, dt)
            if abs(b.yaw - self.yaw_target) < 1e-9:
                self.yaw_target = None
            return
        if self.mode == Mode.GUIDED and not self.takeoff_running:
            dn, de = self.tn - b.n, self.te - b.e
            if math.hypot(dn, de) > AUTO_YAW_MIN_DIST:
                b.turn_to(math.atan2(de, dn), YAW_RATE, dt)
                return
        b.hold_yaw()

    def _velocity_tick(self, t: float, dt: float) -> None:
        b = self.body
        a_xy, a_z = self._accel()
        if t - self.vel_time > self.params["GUID_TIMEOUT"]:
            self.vel_target = (0.0, 0.0, 0.0)
        vn, ve, vd = self.vel_target
        b.fly_velocity_xy(vn, ve, self.speed_xy(), a_xy, dt)
        b.descend(max(-self.speed_up(), min(self.speed_down(), vd)), a_z, dt)
        if self.yaw_target is not None:
            b.turn_to(self.yaw_target, YAW_RATE, dt)
        else:
            b.hold_yaw()
        self.tn, self.te, self.td = b.n, b.e, b.d

    def _land_tick(self, t: float, dt: float) -> None:
        b = self.body
        a_xy, a_z = self._accel()
        b.fly_to_xy(self.tn, self.te, self.speed_xy(), a_xy, dt)
        b.hold_yaw()
        if t < self.land_pause_until:
            b.fly_to_down(self.td, self.speed_up(), self.speed_down(), a_z, dt)
            return
        if b.alt > self.params["LAND_ALT_LOW"] / 100.0:
            high = self.params["LAND_SPEED_HIGH"]
            rate = high / 100.0 if high > 0 else self.speed_down()
        else:
            rate = self.params["LAND_SPEED"] / 100.0
        b.descend(rate, a_z, dt)
        self.td = b.d

    def _rtl_tick(self, t: float, dt: float) -> None:
        if self.rtl_stage == RTL_CLIMB:
            if self._position_tick(dt):
                self.tn, self.te = self.home
                self.rtl_stage = RTL_RETURN
                self.settled = False
        elif self.rtl_stage == RTL_RETURN:
            if self._position_tick(dt):
                self.rtl_stage = RTL_LOITER
                self.rtl_loiter_until = t + self.params["RTL_LOIT_TIME"] / 1000.0
        elif self.rtl_stage == RTL_LOITER:
            self._position_tick(dt)
            if t >= self.rtl_loiter_until - 1e-9:
                final = self.params["RTL_ALT_FINAL"]
                if final > 0:
                    self.rtl_stage = RTL_FINAL
                    self.td = -final / 100.0
                    self.settled = False
                else:
                    self.rtl_stage = RTL_LAND
                    self.land_pause_until = t
        else:  # RTL_FINAL: hold there
            self._position_tick(dt)

    def _land_detector(self, t: float) -> None:
        b = self.body
        if b.on_ground and (self.is_landing() or self.td >= -1e-3):
            if self._ground_since is None:
                self._ground_since = t
            elif t - self._ground_since >= LAND_DETECTOR_S - 1e-9:
                self.landed = True
                self._ground_since = None
                b.vn = b.ve = b.vd = 0.0
                self._disarm_timer = t
                self.takeoff_running = False
                if self.is_landing():
                    self.disarm(t, by_gcs=False)
        else:
            self._ground_since = None
