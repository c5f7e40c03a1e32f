"""The simulated vehicle's parameters: a small, real ArduCopter subset plus the sensor's own.

Names, units (ArduPilot's: cm, cm/s, ms), types and documented ranges follow ArduCopter's
parameter table; the defaults come from the mission's `vehicle:` and `sensor:` sections where
the mission says something, from ArduCopter's defaults otherwise. The values are read where
they are used (WPNAV_SPEED is the guided speed limit the moment it is set, and so on).

One deliberate difference: ArduPilot stores any value a PARAM_SET sends (ranges are ground
station metadata), this store refuses a value outside the documented range and the caller
answers with the unchanged value. The sensor's parameters are read-only: they define the
scan rule the planner's headless run assumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarm_common.mission import Mission, Uav

__all__ = ["INT8", "INT16", "INT32", "REAL32", "ParamSpec", "ParamStore", "SetResult",
           "vehicle_params"]

# MAV_PARAM_TYPE values, as ArduPilot reports AP_Int8 / AP_Int16 / AP_Int32 / AP_Float
INT8 = 2
INT16 = 4
INT32 = 6
REAL32 = 9

_INT_LIMITS = {INT8: (-128, 127), INT16: (-32768, 32767), INT32: (-2**31, 2**31 - 1)}


@dataclass(frozen=True, kw_only=True)
class ParamSpec:
    """One parameter: name (<= 16 characters), MAVLink type, default, range, what it does."""

    name: str
    kind: int
    default: float
    lo: float
    hi: float
    doc: str
    read_only: bool = False


class SetResult:
    """Outcomes of `ParamStore.set` (plain strings so callers can log them)."""

    OK = "ok"
    UNKNOWN = "unknown"
    READ_ONLY = "read-only"
    OUT_OF_RANGE = "out-of-range"
    NOT_A_NUMBER = "not-a-number"


class ParamStore:
    """Parameter values by name, in a fixed order (PARAM_VALUE's param_index)."""

    def __init__(self, specs: list[ParamSpec]):
        self.specs = tuple(specs)
        self._index = {s.name: i for i, s in enumerate(self.specs)}
        self._values = {s.name: float(s.default) for s in self.specs}
        self.version = 0  # bumped on every change, for callers that cache derived values

    def __len__(self) -> int:
        return len(self.specs)

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def index(self, name: str) -> int:
        return self._index[name]

    def spec(self, name: str) -> ParamSpec:
        return self.specs[self._index[name]]

    def set(self, name: str, value: float) -> str:
        """Set a value as PARAM_SET would; returns a `SetResult` string."""
        if name not in self._index:
            return SetResult.UNKNOWN
        if not math.isfinite(value):
            return SetResult.NOT_A_NUMBER
        spec = self.spec(name)
        if spec.read_only:
            return SetResult.READ_ONLY
        if spec.kind in _INT_LIMITS:
            # AP_Param::set_float nudges by 0.01 towards the sign before truncating
            value = float(math.trunc(value + math.copysign(0.01, value)))
        if not spec.lo <= value <= spec.hi:
            return SetResult.OUT_OF_RANGE
        self._values[name] = value
        self.version += 1
        return SetResult.OK


# The table, in PARAM_VALUE's param_index order: name, MAVLink type, default, range, what it
# does. A default of None is the mission's (`_mission_defaults`), in ArduPilot's units.
_Row = tuple[str, int, float | None, float, float, str]

_AUTOPILOT: tuple[_Row, ...] = (
    ("SYSID_THISMAV", INT16, None, 1, 255,
     "this vehicle's system id; as on ArduPilot it takes effect at the next boot"),
    ("SYSID_MYGCS", INT16, 255, 1, 255,
     "system id of the ground station whose heartbeats count for the GCS failsafe"),
    ("ARMING_CHECK", INT32, 1, 0, 2**31 - 1,
     "pre-arm checks: 1 all, 0 none but the mandatory ones (position for GUIDED)"),
    ("WPNAV_SPEED", REAL32, None, 10, 2000, "cm/s, horizontal speed in GUIDED, RTL and LOITER"),
    ("WPNAV_ACCEL", REAL32, None, 50, 500, "cm/s/s, horizontal acceleration"),
    ("WPNAV_SPEED_UP", REAL32, None, 10, 1000, "cm/s, climb speed"),
    ("WPNAV_SPEED_DN", REAL32, None, 10, 500, "cm/s, descent speed"),
    ("WPNAV_ACCEL_Z", REAL32, 100, 50, 500, "cm/s/s, vertical acceleration"),
    ("RTL_ALT", INT32, None, 200, 300000,
     "cm above home RTL climbs to before returning, if lower"),
    ("RTL_ALT_FINAL", INT16, 0, 0, 1000, "cm above home RTL descends to at home; 0 = land"),
    ("RTL_CONE_SLOPE", REAL32, 3.0, 0, 10,
     "RTL climbs no higher than this times the distance home (< 0.5 disables)"),
    ("RTL_SPEED", INT16, 0, 0, 2000, "cm/s on the way home; 0 = WPNAV_SPEED"),
    ("RTL_LOIT_TIME", INT32, 5000, 0, 60000, "ms RTL hovers above home before landing"),
    ("LAND_SPEED", INT16, None, 30, 200, "cm/s descent in the final stage of a landing"),
    ("LAND_SPEED_HIGH", INT16, 0, 0, 2500, "cm/s descent above LAND_ALT_LOW; 0 = WPNAV_SPEED_DN"),
    ("LAND_ALT_LOW", INT16, 1000, 100, 10000,
     "cm above ground where a landing slows to LAND_SPEED"),
    ("FS_GCS_ENABLE", INT8, 0, 0, 7,
     "GCS failsafe: 0 off, 1 RTL, 3 SmartRTL or RTL, 4 SmartRTL or LAND, 5 LAND, "
     "6 auto DO_LAND_START or RTL, 7 BRAKE or LAND"),
    ("FS_GCS_TIMEOUT", REAL32, 5.0, 2, 120, "s without a GCS heartbeat before failsafe"),
    ("DISARM_DELAY", INT8, 10, 0, 127,
     "s after which an armed, landed vehicle disarms itself; 0 = never"),
    ("GUID_TIMEOUT", REAL32, 3.0, 0.1, 5,
     "s a GUIDED velocity target is flown without an update before the vehicle stops"),
    ("FENCE_ENABLE", INT8, 0, 0, 1, "geofence: 1 checks the fences of FENCE_TYPE"),
    ("FENCE_TYPE", INT8, 7, 0, 15,
     "fences checked (bits): 1 max altitude, 2 circle around home, 4 polygon fences "
     "(the uploaded inclusion and exclusion polygons and circles)"),
    ("FENCE_ACTION", INT8, 1, 0, 5,
     "on a breach: 0 report only, 1 RTL or LAND, 2 LAND, 3 SmartRTL or RTL or LAND, "
     "4 BRAKE or LAND, 5 SmartRTL or LAND (SmartRTL is not simulated)"),
    ("FENCE_ALT_MAX", REAL32, 100.0, 10, 1000, "m above home, the altitude fence"),
    ("FENCE_RADIUS", REAL32, 300.0, 30, 10000, "m from home, the circle fence"),
    ("FENCE_MARGIN", REAL32, 2.0, 1, 10,
     "m; ArduCopter's avoidance keeps this far inside (no avoidance here)"),
)

# The sensor's own parameters, after the autopilot's: read-only, every default the mission's.
_SENSOR: tuple[_Row, ...] = (
    ("SRCH_RADIUS", REAL32, None, 0, 1e9, "m, sensor radius R (mission sensor.radius)"),
    ("SRCH_TRIG_RAD", REAL32, None, 0, 1e9, "m from a cell centre within which a scan is taken"),
    ("SRCH_MIN_ALT", REAL32, None, 0, 1e9, "m above home below which the sensor does not scan"),
)


def _mission_defaults(mission: Mission, uav: Uav) -> dict[str, float]:
    """The defaults the mission sets (the table's None), converted to ArduPilot's units."""
    v = mission.vehicle
    descent = v.descent_rate if v.descent_rate is not None else v.climb_rate
    return {
        "SYSID_THISMAV": uav.sysid,
        "WPNAV_SPEED": round(v.speed * 100.0, 3),
        "WPNAV_ACCEL": round(v.accel * 100.0, 3),
        "WPNAV_SPEED_UP": round(v.climb_rate * 100.0, 3),
        "WPNAV_SPEED_DN": round(descent * 100.0, 3),
        "RTL_ALT": round(v.rtl_altitude * 100.0),
        "LAND_SPEED": round(v.land_speed * 100.0),
        "SRCH_RADIUS": mission.sensor.radius,
        "SRCH_TRIG_RAD": mission.trigger_radius,
        "SRCH_MIN_ALT": mission.scan_min_altitude,
    }


def vehicle_params(mission: Mission, uav: Uav) -> ParamStore:
    """The parameter set of one simulated vehicle of `mission`."""
    given = _mission_defaults(mission, uav)
    return ParamStore([
        ParamSpec(name=name, kind=kind, default=given[name] if default is None else default,
                  lo=lo, hi=hi, doc=doc, read_only=read_only)
        for rows, read_only in ((_AUTOPILOT, False), (_SENSOR, True))
        for name, kind, default, lo, hi, doc in rows
    ])
