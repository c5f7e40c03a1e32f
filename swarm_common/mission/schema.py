"""The mission's sections as frozen, keyword-only dataclasses, and `MissionError`.

Every field has its default, the reason for that value and a check
(`swarm_common.mission.fields`); `swarm_common.mission.load` builds these from a file and
runs the checks, so a `Mission` that exists is valid. The search methods' own sections
(`acoapf:`, `sweep:`) are in `swarm_common.mission.methods`.

Frames (see `swarm_common.grid`): the mission frame has its origin at the south-west corner
of the search area, x pointing east and y pointing north, in metres, as in the paper.
Cell (i, j) covers x in [i*c, (i+1)*c) and y in [j*c, (j+1)*c).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass

import yaml

from swarm_common import SwarmError
from swarm_common.mission.dump import mission_to_dict
from swarm_common.mission.fields import between, ge, gt, one_of, opt, req
from swarm_common.mission.methods import METHODS, Acoapf, Sweep

__all__ = ["DEFAULT_SECTIONS", "EVENT_FIELDS", "EVENT_KINDS", "Event", "Flight", "Grid", "Home",
           "Mission", "MissionError", "Origin", "Planner", "Sensor", "Target", "Threat", "Truth",
           "Uav", "VehicleModel"]


class MissionError(SwarmError, ValueError):
    """A mission file (or mission dict) is malformed; the message names file and field."""


@dataclass(frozen=True, kw_only=True)
class Origin:
    """Geodetic position of the mission frame's origin: the south-west corner of the area."""

    lat: float = opt(-35.363262, "degrees; ArduPilot SITL's default home (CMAC), any place works",
                     between(-85, 85))
    lon: float = opt(149.165237, "degrees", between(-180, 180))
    alt: float = opt(584.0, "metres AMSL of the ground at the origin (CMAC)")


@dataclass(frozen=True, kw_only=True)
class Grid:
    """The search area as L x W square cells."""

    cols: int = req("L, cells along x (east)", ge(1))
    rows: int = req("W, cells along y (north)", ge(1))
    cell_size: float = req("metres; one decision step moves one cell", gt(0))


@dataclass(frozen=True, kw_only=True)
class Sensor:
    """The search sensor: every cell whose centre is within `radius` of the scan cell's centre
    reports a detection with probability p_detect if it holds a target, p_false if not."""

    radius: float = req("R, metres", gt(0))
    p_detect: float = req("P_D", between(0, 1, open_lo=True, open_hi=True))
    p_false: float = req("P_F", between(0, 1, open_lo=True, open_hi=True))
    trigger_radius: float | None = opt(None, "metres from a cell centre at which the scan is "
                                       "taken; default a tenth of a cell, well inside the cell",
                                       gt(0))
    min_altitude: float | None = opt(None, "metres above launch below which the sensor does not "
                                     "scan; default 90% of the search altitude, so the launch "
                                     "scan is taken once the climb is done", gt(0))


@dataclass(frozen=True, kw_only=True)
class Home:
    """Where a vehicle really stands at launch (geodetic)."""

    lat: float = req("degrees", between(-85, 85))
    lon: float = req("degrees", between(-180, 180))
    alt: float | None = opt(None, "metres AMSL of the ground there; default the origin's")


@dataclass(frozen=True, kw_only=True)
class Uav:
    """One UAV: its system id, launch cell and initial heading, and where it stands."""

    sysid: int = req("MAVLink system id", between(1, 250))
    cell: tuple[int, int] = req("launch cell (i east, j north)")
    heading: float = opt(0.0, "degrees clockwise from north; the first move is within "
                         "theta_max of it", between(0, 360, open_hi=True))
    home: Home | None = opt(None, "where the vehicle stands, anywhere inside its launch cell: "
                            "the launch scan is taken there (after the climb, no flight to the "
                            "cell centre first) and vehicle-sim / gcs-planner sitl start it "
                            "there; default the launch cell's centre")


@dataclass(frozen=True, kw_only=True)
class Flight:
    """How the planner flies the search."""

    altitude: float = opt(100.0, "metres above the launch point; every vehicle searches at it",
                          gt(0))


@dataclass(frozen=True, kw_only=True)
class VehicleModel:
    """The simulator's kinematic multicopter (also what the planner assumes for timeouts)."""

    speed: float = opt(15.0, "m/s maximum horizontal speed (ArduCopter WPNAV_SPEED range)", gt(0))
    accel: float = opt(2.5, "m/s^2 horizontal acceleration (WPNAV_ACCEL 250 cm/s/s)", gt(0))
    climb_rate: float = opt(2.5, "m/s climb and descent (WPNAV_SPEED_UP 250 cm/s)", gt(0))
    ekf_ready_s: float = opt(5.0, "seconds after boot before the EKF reports a good position "
                             "and arming is allowed, as on a real vehicle", ge(0))
    descent_rate: float | None = opt(None, "m/s descent in GUIDED and RTL (WPNAV_SPEED_DN); "
                                     "default climb_rate, so climb and descent match as before",
                                     gt(0))
    rtl_altitude: float = opt(15.0, "metres above home that RTL climbs to first when lower "
                              "(RTL_ALT 1500 cm, ArduCopter's default)", between(2, 3000))
    ekf_origin: str = opt("launch", "where each vehicle's EKF origin (its LOCAL_POSITION_NED "
                          "zero) is: 'launch', its own launch point as after a normal boot, or "
                          "'mission', the mission origin for every vehicle (as if set with "
                          "SET_GPS_GLOBAL_ORIGIN)", one_of("launch", "mission"))
    arm_ready_s: float | None = opt(None, "seconds after boot before the pre-arm checks pass "
                                    "(ArduCopter SITL: ~43 s, its EKF origin at ~20 s); "
                                    "default ekf_ready_s", ge(0))
    land_speed: float = opt(0.5, "m/s descent for the last LAND_ALT_LOW (10 m) of a landing "
                            "(LAND_SPEED 50 cm/s, ArduCopter's default)", between(0.3, 2))



@dataclass(frozen=True, kw_only=True)
class Planner:
    """Ground-station behaviour (timeouts and tolerances of the live run)."""

    arrive_radius: float | None = opt(
        None, "metres from the target cell's centre counted as arrived; default a fifth of a "
        "cell", gt(0))
    round_timeout_s: float | None = opt(
        None, "seconds a decision round waits for the slowest vehicle before the others go "
        "on; default 4x a diagonal step's flight time", gt(0))
    heartbeat_timeout_s: float = opt(5.0, "seconds without heartbeat before a vehicle is lost",
                                     gt(0))
    startup_timeout_s: float = opt(120.0, "seconds to wait for every vehicle to connect and "
                                   "take off before the search starts without the missing ones",
                                   gt(0))
    coverage_goal: float | None = opt(None, "end the search early once this fraction of the "
                                      "area is covered (default: fly every step)",
                                      between(0, 1, open_lo=True))
    command_timeout_s: float = opt(3.0, "seconds to wait for a COMMAND_ACK before retrying",
                                   gt(0))
    command_retries: int = opt(5, "retries of a command before the step is given up", ge(0))
    end_action: str = opt("RTL", "what every vehicle does when the search ends",
                          one_of("RTL", "LAND"))
    interrupt_action: str = opt("RTL", "safe mode on Ctrl-C", one_of("RTL", "LOITER"))
    upload_fence: bool = opt(True, "upload the search area (inclusion polygon) and every threat "
                             "learned (exclusion circles) as each vehicle's geofence, so "
                             "ground stations draw the plan and ArduCopter's fence and path "
                             "planner can use it (enabling the fence stays the operator's)")
    scan_retries: int = opt(3, "scan triggers (MAV_CMD_DO_DIGICAM_CONTROL) sent for a scan that "
                            "does not come before the UAV decides without it (a payload that "
                            "accepts and brings nothing must not stall the search)", ge(0))
    gcs_failsafe: bool = opt(True, "before arming, read FS_GCS_ENABLE and set it to 1 (RTL) "
                             "when it is 0 (ArduCopter's default), so a ground station that "
                             "dies leaves every vehicle flying home")
    gcs_timeout_s: float | None = opt(
        None, "with gcs_failsafe: raise each vehicle's FS_GCS_TIMEOUT to at least this many "
        "seconds (ArduCopter's range 2 .. 120), the time a planner may be down and restarted "
        "with --resume before the vehicles fly home; default: the vehicle's own (5 s), "
        "raised to three wall seconds when sped up", between(2, 120))


@dataclass(frozen=True, kw_only=True)
class Target:
    """A target's true position."""

    x: float = req("metres east of the origin")
    y: float = req("metres north of the origin")


@dataclass(frozen=True, kw_only=True)
class Threat:
    """A threat disc's true centre and radius."""

    x: float = req("metres east of the origin")
    y: float = req("metres north of the origin")
    radius: float = req("metres", gt(0))


@dataclass(frozen=True, kw_only=True)
class Truth:
    """Ground truth: read by the simulator and by scoring, never by the planner."""

    targets: tuple[Target, ...] = opt((), "target positions")
    threats: tuple[Threat, ...] = opt((), "threat discs")
    lethal: bool = opt(False, "entering a threat destroys the vehicle (it falls silent)")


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

    step: int = req("decision step at which the event happens", ge(0))
    kind: str = req("what happens: " + ", ".join(EVENT_KINDS), one_of(*EVENT_KINDS))
    uavs: tuple[int, ...] = opt((), "system ids concerned (lost, blackout)")
    x: float | None = opt(None, "metres east of the origin (target, threat)")
    y: float | None = opt(None, "metres north of the origin (target, threat)")
    radius: float | None = opt(None, "metres (threat)", gt(0))
    until: int | None = opt(None, "blackout: the first step with communication back", ge(1))

    @property
    def truth(self) -> bool:
        """A pop-up target or threat: ground truth, which the planner never sees."""
        return self.kind in ("target", "threat")


# which of an event's optional fields each kind needs (the others must be left out); the
# loader holds every event to it
EVENT_FIELDS = {"lost": ("uavs",), "target": ("x", "y"), "threat": ("x", "y", "radius"),
                "blackout": ("uavs", "until")}


@dataclass(frozen=True, kw_only=True)
class Mission:
    """A whole mission file: the area, the sensor, the UAVs, every parameter section, the
    steps and the method; the ground truth and the scenario events when it has them."""

    name: str = opt("", "a label for logs and figures; default the file's stem")
    origin: Origin = opt(None, "geodetic origin")
    grid: Grid = req("the search area")
    sensor: Sensor = req("the search sensor")
    uavs: tuple[Uav, ...] = req("the UAVs; or {count: N} to spread N along the south edge")
    flight: Flight = opt(None, "search altitude")
    vehicle: VehicleModel = opt(None, "the simulated airframe")
    acoapf: Acoapf = opt(None, "algorithm parameters")
    sweep: Sweep = opt(None, "parameters of the 'sweep' method")
    planner: Planner = opt(None, "ground-station timeouts")
    steps: int = opt(200, "decision steps of the search (paper: 200)", ge(1))
    case: int = opt(2, "1: no eta and no N_T rule; 2: full ACOAPF (Section 3)", one_of(1, 2))
    method: str = opt("sweep", "search method every UAV's agent runs: 'sweep' (ours, "
                      "gcs_planner/methods/sweep/), 'acoapf' (the paper's rules, Case 1 or 2 by "
                      "`case`) or a baseline ('lawnmower', 'random', 'lawnmower-lanes', "
                      "'lawnmower-replan')",
                      one_of(*METHODS))
    truth: Truth | None = opt(None, "ground truth; absent in a planner-only mission")
    events: tuple[Event, ...] = opt((), "scenario events: UAVs lost, pop-up targets and "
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


# the sections a mission file may leave out (or leave empty): every field takes its default
DEFAULT_SECTIONS = {
    "origin": Origin,
    "flight": Flight,
    "vehicle": VehicleModel,
    "acoapf": Acoapf,
    "sweep": Sweep,
    "planner": Planner,
}
