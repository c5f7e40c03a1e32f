"""Mission files: frozen dataclasses and a loader whose errors name the file and the field.

A mission file is YAML. Every section and field is listed below with its default and why
that value; `missions/paper.yaml` spells each one out with a comment. Loading is all or
nothing: the file is parsed and checked in full before a `Mission` exists, and any problem
raises `MissionError("missions/x.yaml: truth.threats[2].radius: must be > 0")`.

Frames (see `swarm_common.grid`): the mission frame has its origin at the south-west corner
of the search area, x pointing east and y pointing north, in metres, as in the paper.
Cell (i, j) covers x in [i*c, (i+1)*c) and y in [j*c, (j+1)*c).

The `truth` section (targets and threats) is read only by the simulator and by scoring;
the planner works on `mission.without_truth()`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from swarm_common import SwarmError
from swarm_common.limits import (
    MAX_INT,
    MAX_MAGNITUDE,
    LimitError,
    budget_problem,
    load_yaml,
    read_bounded,
    short,
)

__all__ = [
    "METHODS",
    "METHOD_IDS",
    "EVENT_KINDS",
    "MISSIONS_DIR",
    "Acoapf",
    "Event",
    "Flight",
    "Grid",
    "Home",
    "Mission",
    "MissionError",
    "packaged_missions",
    "resolve_mission_path",
    "Origin",
    "Planner",
    "Sensor",
    "Sweep",
    "Target",
    "Threat",
    "Truth",
    "Uav",
    "VehicleModel",
    "check_budget",
    "dump_mission",
    "load_mission",
    "mission_from_dict",
    "mission_to_dict",
    "scaled",
]


class MissionError(SwarmError, ValueError):
    """A mission file (or mission dict) is malformed; the message names file and field."""


# Search methods a mission may name, with the number SEARCH_MISSION.method logs for each
# (append only: a log's number must keep its meaning).
METHOD_IDS = {
    "acoapf": 0, "lawnmower": 1, "random": 2,
    "lawnmower-lanes": 3, "lawnmower-replan": 4, "sweep": 5,
}
METHODS = tuple(METHOD_IDS)

# --------------------------------------------------------------------------- checks
# A check takes the value and returns None when it is fine, or the complaint.


def _gt(lo: float):
    return lambda v: None if v > lo else f"must be > {lo:g}"


def _ge(lo: float):
    return lambda v: None if v >= lo else f"must be >= {lo:g}"


def _between(lo: float, hi: float, *, open_lo: bool = False, open_hi: bool = False):
    def check(v):
        ok_lo = v > lo if open_lo else v >= lo
        ok_hi = v < hi if open_hi else v <= hi
        if ok_lo and ok_hi:
            return None
        left = "(" if open_lo else "["
        right = ")" if open_hi else "]"
        return f"must be in {left}{lo:g}, {hi:g}{right}"

    return check


def _one_of(*choices):
    return lambda v: None if v in choices else f"must be one of {', '.join(map(str, choices))}"


def _f(default, doc: str, check=None):
    """A field with a default, a one-line reason and an optional check."""
    return field(default=default, metadata={"doc": doc, "check": check})


def _req(doc: str, check=None):
    """A required field."""
    return field(metadata={"doc": doc, "check": check})


# --------------------------------------------------------------------------- sections


@dataclass(frozen=True, kw_only=True)
class Origin:
    """Geodetic position of the mission frame's origin: the south-west corner of the area."""

    lat: float = _f(-35.363262, "degrees; ArduPilot SITL's default home (CMAC), any place works",
                    _between(-85, 85))
    lon: float = _f(149.165237, "degrees", _between(-180, 180))
    alt: float = _f(584.0, "metres AMSL of the ground at the origin (CMAC)")


@dataclass(frozen=True, kw_only=True)
class Grid:
    """The search area as L x W square cells."""

    cols: int = _req("L, cells along x (east)", _ge(1))
    rows: int = _req("W, cells along y (north)", _ge(1))
    cell_size: float = _req("metres; one decision step moves one cell", _gt(0))


@dataclass(frozen=True, kw_only=True)
class Sensor:
    """The search sensor: every cell whose centre is within `radius` of the scan cell's centre
    reports a detection with probability p_detect if it holds a target, p_false if not."""

    radius: float = _req("R, metres", _gt(0))
    p_detect: float = _req("P_D", _between(0, 1, open_lo=True, open_hi=True))
    p_false: float = _req("P_F", _between(0, 1, open_lo=True, open_hi=True))
    trigger_radius: float | None = _f(None, "metres from a cell centre at which the scan is taken; "
                               "default a tenth of a cell, well inside the cell",
                               _gt(0))
    min_altitude: float | None = _f(None, "metres above launch below which the sensor does not "
                                    "scan; default 90% of the search altitude, so the launch "
                                    "scan is taken once the climb is done", _gt(0))


@dataclass(frozen=True, kw_only=True)
class Home:
    """Where a vehicle really stands at launch (geodetic)."""

    lat: float = _req("degrees", _between(-85, 85))
    lon: float = _req("degrees", _between(-180, 180))
    alt: float | None = _f(None, "metres AMSL of the ground there; default the origin's")


@dataclass(frozen=True, kw_only=True)
class Uav:
    """One UAV: its system id, launch cell and initial heading, and where it stands."""

    sysid: int = _req("MAVLink system id", _between(1, 250))
    cell: tuple[int, int] = _req("launch cell (i east, j north)")
    heading: float = _f(0.0, "degrees clockwise from north; the first move is within "
                        "theta_max of it", _between(0, 360, open_hi=True))
    home: Home | None = _f(None, "where the vehicle stands, anywhere inside its launch cell: "
                           "the launch scan is taken there (after the climb, no flight to the "
                           "cell centre first) and vehicle-sim / gcs-planner sitl start it "
                           "there; default the launch cell's centre")


@dataclass(frozen=True, kw_only=True)
class Flight:
    """How the planner flies the search."""

    altitude: float = _f(100.0, "metres above the launch point; every vehicle searches at it",
                         _gt(0))


@dataclass(frozen=True, kw_only=True)
class VehicleModel:
    """The simulator's kinematic multicopter (also what the planner assumes for timeouts)."""

    speed: float = _f(15.0, "m/s maximum horizontal speed (ArduCopter WPNAV_SPEED range)", _gt(0))
    accel: float = _f(2.5, "m/s^2 horizontal acceleration (WPNAV_ACCEL 250 cm/s/s)", _gt(0))
    climb_rate: float = _f(2.5, "m/s climb and descent (WPNAV_SPEED_UP 250 cm/s)", _gt(0))
    ekf_ready_s: float = _f(5.0, "seconds after boot before the EKF reports a good position "
                            "and arming is allowed, as on a real vehicle", _ge(0))
    descent_rate: float | None = _f(None, "m/s descent in GUIDED and RTL (WPNAV_SPEED_DN); "
                                    "default climb_rate, so climb and descent match as before",
                                    _gt(0))
    rtl_altitude: float = _f(15.0, "metres above home that RTL climbs to first when lower "
                             "(RTL_ALT 1500 cm, ArduCopter's default)", _between(2, 3000))
    ekf_origin: str = _f("launch", "where each vehicle's EKF origin (its LOCAL_POSITION_NED "
                         "zero) is: 'launch', its own launch point as after a normal boot, or "
                         "'mission', the mission origin for every vehicle (as if set with "
                         "SET_GPS_GLOBAL_ORIGIN)", _one_of("launch", "mission"))
    arm_ready_s: float | None = _f(None, "seconds after boot before the pre-arm checks pass "
                                   "(ArduCopter SITL: ~43 s, its EKF origin at ~20 s); "
                                   "default ekf_ready_s", _ge(0))
    land_speed: float = _f(0.5, "m/s descent for the last LAND_ALT_LOW (10 m) of a landing "
                           "(LAND_SPEED 50 cm/s, ArduCopter's default)", _between(0.3, 2))


@dataclass(frozen=True, kw_only=True)
class Acoapf:
    """ACOAPF parameters. The paper's Section 3 gives theta_max, the pheromone constants,
    alpha, beta and N_T; everything else is our reading, documented per field."""

    theta_max: float = _f(45.0, "degrees, maximum turn per step (paper)", _between(0, 180))
    # Target probability map (Eq. 5-6)
    prior: float = _f(0.5, "TPM prior: no information either way (paper silent)",
                      _between(0, 1, open_lo=True, open_hi=True))
    tau: float = _f(1.0, "Eq. 6 attenuation, read as per-step retention: unseen cells relax "
                    "towards the prior by this factor in log-odds (1 = never forget, since "
                    "our targets do not move; the paper's decay towards 0 would invent "
                    "'no target' evidence)", _between(0, 1))
    confirm_threshold: float = _f(0.9999, "probability at which a cell is declared a target, "
                                  "for good: 0.9999 needs five more detections than misses. "
                                  "A cell without a target gets there with odds (P_F/P_D)^5 "
                                  "= 1/59049 however often it is looked at, so a mission over "
                                  "~8000 cells confirms < 0.2 false targets; 0.99 (net +3) "
                                  "confirmed ~15 a mission",
                                  _between(0, 1, open_lo=True, open_hi=True))
    # Pheromone (Eq. 9-12)
    pheromone_initial: float = _f(10.0, "initial pheromone on every cell (paper silent)", _gt(0))
    pheromone_min: float = _f(0.1, "lower bound, keeps tau^alpha > 0", _gt(0))
    pheromone_max: float = _f(10.0, "upper bound; without one the global update changes no "
                              "argmax", _gt(0))
    local_decrement: float = _f(0.8, "delta-tau_l0, Eq. 11 (paper)", _ge(0))
    global_increment: float = _f(80.0, "delta-tau_g0, Eq. 12 (paper)", _ge(0))
    uncertainty: float = _f(0.02, "F, environment uncertainty of Eq. 12 (paper)",
                            _between(0, 1, open_lo=True, open_hi=True))
    global_interval: int = _f(10, "steps between global updates (paper silent; 10 = N_T)",
                              _ge(1))
    alpha: float = _f(1.0, "pheromone exponent (paper)", _ge(0))
    beta: float = _f(3.0, "heuristic exponent (paper)", _ge(0))
    n_t: int = _f(10, "N_T: steps without own coverage gain before escaping to the nearest "
                  "unsearched cell (paper)", _ge(1))
    omega: float = _f(0.0, "weight of the target gain against the coverage gain in eta "
                      "(Eq. 3); 0 = coverage only, as Section 2.3 says eta is coverage",
                      _between(0, 1))
    eta_floor: float = _f(0.01, "added to eta so that a fully searched neighbourhood still "
                          "ranks by pheromone", _gt(0))
    # Potential field (Eq. 7-8, 13)
    d_t: float = _f(3000.0, "metres: a target-like cell closer than this triggers the "
                    "deterministic rule (paper silent; R, the sensor radius)", _gt(0))
    k_a: float = _f(1.0, "attraction gain; force = k_a * (p - prior) / (1 - prior)", _ge(0))
    k_r: float = _f(3.0, "repulsion gain of Eq. 8, distances in cells: with the threshold "
                    "below, the deterministic rule takes over within ~2 cells of the margin",
                    _ge(0))
    d_0: float = _f(500.0, "metres: safety margin around a threat's edge; no path comes closer "
                    "(half a cell)", _ge(0))
    d_m: float = _f(3000.0, "metres: influence range of the repulsion, from the threat's edge "
                    "(R: a threat is felt as soon as it is seen)", _gt(0))
    force_threshold: float = _f(0.9, "potential force above which the deterministic rule is "
                                "used (abstract's trigger): attraction from p > 0.95, i.e. "
                                "two more detections than misses, so a single false alarm "
                                "(p = 0.9) does not pull a UAV off its search", _ge(0))
    # Cooperation and constraints
    d_min: float = _f(500.0, "metres: minimum separation between any two UAVs' paths "
                      "(Eq. 4, G_c; half a cell)", _ge(0))
    comm_range: float = _f(20000.0, "metres: neighbours within this range share information "
                           "(paper silent; a long-range mesh radio)", _gt(0))
    share: str = _f("observations", "what neighbours share: 'positions' (Eq. 11 only) or "
                    "'observations' (positions, claims, scans and threats)",
                    _one_of("positions", "observations"))


@dataclass(frozen=True, kw_only=True)
class Sweep:
    """Parameters of the "sweep" search method (`gcs_planner/methods/sweep.py`): ACOAPF's online
    ant with look-ahead, a divided area and confirm-or-dismiss revisits."""

    horizon: int = _f(5, "moves looked ahead per decision (every turn-limited path of this "
                      "length is scored; shortened for turn limits above 45 degrees)",
                      _between(1, 8))
    discount: float = _f(0.9, "weight of each further move's looks against the previous "
                         "move's", _between(0, 1, open_lo=True))
    target_weight: float = _f(3.0, "value of a look at a cell sure to hold an unconfirmed "
                              "target, in new cells (a new cell is worth 1)", _ge(0))
    target_density: float = _f(0.01, "prior probability of a target per cell under which "
                               "evidence is weighed for revisits (the map itself keeps its "
                               "prior): one false alarm is worth little, net +2 detections "
                               "more than new ground", _between(0, 1, open_lo=True,
                                                                open_hi=True))
    outside_weight: float = _f(0.1, "value of looks outside the UAV's own strip, against "
                               "inside", _between(0, 1))
    lane_margin: int = _f(0, "cells between the strip's edges and the two lanes its "
                          "zig-zag bounces between (0: on the edges; measured best on the "
                          "paper's map against 1 and 2)", _ge(0))
    lane_group: int = _f(0, "strips per group whose zig-zags fly one diagonal swath apart, "
                         "so that the strips' slack (strip width less the swath) makes one "
                         "wide gap per group, quick to fill later, instead of a thin one per "
                         "strip; 0: automatic (groups whose gaps are about half a swath "
                         "wide, when the slack is under half a swath), 1: no groups",
                         _ge(0))
    guided_passes: int = _f(1, "zig-zag passes along the strip before the UAV goes where "
                            "the value of looks is (gaps, suspicious cells)", _ge(0))
    lane_reach: int = _f(1, "a waypoint counts as reached this many cells from its lane",
                         _ge(0))
    goal_gain: float = _f(2.0, "below this value within the horizon the UAV heads for the "
                          "nearest valuable cell instead", _gt(0))


@dataclass(frozen=True, kw_only=True)
class Planner:
    """Ground-station behaviour (timeouts and tolerances of the live run)."""

    arrive_radius: float | None = _f(
        None, "metres from the target cell's centre counted as arrived; default a fifth of a "
        "cell", _gt(0))
    round_timeout_s: float | None = _f(
        None, "seconds a decision round waits for the slowest vehicle before the others go "
        "on; default 4x a diagonal step's flight time", _gt(0))
    heartbeat_timeout_s: float = _f(5.0, "seconds without heartbeat before a vehicle is lost",
                                    _gt(0))
    startup_timeout_s: float = _f(120.0, "seconds to wait for every vehicle to connect and "
                                  "take off before the search starts without the missing ones",
                                  _gt(0))
    coverage_goal: float | None = _f(None, "end the search early once this fraction of the "
                                     "area is covered (default: fly every step)",
                                     _between(0, 1, open_lo=True))
    command_timeout_s: float = _f(3.0, "seconds to wait for a COMMAND_ACK before retrying",
                                  _gt(0))
    command_retries: int = _f(5, "retries of a command before the step is given up", _ge(0))
    end_action: str = _f("RTL", "what every vehicle does when the search ends",
                         _one_of("RTL", "LAND"))
    interrupt_action: str = _f("RTL", "safe mode on Ctrl-C", _one_of("RTL", "LOITER"))
    upload_fence: bool = _f(True, "upload the search area (inclusion polygon) and every threat "
                            "learned (exclusion circles) as each vehicle's geofence, so "
                            "ground stations draw the plan and ArduCopter's fence and path "
                            "planner can use it (enabling the fence stays the operator's)")
    scan_retries: int = _f(3, "scan triggers (MAV_CMD_DO_DIGICAM_CONTROL) sent for a scan that "
                           "does not come before the UAV decides without it (a payload that "
                           "accepts and brings nothing must not stall the search)", _ge(0))
    gcs_failsafe: bool = _f(True, "before arming, read FS_GCS_ENABLE and set it to 1 (RTL) "
                            "when it is 0 (ArduCopter's default), so a ground station that "
                            "dies leaves every vehicle flying home")
    gcs_timeout_s: float | None = _f(
        None, "with gcs_failsafe: raise each vehicle's FS_GCS_TIMEOUT to at least this many "
        "seconds (ArduCopter's range 2 .. 120), the time a planner may be down and restarted "
        "with --resume before the vehicles fly home; default: the vehicle's own (5 s), "
        "raised to three wall seconds when sped up", _between(2, 120))


@dataclass(frozen=True, kw_only=True)
class Target:
    x: float = _req("metres east of the origin")
    y: float = _req("metres north of the origin")


@dataclass(frozen=True, kw_only=True)
class Threat:
    x: float = _req("metres east of the origin")
    y: float = _req("metres north of the origin")
    radius: float = _req("metres", _gt(0))


@dataclass(frozen=True, kw_only=True)
class Truth:
    """Ground truth: read by the simulator and by scoring, never by the planner."""

    targets: tuple[Target, ...] = _f((), "target positions")
    threats: tuple[Threat, ...] = _f((), "threat discs")
    lethal: bool = _f(False, "entering a threat destroys the vehicle (it falls silent)")


EVENT_KINDS = ("lost", "target", "threat", "blackout")


@dataclass(frozen=True, kw_only=True)
class Event:
    """A scenario event at a decision step (the `events:` list of a mission file).

    - `lost`: the UAVs in `uavs` drop out on their way to step `step`'s cell (they never reach
      it): the vehicle falls silent, its agent decides nothing more.
    - `target` / `threat`: a pop-up target at (x, y), or a threat disc of `radius` there,
      part of the ground truth from step `step` on (scans from that step see it).
    - `blackout`: the UAVs in `uavs` can neither send to nor hear from any other UAV's agent
      for the steps `step` .. `until` - 1.
    """

    step: int = _req("decision step at which the event happens", _ge(0))
    kind: str = _req("what happens: " + ", ".join(EVENT_KINDS), _one_of(*EVENT_KINDS))
    uavs: tuple[int, ...] = _f((), "system ids concerned (lost, blackout)")
    x: float | None = _f(None, "metres east of the origin (target, threat)")
    y: float | None = _f(None, "metres north of the origin (target, threat)")
    radius: float | None = _f(None, "metres (threat)", _gt(0))
    until: int | None = _f(None, "blackout: the first step with communication back", _ge(1))

    @property
    def truth(self) -> bool:
        """A pop-up target or threat: ground truth, which the planner never sees."""
        return self.kind in ("target", "threat")


# which of an event's optional fields each kind needs (the others must be left out)
_EVENT_FIELDS = {"lost": ("uavs",), "target": ("x", "y"), "threat": ("x", "y", "radius"),
                 "blackout": ("uavs", "until")}


@dataclass(frozen=True, kw_only=True)
class Mission:
    name: str = _f("", "a label for logs and figures; default the file's stem")
    origin: Origin = _f(None, "geodetic origin")
    grid: Grid = _req("the search area")
    sensor: Sensor = _req("the search sensor")
    uavs: tuple[Uav, ...] = _req("the UAVs; or {count: N} to spread N along the south edge")
    flight: Flight = _f(None, "search altitude")
    vehicle: VehicleModel = _f(None, "the simulated airframe")
    acoapf: Acoapf = _f(None, "algorithm parameters")
    sweep: Sweep = _f(None, "parameters of the 'sweep' method")
    planner: Planner = _f(None, "ground-station timeouts")
    steps: int = _f(200, "decision steps of the search (paper: 200)", _ge(1))
    case: int = _f(2, "1: no eta and no N_T rule; 2: full ACOAPF (Section 3)", _one_of(1, 2))
    method: str = _f("sweep", "search method every UAV's agent runs: 'sweep' (ours, "
                     "gcs_planner/methods/sweep.py), 'acoapf' (the paper's rules, Case 1 or 2 by "
                     "`case`) or a baseline ('lawnmower', 'random', 'lawnmower-lanes', "
                     "'lawnmower-replan')",
                     _one_of(*METHODS))
    truth: Truth | None = _f(None, "ground truth; absent in a planner-only mission")
    events: tuple[Event, ...] = _f((), "scenario events: UAVs lost, pop-up targets and "
                                   "threats, communication blackouts (see `Event`)")

    # ------------------------------------------------------------------ helpers
    def without_truth(self) -> Mission:
        """The mission as the planner knows it: no truth, no pop-up targets or threats."""
        return dataclasses.replace(self, truth=None,
                                   events=tuple(e for e in self.events if not e.truth))

    @property
    def trigger_radius(self) -> float:
        return self.sensor.trigger_radius or self.grid.cell_size / 10.0

    @property
    def scan_min_altitude(self) -> float:
        return self.sensor.min_altitude or 0.9 * self.flight.altitude

    @property
    def arrive_radius(self) -> float:
        return self.planner.arrive_radius or self.grid.cell_size / 5.0

    @property
    def round_timeout_s(self) -> float:
        if self.planner.round_timeout_s:
            return self.planner.round_timeout_s
        return 4.0 * (math.sqrt(2.0) * self.grid.cell_size / self.vehicle.speed + 10.0)

    def fingerprint(self) -> int:
        """A 32-bit hash of what the decisions depend on (grid, origin, sensor, UAVs, ACOAPF
        parameters, steps, case), to tie a log to its mission; not the truth, the simulated
        airframe or the ground station's timeouts."""
        data = mission_to_dict(self)
        keep = ("origin", "grid", "sensor", "uavs", "acoapf", "steps", "case")
        text_data = {k: data[k] for k in keep}
        if self.method != "acoapf":  # logs of the paper's rules keep their fingerprint
            text_data["method"] = self.method
        blackouts = [e for e in data.get("events", ()) if e["kind"] == "blackout"]
        if blackouts:  # what the agents share depends on them; missions without keep theirs
            text_data["events"] = blackouts
        if self.method == "sweep":
            text_data["sweep"] = data["sweep"]
        text = yaml.safe_dump(text_data, sort_keys=True)
        return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little")


_DEFAULT_SECTIONS = {
    "origin": Origin,
    "flight": Flight,
    "vehicle": VehicleModel,
    "acoapf": Acoapf,
    "sweep": Sweep,
    "planner": Planner,
}


# --------------------------------------------------------------------------- loading


class _Fail(Exception):
    def __init__(self, path: str, message: str):
        super().__init__(f"{path}: {message}" if path else message)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _number(value: Any, path: str, kind: type) -> Any:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _Fail(path, f"must be {'an integer' if kind is int else 'a number'}, "
                    f"got {type(value).__name__} {short(value)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise _Fail(path, f"must be finite, got {value!r}")
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise _Fail(path, f"must be an integer, got {value!r}")
        if abs(value) > MAX_INT:
            raise _Fail(path, f"must be at most 2^53 in magnitude, got {short(value)}")
        return int(value)
    if abs(value) > MAX_MAGNITUDE:
        raise _Fail(path, f"must be at most {MAX_MAGNITUDE:g} in magnitude, got {short(value)}")
    return float(value)


def _convert(tp: Any, value: Any, path: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(args[0], value, path)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, path)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise _Fail(path, f"must be a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise _Fail(path, f"must be a list of {len(args)} values, got {len(value)}")
        pairs = enumerate(zip(args, value, strict=True))
        return tuple(_convert(a, v, f"{path}[{i}]") for i, (a, v) in pairs)
    if tp is bool:
        if not isinstance(value, bool):
            raise _Fail(path, f"must be true or false, got {short(value)}")
        return value
    if tp in (int, float):
        return _number(value, path, tp)
    if tp is str:
        if not isinstance(value, str):
            raise _Fail(path, f"must be a string, got {type(value).__name__}")
        return value
    raise TypeError(f"mission schema has an unsupported type {tp!r} at {path}")


def _build(cls: type, data: Any, path: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise _Fail(path, f"must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(map(str, data)) - names)
    if unknown:
        raise _Fail(_join(path, unknown[0][:40] + ('...' if len(unknown[0]) > 40 else '')),
                    f"unknown field (known: {', '.join(sorted(names))})")
    values = {}
    for f in dataclasses.fields(cls):
        fpath = _join(path, f.name)
        if f.name in data:
            value = _convert(hints[f.name], data[f.name], fpath)
        elif f.default is dataclasses.MISSING:
            raise _Fail(fpath, "missing")
        else:
            value = f.default
        check = f.metadata.get("check")
        if check is not None and value is not None:
            problem = check(value)
            if problem:
                raise _Fail(fpath, f"{problem}, got {short(value)}")
        values[f.name] = value
    return cls(**values)


def _default_uavs(count: int, grid: Grid) -> list[dict]:
    """N UAVs spread evenly along the southern edge, heading north, system ids 1..N.

    The paper does not give its start points; a launch line along one edge is what a field
    team would lay out, and it starts every UAV on unsearched ground.
    """
    return [
        {"sysid": k + 1, "cell": [int((k + 0.5) * grid.cols / count), 0], "heading": 0.0}
        for k in range(count)
    ]


def _check_mission(m: Mission) -> None:
    g = m.grid
    width, height = g.cols * g.cell_size, g.rows * g.cell_size
    seen: dict[int, int] = {}
    cells: dict[tuple[int, int], int] = {}
    for k, u in enumerate(m.uavs):
        if u.sysid in seen:
            raise _Fail(f"uavs[{k}].sysid", f"{u.sysid} is already used by uavs[{seen[u.sysid]}]")
        seen[u.sysid] = k
        i, j = u.cell
        if not (0 <= i < g.cols and 0 <= j < g.rows):
            raise _Fail(f"uavs[{k}].cell",
                        f"{list(u.cell)} is outside the {g.cols} x {g.rows} grid")
        if u.cell in cells:
            raise _Fail(f"uavs[{k}].cell",
                        f"{list(u.cell)} is already taken by uavs[{cells[u.cell]}]")
        cells[u.cell] = k
        if u.home is not None:
            from swarm_common.geo import LatLon, latlon_to_ne

            north, east = latlon_to_ne(LatLon(m.origin.lat, m.origin.lon),
                                       LatLon(u.home.lat, u.home.lon))
            at = [math.floor(east / g.cell_size), math.floor(north / g.cell_size)]
            if at != list(u.cell):
                raise _Fail(f"uavs[{k}].home", f"({u.home.lat:g}, {u.home.lon:g}) lies in cell "
                            f"{at}, not in the launch cell {list(u.cell)}")
    if not m.uavs:
        raise _Fail("uavs", "must list at least one UAV")
    a = m.acoapf
    if a.pheromone_min > a.pheromone_max:
        raise _Fail("acoapf.pheromone_min", f"must be <= pheromone_max ({a.pheromone_max:g})")
    if not a.pheromone_min <= a.pheromone_initial <= a.pheromone_max:
        raise _Fail("acoapf.pheromone_initial", "must lie within [pheromone_min, pheromone_max]")
    if a.d_0 >= a.d_m:
        raise _Fail("acoapf.d_0", f"must be < d_m ({a.d_m:g})")
    if m.sensor.p_false >= m.sensor.p_detect:
        raise _Fail("sensor.p_false", f"must be < p_detect ({m.sensor.p_detect:g})")
    if m.truth is not None:
        for kind, items in (("targets", m.truth.targets), ("threats", m.truth.threats)):
            for k, t in enumerate(items):
                for axis, v, limit in (("x", t.x, width), ("y", t.y, height)):
                    if not 0 <= v < limit:
                        raise _Fail(f"truth.{kind}[{k}].{axis}",
                                    f"{v:g} is outside the area [0, {limit:g})")


def _check_events(m: Mission) -> None:
    g = m.grid
    limits = {"x": g.cols * g.cell_size, "y": g.rows * g.cell_size}
    sysids = {u.sysid for u in m.uavs}
    lost: dict[int, int] = {}
    for k, e in enumerate(m.events):
        path = f"events[{k}]"
        need = _EVENT_FIELDS[e.kind]
        for name in ("uavs", "x", "y", "radius", "until"):
            value = getattr(e, name)
            given = value != () if name == "uavs" else value is not None
            if name in need and not given:
                raise _Fail(f"{path}.{name}", f"missing (a {e.kind} event needs "
                            f"{', '.join(need)})")
            if name not in need and given:
                raise _Fail(f"{path}.{name}", f"not used by a {e.kind} event (it takes "
                            f"{', '.join(need)})")
        if e.step > m.steps:
            raise _Fail(f"{path}.step", f"must be <= steps ({m.steps}), got {e.step}")
        if e.kind == "lost" and e.step < 1:
            raise _Fail(f"{path}.step", "must be >= 1 (step 0 is the launch scan), got 0")
        for n, s in enumerate(e.uavs):
            if s not in sysids:
                raise _Fail(f"{path}.uavs[{n}]", f"no UAV has system id {s}")
            if e.kind == "lost":
                if s in lost:
                    raise _Fail(f"{path}.uavs[{n}]", f"UAV {s} is already lost by "
                                f"events[{lost[s]}]")
                lost[s] = k
        if e.until is not None and e.until <= e.step:
            raise _Fail(f"{path}.until", f"must be > step ({e.step}), got {e.until}")
        for axis in ("x", "y"):
            v = getattr(e, axis)
            if v is not None and not 0 <= v < limits[axis]:
                raise _Fail(f"{path}.{axis}", f"{v:g} is outside the area [0, {limits[axis]:g})")


def mission_from_dict(data: Any, source: str = "<mission>") -> Mission:
    """Build and validate a Mission from plain data; errors are prefixed with `source`."""
    try:
        if not isinstance(data, dict):
            raise _Fail("", f"must be a mapping at the top level, got {type(data).__name__}")
        data = dict(data)
        grid = _build(Grid, data.get("grid"), "grid") if "grid" in data else None
        uavs = data.get("uavs")
        if isinstance(uavs, dict):
            extra = sorted(set(uavs) - {"count"})
            if extra:
                raise _Fail(f"uavs.{extra[0]}", "unknown field (a UAV list, or {count: N})")
            count = _number(uavs.get("count"), "uavs.count", int) if "count" in uavs else None
            if count is None:
                raise _Fail("uavs.count", "missing")
            if count < 1 or count > 250:
                raise _Fail("uavs.count", f"must be in [1, 250], got {count}")
            if grid is None:
                raise _Fail("grid", "missing")
            data["uavs"] = _default_uavs(count, grid)
        for key in _DEFAULT_SECTIONS:
            if data.get(key) is None:
                data[key] = {}
        mission = _build(Mission, data, "")
        if not mission.name:
            mission = dataclasses.replace(mission, name=Path(source).stem)
        _check_mission(mission)
        _check_events(mission)
        check_budget(mission, source)
        return mission
    except _Fail as exc:
        raise MissionError(f"{source}: {exc}") from None


MISSIONS_DIR = Path(__file__).with_name("missions")
"""The missions shipped inside the package (`missions/` at the top of the repository is a
link to this folder, so the paths in the README work from a checkout too)."""


def packaged_missions() -> dict[str, Path]:
    """The shipped missions by name (the file's stem): {"paper": .../paper.yaml, ...}."""
    return {p.stem: p for p in sorted(MISSIONS_DIR.glob("*.yaml"))}


def resolve_mission_path(path: str | Path) -> Path:
    """`path` if it exists; else the shipped mission it names.

    A shipped mission is named by its stem (`paper`), its file name (`paper.yaml`) or the
    repository path the README uses (`missions/paper.yaml`), so those work from any folder.
    Anything else comes back unchanged (and then fails to load, naming the path)."""
    path = Path(path)
    if path.exists():
        return path
    if path.parent in (Path("."), Path("missions")):
        stem = path.name[:-5] if path.name.endswith(".yaml") else path.name
        shipped = packaged_missions().get(stem)
        if shipped is not None and path.suffix in ("", ".yaml"):
            return shipped
    return path


def check_budget(mission: Mission, source: str = "<mission>") -> None:
    """MissionError if the mission is beyond this machine's memory or the time budget
    (`swarm_common.limits`): call again after overriding steps, grid or UAVs."""
    g = mission.grid
    problem = budget_problem(cols=g.cols, rows=g.rows, cell_size=g.cell_size,
                             radius=mission.sensor.radius, d_t=mission.acoapf.d_t,
                             uavs=len(mission.uavs), steps=mission.steps)
    if problem is not None:
        raise MissionError(f"{source}: {problem[0]}: {problem[1]}")


def load_mission(path: str | Path) -> Mission:
    """Read a mission file (or a shipped one by name, see `resolve_mission_path`).

    Raises MissionError naming the file and the field. The file is untrusted: its size,
    nesting, alias expansion and numbers are bounded (`swarm_common.limits`), so any file
    fails fast with one line, never a traceback."""
    path = resolve_mission_path(path)
    try:
        data = load_yaml(read_bounded(path))
    except OSError as exc:
        raise MissionError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except LimitError as exc:
        raise MissionError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        first = (str(getattr(exc, "problem", None) or exc).splitlines() or [""])[0]
        raise MissionError(f"{path}: {where}not valid YAML: {first[:120]}") from None
    except RecursionError:
        raise MissionError(f"{path}: nested too deeply") from None
    return mission_from_dict(data, str(path))


# --------------------------------------------------------------------------- writing


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def mission_to_dict(mission: Mission) -> dict:
    """Plain data that `mission_from_dict` turns back into an equal Mission."""
    data = _plain(mission)
    if data["truth"] is None:
        del data["truth"]
    if data["events"]:  # only the fields each event uses
        data["events"] = [{k: v for k, v in e.items() if v is not None and v != []}
                          for e in data["events"]]
    else:
        del data["events"]
    return data


def dump_mission(mission: Mission, path: str | Path) -> None:
    """Write the mission exactly as it will be flown (every default made explicit)."""
    text = "# written by acoapf-swarm: the exact mission flown\n" + yaml.safe_dump(
        mission_to_dict(mission), sort_keys=False)
    Path(path).write_text(text, encoding="utf-8")


# --------------------------------------------------------------------------- scaling

_LENGTHS = {
    Grid: ("cell_size",),
    Sensor: ("radius", "trigger_radius"),
    Acoapf: ("d_t", "d_0", "d_m", "d_min", "comm_range"),
    Planner: ("arrive_radius",),
    Target: ("x", "y"),
    Threat: ("x", "y", "radius"),
    Event: ("x", "y", "radius"),
}


def scaled(mission: Mission, factor: float) -> Mission:
    """The same mission with every horizontal length multiplied by `factor`.

    In cell units nothing changes, so the search makes the same decisions; what changes is
    how long each step takes to fly. Altitude, speeds and timeouts are left alone.
    """
    if not factor > 0:
        raise MissionError(f"scale factor must be > 0, got {factor!r}")

    def walk(value: Any) -> Any:
        if dataclasses.is_dataclass(value):
            changes = {}
            for f in dataclasses.fields(value):
                v = getattr(value, f.name)
                if f.name in _LENGTHS.get(type(value), ()) and v is not None:
                    changes[f.name] = v * factor
                elif dataclasses.is_dataclass(v) or isinstance(v, tuple):
                    changes[f.name] = walk(v)
            return dataclasses.replace(value, **changes)
        if isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
            return tuple(walk(v) for v in value)
        return value

    return walk(mission)
