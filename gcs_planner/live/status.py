"""What the runtime tells and records: lines for the operator (STATUSTEXT on every link a
vehicle is heard on), each decision journalled to its vehicle (SEARCH_DECISION, which the
tlog keeps for replay and resume), confirmed targets, the mission announced on each link
(SEARCH_MISSION), takeovers reported once, the one-line status and each vehicle's outcome.

Sans-IO: packets go out through `Links` and the vehicles' link state.
"""

from __future__ import annotations

from collections.abc import Callable

from gcs_planner.live.links import Links
from gcs_planner.live.protocol.vehicle import FINAL, State, VehicleLink
from gcs_planner.live.search import Search
from gcs_planner.report.record import MissionRecord
from swarm_common.dialect import mavlink
from swarm_common.grid import Cell
from swarm_common.mission import METHOD_IDS, Mission

__all__ = ["Reporting", "achieved", "outcomes", "pace_note", "status_line"]

BEHIND = 0.9  # the vehicles count as behind below this fraction of the speed-up asked

ML = mavlink()


class Reporting:
    """The operator's lines, the decision journal and the mission's announcement."""

    def __init__(self, *, mission: Mission, seed: int, vehicles: dict[int, VehicleLink],
                 net: Links, log: Callable[[str], None]):
        """`vehicles`: the mission's link states, which send the journal and confirmations;
        `net`: where the operator's lines go."""
        self.mission = mission
        self.seed = seed
        self.vehicles = vehicles
        self.net = net
        self.log = log
        self._takeovers_told: set[int] = set()

    def say(self, text: str, severity: int = ML.MAV_SEVERITY_INFO) -> None:
        """Tell the operator: STATUSTEXT on every link a vehicle was heard on, which is where
        ground stations (and anything relaying those links) show it."""
        msg = ML.MAVLink_statustext_message(severity, ("ACOAPF: " + text).encode()[:50], 0, 0)
        for link_id, dest in self.net.heard_at():
            self.net.send(link_id, msg, dest)

    def journal(self, sysid, batch, step, seq, frm, to, rule, coverage) -> None:
        self.vehicles[sysid].send(ML.MAVLink_search_decision_message(
            sysid, batch % 65536, step, seq % 65536, frm[0], frm[1], to[0], to[1], int(rule),
            float(coverage)))

    def confirmed(self, sysid: int, step: int, cell: Cell, p: float) -> None:
        self.log(f"UAV {sysid}: target confirmed at cell {cell} (step {step}, p = {p:.5f})")
        self.say(f"target at cell {cell[0]},{cell[1]} (UAV {sysid})", ML.MAV_SEVERITY_NOTICE)
        self.vehicles[sysid].send(ML.MAVLink_search_target_message(sysid, step, cell[0], cell[1],
                                                                   p))

    def end(self, sysid: int) -> None:
        self.say(f"UAV {sysid} search over, {self.mission.planner.end_action}")
        self.vehicles[sysid].end_search()

    def mission_message(self):
        m = self.mission
        return ML.MAVLink_search_mission_message(
            m.fingerprint(), self.seed % 2**32, int(round(m.origin.lat * 1e7)),
            int(round(m.origin.lon * 1e7)), m.grid.cell_size, m.sensor.radius, m.acoapf.d_min,
            m.grid.cols,
            m.grid.rows, m.steps, len(m.uavs), m.case, m.name.encode()[:16],
            METHOD_IDS[m.method])

    def takeover(self, v: VehicleLink, other_gcs: dict[int, str]) -> None:
        """A vehicle taken over is reported once, with the other ground stations heard."""
        if v.taken_over and v.sysid not in self._takeovers_told:
            self._takeovers_told.add(v.sysid)
            others = ", ".join(f"system {s} on {name}" for s, name in
                               sorted(other_gcs.items()))
            seen = f"seen commanding it: {v.commanded_by}; " if v.commanded_by else ""
            self.log(f"UAV {v.sysid}: taken over ({v.taken_over}); {seen}"
                     + (f"other ground stations heard: {others}" if others else
                        "no other ground station heard: its pilot or a failsafe"))


def outcomes(vehicles: dict[int, VehicleLink], search: Search) -> dict[int, str]:
    """Each vehicle's end: 'completed' (its search done, landed and disarmed, or
    LOITER as asked), else its state ('lost', 'failed', 'taken-over', or where it
    stood when the run stopped)."""
    out = {}
    for sysid, v in vehicles.items():
        done = search.slots[sysid].done and v.state is State.DONE
        out[sysid] = "completed" if done else v.state.value
    return out


def status_line(mission: Mission, vehicles: dict[int, VehicleLink], search: Search,
                record: MissionRecord) -> str:
    """The round, coverage, targets confirmed and each vehicle's state (and step)."""
    parts = []
    for sysid, v in vehicles.items():
        slot = search.slots[sysid]
        parts.append(f"{sysid}:{v.state.value}" + (f"@{slot.step}" if slot.step else ""))
    confirmed = {c for _, _, c in record.confirmations}
    return (f"round {search.round_step}/{mission.steps}  coverage "
            f"{100 * search.coverage():5.1f} %  confirmed {len(confirmed)}  |  "
            + " ".join(parts))


def achieved(vehicles: dict[int, VehicleLink]) -> float | None:
    """The slowest vehicle's real-time factor over the run (its `time_boot_ms` against the
    wall clock); None before any vehicle has shown its time for a second."""
    factors = [f for v in vehicles.values() if (f := v.pace.overall()) is not None]
    return min(factors) if factors else None


def pace_note(vehicles: dict[int, VehicleLink], wall: float, asked: float | None) -> str:
    """`vehicles at 14x of the 40x asked` while the slowest vehicle still flying has run
    below nine tenths of the speed-up asked over the last seconds; else ''."""
    if asked is None:
        return ""
    factors = [f for v in vehicles.values() if v.state not in FINAL
               and (f := v.pace.recent(wall)) is not None]
    if not factors or min(factors) >= BEHIND * asked:
        return ""
    return f"vehicles at {_times(min(factors))} of the {asked:g}x asked"


def _times(factor: float) -> str:
    return f"{factor:.1f}x" if factor < 10 else f"{factor:.0f}x"
