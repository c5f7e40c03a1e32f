"""Telemetry: what the vehicle tells the ground station, and how often.

Each message the simulator can send has a builder below that reads the vehicle's state and
returns a pymavlink message (or None when ArduCopter would not send it: no
LOCAL_POSITION_NED before the EKF has an origin, no HOME_POSITION before home is set, no
POSITION_TARGET_LOCAL_NED outside GUIDED). `Streams` keeps one interval per message id, in
simulated seconds, changed by SET_MESSAGE_INTERVAL or by REQUEST_DATA_STREAM for the
messages of a stream, and says which are due at a tick.

The values mirror ArduCopter's handlers in `GCS_Common.cpp` / `GCS_MAVLink_Copter.cpp`:
base_mode flags, system_status (CRITICAL in a failsafe, STANDBY on the ground, ACTIVE in the
air), EXTENDED_SYS_STATE landed_state, EKF_STATUS_REPORT flags, GLOBAL_POSITION_INT with a
zero location until the EKF has one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from swarm_common.geo import LatLon, ne_to_latlon
from vehicle_sim.vehicle import POSITION_CONTROLLED, Mode, Vehicle

__all__ = ["DEFAULT_RATES_HZ", "STREAMS", "STREAM_ALL", "Streams", "Telemetry", "ids"]

_m: Any = None


def ids() -> Any:
    """The generated dialect module (imported lazily: generating it takes a moment)."""
    global _m
    if _m is None:
        from swarm_common.dialect import mavlink

        _m = mavlink()
    return _m


# message ids (plain numbers so this module can be imported without the dialect)
HEARTBEAT, SYS_STATUS, SYSTEM_TIME, GPS_RAW_INT = 0, 1, 2, 24
GPS_GLOBAL_ORIGIN, ATTITUDE = 49, 30
LOCAL_POSITION_NED, GLOBAL_POSITION_INT, VFR_HUD = 32, 33, 74
POSITION_TARGET_LOCAL_NED, AUTOPILOT_VERSION, EKF_STATUS_REPORT = 85, 148, 193
HOME_POSITION, EXTENDED_SYS_STATE = 242, 245

# What a GCS sees without asking. ArduCopter's SRx_ defaults are 0 and a GCS such as
# MAVProxy asks for streams; a modest set is sent here from boot so that a plain GCS sees
# the vehicle move (documented in docs/vehicle-sim.md).
DEFAULT_RATES_HZ: dict[int, float] = {
    HEARTBEAT: 1.0,
    SYS_STATUS: 1.0,
    EXTENDED_SYS_STATE: 1.0,
    GPS_RAW_INT: 2.0,
    GLOBAL_POSITION_INT: 2.0,
    LOCAL_POSITION_NED: 2.0,
    ATTITUDE: 4.0,
    VFR_HUD: 2.0,
    SYSTEM_TIME: 1.0,
    EKF_STATUS_REPORT: 1.0,
    POSITION_TARGET_LOCAL_NED: 1.0,
    HOME_POSITION: 0.2,
}

# REQUEST_DATA_STREAM stream ids (MAV_DATA_STREAM) -> the messages of ours in that stream,
# after ArduPilot's stream tables (EXTENDED_SYS_STATE and POSITION_TARGET_LOCAL_NED ride
# with the extended status)
STREAMS: dict[int, tuple[int, ...]] = {
    1: (),                                                   # RAW_SENSORS
    2: (SYS_STATUS, GPS_RAW_INT, EXTENDED_SYS_STATE, POSITION_TARGET_LOCAL_NED),  # EXT_STAT
    3: (),                                                   # RC_CHANNELS
    4: (),                                                   # RAW_CONTROLLER
    6: (GLOBAL_POSITION_INT, LOCAL_POSITION_NED),            # POSITION
    10: (ATTITUDE,),                                         # EXTRA1
    11: (VFR_HUD,),                                          # EXTRA2
    12: (SYSTEM_TIME, EKF_STATUS_REPORT),                    # EXTRA3
}


# REQUEST_DATA_STREAM's MAV_DATA_STREAM_ALL: every stream, and HOME_POSITION, which rides in
# none but is sent periodically by default here (so "stop all" silences all but HEARTBEAT)
STREAM_ALL: tuple[int, ...] = tuple(k for ids in STREAMS.values() for k in ids) + (
    HOME_POSITION,)


class Streams:
    """Per-message send intervals (seconds of sim time) and their next due times."""

    def __init__(self, start: float):
        self.interval: dict[int, float] = {k: 1.0 / hz for k, hz in DEFAULT_RATES_HZ.items()}
        self._next: dict[int, float] = dict.fromkeys(self.interval, start)
        self._next_any = start

    def set(self, msgid: int, interval: float | None, t: float) -> None:
        """Send `msgid` every `interval` seconds from now on (None: stop)."""
        if interval is None or interval <= 0:
            self.interval.pop(msgid, None)
            self._next.pop(msgid, None)
        else:
            self.interval[msgid] = interval
            self._next[msgid] = t
        self._next_any = min(self._next.values(), default=math.inf)

    def default_interval(self, msgid: int) -> float | None:
        hz = DEFAULT_RATES_HZ.get(msgid)
        return 1.0 / hz if hz else None

    def due(self, t: float) -> list[int]:
        if t + 1e-9 < self._next_any:
            return []
        out = []
        for msgid, when in self._next.items():
            if t + 1e-9 >= when:
                out.append(msgid)
                step = self.interval[msgid]
                nxt = when + step
                self._next[msgid] = nxt if nxt > t + 1e-9 else t + step
        self._next_any = min(self._next.values(), default=math.inf)
        return out


class Telemetry:
    """Builds the vehicle's messages from its state."""

    def __init__(self, codec: Any, vehicle: Vehicle, origin: LatLon, ground_alt: float,
                 sysid: int):
        self.codec = codec
        self.vehicle = vehicle
        self.origin = origin
        self.ground_alt = ground_alt
        self.sysid = sysid
        self.epoch = 0.0  # sim time of boot: GPS and SYSTEM_TIME clocks are sim time
        # (present, enabled, breached) of the geofence; the vehicle sets its own
        self.fence_status: Callable[[], tuple[bool, bool, bool]] = lambda: (False, False, False)
        self.builders: dict[int, Callable[[float], Any]] = {
            HEARTBEAT: self.heartbeat,
            SYS_STATUS: self.sys_status,
            SYSTEM_TIME: self.system_time,
            GPS_RAW_INT: self.gps_raw_int,
            GPS_GLOBAL_ORIGIN: self.gps_global_origin,
            ATTITUDE: self.attitude,
            LOCAL_POSITION_NED: self.local_position_ned,
            GLOBAL_POSITION_INT: self.global_position_int,
            VFR_HUD: self.vfr_hud,
            POSITION_TARGET_LOCAL_NED: self.position_target_local_ned,
            AUTOPILOT_VERSION: self.autopilot_version,
            EKF_STATUS_REPORT: self.ekf_status_report,
            HOME_POSITION: self.home_position,
            EXTENDED_SYS_STATE: self.extended_sys_state,
        }

    def build(self, msgid: int, t: float) -> Any:
        builder = self.builders.get(msgid)
        return builder(t) if builder is not None else None

    def _ms(self, t: float) -> int:
        return int(round((t - self.vehicle.boot_time) * 1000.0)) & 0xFFFFFFFF

    def latlon(self, north: float, east: float) -> LatLon:
        return ne_to_latlon(self.origin, north, east)

    # ------------------------------------------------------------------ messages
    def heartbeat(self, t: float) -> Any:
        m, v = ids(), self.vehicle
        base = (m.MAV_MODE_FLAG_STABILIZE_ENABLED | m.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
                | m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        if v.mode in POSITION_CONTROLLED:
            base |= m.MAV_MODE_FLAG_GUIDED_ENABLED
        if v.armed:
            base |= m.MAV_MODE_FLAG_SAFETY_ARMED
        if v.failsafe_gcs:
            status = m.MAV_STATE_CRITICAL
        elif v.landed:
            status = m.MAV_STATE_STANDBY
        else:
            status = m.MAV_STATE_ACTIVE
        return self.codec.heartbeat_encode(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                           base, int(v.mode), status)

    def sys_status(self, t: float) -> Any:
        m, v = ids(), self.vehicle
        present = (m.MAV_SYS_STATUS_SENSOR_3D_GYRO | m.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                   | m.MAV_SYS_STATUS_SENSOR_3D_MAG | m.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                   | m.MAV_SYS_STATUS_SENSOR_GPS | m.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
                   | m.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                   | m.MAV_SYS_STATUS_SENSOR_YAW_POSITION
                   | m.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                   | m.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
                   | m.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | m.MAV_SYS_STATUS_AHRS
                   | m.MAV_SYS_STATUS_SENSOR_BATTERY | m.MAV_SYS_STATUS_PREARM_CHECK)
        # as ArduPilot (AC_Fence::sys_status_*): the geofence is present when FENCE_TYPE
        # names a fence, enabled with FENCE_ENABLE, and healthy whenever none is breached
        fence_present, fence_enabled, breached = self.fence_status()
        health = present | m.MAV_SYS_STATUS_GEOFENCE
        enabled = present
        if fence_present:
            present |= m.MAV_SYS_STATUS_GEOFENCE
            if fence_enabled:
                enabled = present
        if breached:
            health &= ~m.MAV_SYS_STATUS_GEOFENCE
        if not v.position_ok(t):
            health &= ~(m.MAV_SYS_STATUS_SENSOR_GPS | m.MAV_SYS_STATUS_PREARM_CHECK)
        if not v.attitude_ok(t):
            health &= ~m.MAV_SYS_STATUS_AHRS
        if v.failsafe_gcs or not v.prearm_ok(t):
            health &= ~m.MAV_SYS_STATUS_PREARM_CHECK
        current = 1500 if v.flying else 50  # cA
        return self.codec.sys_status_encode(present, enabled, health, 150, 12600, current, 100,
                                            0, 0, 0, 0, 0, 0)

    def _unix_us(self, t: float) -> int:
        return int(round((self.epoch + t - self.vehicle.boot_time) * 1e6))

    def system_time(self, t: float) -> Any:
        return self.codec.system_time_encode(self._unix_us(t), self._ms(t))

    def gps_raw_int(self, t: float) -> Any:
        """The GPS as ArduPilot reports it (`GCS_MAVLINK::send_gps_raw`): a 3-D fix with ten
        satellites once the EKF has a position (no fix and a zero location before), ground
        speed and course over ground from the vehicle's velocity. No noise, like SITL's GPS."""
        m, v = ids(), self.vehicle
        b = v.body
        if not v.position_ok(t):
            return self.codec.gps_raw_int_encode(self._unix_us(t), m.GPS_FIX_TYPE_NO_FIX, 0, 0,
                                                 0, 65535, 65535, 0, 65535, 0)
        ll = self.latlon(b.n, b.e)
        gs = b.ground_speed
        cog = int(round(math.degrees(math.atan2(b.ve, b.vn)) * 100.0)) % 36000 if gs > 0.1 \
            else 0
        alt_mm = int(round((self.ground_alt + b.alt) * 1000.0))
        return self.codec.gps_raw_int_encode(
            self._unix_us(t), m.GPS_FIX_TYPE_3D_FIX, int(round(ll.lat * 1e7)),
            int(round(ll.lon * 1e7)), alt_mm, 121, 200, min(65534, int(round(gs * 100.0))),
            cog, 10, alt_mm, 300, 500, 100, 0, 0)

    def gps_global_origin(self, t: float) -> Any:
        if not self.vehicle.position_ok(t):
            return None
        o = self.origin
        return self.codec.gps_global_origin_encode(int(round(o.lat * 1e7)),
                                                   int(round(o.lon * 1e7)),
                                                   int(round(self.ground_alt * 1000.0)),
                                                   int(round(t * 1e6)))

    def home_position(self, t: float) -> Any:
        v = self.vehicle
        if not v.home_set:
            return None
        hn, he = v.home
        ll = self.latlon(hn, he)
        return self.codec.home_position_encode(
            int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7)),
            int(round(self.ground_alt * 1000.0)), hn, he, 0.0, (1.0, 0.0, 0.0, 0.0),
            0.0, 0.0, 0.0, int(round(t * 1e6)))

    def attitude(self, t: float) -> Any:
        b = self.vehicle.body
        cy, sy = math.cos(b.yaw), math.sin(b.yaw)
        fwd = b.an * cy + b.ae * sy
        right = -b.an * sy + b.ae * cy
        pitch = -math.atan2(fwd, 9.80665)
        roll = math.atan2(right, 9.80665)
        return self.codec.attitude_encode(self._ms(t), roll, pitch, b.yaw, 0.0, 0.0, b.yaw_rate)

    def local_position_ned(self, t: float) -> Any:
        if not self.vehicle.position_ok(t):
            return None
        b = self.vehicle.body
        return self.codec.local_position_ned_encode(self._ms(t), b.n, b.e, b.d, b.vn, b.ve, b.vd)

    def global_position_int(self, t: float) -> Any:
        v = self.vehicle
        b = v.body
        hdg = int(round(math.degrees(b.yaw) * 100.0)) % 36000
        if not v.position_ok(t):
            return self.codec.global_position_int_encode(self._ms(t), 0, 0, 0, 0, 0, 0, 0, hdg)
        ll = self.latlon(b.n, b.e)
        alt_mm = int(round((self.ground_alt + b.alt) * 1000.0))
        rel_mm = int(round(b.alt * 1000.0))

        def cms(x: float) -> int:
            return max(-32768, min(32767, int(round(x * 100.0))))

        return self.codec.global_position_int_encode(
            self._ms(t), int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7)), alt_mm, rel_mm,
            cms(b.vn), cms(b.ve), cms(b.vd), hdg)

    def vfr_hud(self, t: float) -> Any:
        v = self.vehicle
        b = v.body
        gs = b.ground_speed
        throttle = 0 if not v.flying else max(0, min(100, int(round(50 - 8.0 * b.vd))))
        heading = int(round(math.degrees(b.yaw))) % 360
        return self.codec.vfr_hud_encode(gs, gs, heading, throttle, self.ground_alt + b.alt,
                                         -b.vd)

    def extended_sys_state(self, t: float) -> Any:
        m, v = ids(), self.vehicle
        if v.landed:
            state = m.MAV_LANDED_STATE_ON_GROUND
        elif v.is_landing():
            state = m.MAV_LANDED_STATE_LANDING
        elif v.is_taking_off():
            state = m.MAV_LANDED_STATE_TAKEOFF
        else:
            state = m.MAV_LANDED_STATE_IN_AIR
        return self.codec.extended_sys_state_encode(m.MAV_VTOL_STATE_UNDEFINED, state)

    def ekf_status_report(self, t: float) -> Any:
        m, v = ids(), self.vehicle
        if v.position_ok(t):
            flags = (m.EKF_ATTITUDE | m.EKF_VELOCITY_HORIZ | m.EKF_VELOCITY_VERT
                     | m.EKF_POS_HORIZ_REL | m.EKF_POS_HORIZ_ABS | m.EKF_POS_VERT_ABS
                     | m.EKF_PRED_POS_HORIZ_REL | m.EKF_PRED_POS_HORIZ_ABS)
            var = 0.02
        elif v.attitude_ok(t):
            flags = (m.EKF_ATTITUDE | m.EKF_VELOCITY_VERT | m.EKF_POS_VERT_ABS
                     | m.EKF_CONST_POS_MODE)
            var = 0.5
        else:
            flags = m.EKF_UNINITIALIZED
            var = 1.0
        return self.codec.ekf_status_report_encode(flags, var, var, 0.01, 0.01, 0.0, 0.0)

    def position_target_local_ned(self, t: float) -> Any:
        m, v = ids(), self.vehicle
        if v.mode != Mode.GUIDED:
            return None
        if v.submode == "vel":
            mask = (m.POSITION_TARGET_TYPEMASK_X_IGNORE | m.POSITION_TARGET_TYPEMASK_Y_IGNORE
                    | m.POSITION_TARGET_TYPEMASK_Z_IGNORE | m.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                    | m.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
            vn, ve, vd = v.vel_target
            return self.codec.position_target_local_ned_encode(
                self._ms(t), m.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, vn, ve, vd, 0, 0, 0, 0, 0)
        mask = (m.POSITION_TARGET_TYPEMASK_VX_IGNORE | m.POSITION_TARGET_TYPEMASK_VY_IGNORE
                | m.POSITION_TARGET_TYPEMASK_VZ_IGNORE | m.POSITION_TARGET_TYPEMASK_AX_IGNORE
                | m.POSITION_TARGET_TYPEMASK_AY_IGNORE | m.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                | m.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                | m.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
        return self.codec.position_target_local_ned_encode(
            self._ms(t), m.MAV_FRAME_LOCAL_NED, mask, v.tn, v.te, v.td, 0, 0, 0, 0, 0, 0, 0, 0)

    def autopilot_version(self, t: float) -> Any:
        m = ids()
        caps = (m.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | m.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT)
        version = (0 << 24) | (1 << 16) | (0 << 8) | 0  # 0.1.0, FIRMWARE_VERSION_TYPE_DEV
        return self.codec.autopilot_version_encode(caps, version, 0, 0, 0, [0] * 8, [0] * 8,
                                                   [0] * 8, 0, 0, self.sysid)
