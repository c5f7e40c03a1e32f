"""The search methods a mission may name (`method:`), and the parameter sections of the two
that have some: `acoapf:`, the paper's rules, and `sweep:`, ours.

Each field has its default and the reason for it; the paper's Section 3 gives what it gives,
the rest is our reading, documented per field.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarm_common.mission.fields import between, ge, gt, one_of, opt

__all__ = ["METHODS", "METHOD_IDS", "Acoapf", "Sweep"]

# Search methods a mission may name, with the number SEARCH_MISSION.method logs for each
# (append only: a log's number must keep its meaning).
METHOD_IDS = {
    "acoapf": 0, "lawnmower": 1, "random": 2,
    "lawnmower-lanes": 3, "lawnmower-replan": 4, "sweep": 5,
}
METHODS = tuple(METHOD_IDS)


@dataclass(frozen=True, kw_only=True)
class Acoapf:
    """ACOAPF parameters. The paper's Section 3 gives theta_max, the pheromone constants,
    alpha, beta and N_T; everything else is our reading, documented per field."""

    theta_max: float = opt(45.0, "degrees, maximum turn per step (paper)", between(0, 180))
    # Target probability map (Eq. 5-6)
    prior: float = opt(0.5, "TPM prior: no information either way (paper silent)",
                       between(0, 1, open_lo=True, open_hi=True))
    tau: float = opt(1.0, "Eq. 6 attenuation, read as per-step retention: unseen cells relax "
                     "towards the prior by this factor in log-odds (1 = never forget, since "
                     "our targets do not move; the paper's decay towards 0 would invent "
                     "'no target' evidence)", between(0, 1))
    confirm_threshold: float = opt(0.9999, "probability at which a cell is declared a target, "
                                   "for good: 0.9999 needs five more detections than misses. "
                                   "A cell without a target gets there with odds (P_F/P_D)^5 "
                                   "= 1/59049 however often it is looked at, so a mission over "
                                   "~8000 cells confirms < 0.2 false targets; 0.99 (net +3) "
                                   "confirmed ~15 a mission",
                                   between(0, 1, open_lo=True, open_hi=True))
    # Pheromone (Eq. 9-12)
    pheromone_initial: float = opt(10.0, "initial pheromone on every cell (paper silent)", gt(0))
    pheromone_min: float = opt(0.1, "lower bound, keeps tau^alpha > 0", gt(0))
    pheromone_max: float = opt(10.0, "upper bound; without one the global update changes no "
                               "argmax", gt(0))
    local_decrement: float = opt(0.8, "delta-tau_l0, Eq. 11 (paper)", ge(0))
    global_increment: float = opt(80.0, "delta-tau_g0, Eq. 12 (paper)", ge(0))
    uncertainty: float = opt(0.02, "F, environment uncertainty of Eq. 12 (paper)",
                             between(0, 1, open_lo=True, open_hi=True))
    global_interval: int = opt(10, "steps between global updates (paper silent; 10 = N_T)",
                               ge(1))
    alpha: float = opt(1.0, "pheromone exponent (paper)", ge(0))
    beta: float = opt(3.0, "heuristic exponent (paper)", ge(0))
    n_t: int = opt(10, "N_T: steps without own coverage gain before escaping to the nearest "
                   "unsearched cell (paper)", ge(1))
    omega: float = opt(0.0, "weight of the target gain against the coverage gain in eta "
                       "(Eq. 3); 0 = coverage only, as Section 2.3 says eta is coverage",
                       between(0, 1))
    eta_floor: float = opt(0.01, "added to eta so that a fully searched neighbourhood still "
                           "ranks by pheromone", gt(0))
    # Potential field (Eq. 7-8, 13)
    d_t: float = opt(3000.0, "metres: a target-like cell closer than this triggers the "
                     "deterministic rule (paper silent; R, the sensor radius)", gt(0))
    k_a: float = opt(1.0, "attraction gain; force = k_a * (p - prior) / (1 - prior)", ge(0))
    k_r: float = opt(3.0, "repulsion gain of Eq. 8, distances in cells: with the threshold "
                     "below, the deterministic rule takes over within ~2 cells of the margin",
                     ge(0))
    d_0: float = opt(500.0, "metres: safety margin around a threat's edge; no path comes closer "
                     "(half a cell)", ge(0))
    d_m: float = opt(3000.0, "metres: influence range of the repulsion, from the threat's edge "
                     "(R: a threat is felt as soon as it is seen)", gt(0))
    force_threshold: float = opt(0.9, "potential force above which the deterministic rule is "
                                 "used (abstract's trigger): attraction from p > 0.95, i.e. "
                                 "two more detections than misses, so a single false alarm "
                                 "(p = 0.9) does not pull a UAV off its search", ge(0))
    # Cooperation and constraints
    d_min: float = opt(500.0, "metres: minimum separation between any two UAVs' paths "
                       "(Eq. 4, G_c; half a cell)", ge(0))
    comm_range: float = opt(20000.0, "metres: neighbours within this range share information "
                            "(paper silent; a long-range mesh radio)", gt(0))
    share: str = opt("observations", "what neighbours share: 'positions' (Eq. 11 only) or "
                     "'observations' (positions, claims, scans and threats)",
                     one_of("positions", "observations"))


@dataclass(frozen=True, kw_only=True)
class Sweep:
    """Parameters of the "sweep" search method (`gcs_planner/methods/sweep/`): ACOAPF's online
    ant with look-ahead, a divided area and confirm-or-dismiss revisits."""

    horizon: int = opt(5, "moves looked ahead per decision (every turn-limited path of this "
                       "length is scored; shortened for turn limits above 45 degrees)",
                       between(1, 8))
    discount: float = opt(0.9, "weight of each further move's looks against the previous "
                          "move's", between(0, 1, open_lo=True))
    target_weight: float = opt(3.0, "value of a look at a cell sure to hold an unconfirmed "
                               "target, in new cells (a new cell is worth 1)", ge(0))
    target_density: float = opt(0.01, "prior probability of a target per cell under which "
                                "evidence is weighed for revisits (the map itself keeps its "
                                "prior): one false alarm is worth little, net +2 detections "
                                "more than new ground", between(0, 1, open_lo=True,
                                                                open_hi=True))
    outside_weight: float = opt(0.1, "value of looks outside the UAV's own strip, against "
                                "inside", between(0, 1))
    lane_margin: int = opt(0, "cells between the strip's edges and the two lanes its "
                           "zig-zag bounces between (0: on the edges; measured best on the "
                           "paper's map against 1 and 2)", ge(0))
    lane_group: int = opt(0, "strips per group whose zig-zags fly one diagonal swath apart, "
                          "so that the strips' slack (strip width less the swath) makes one "
                          "wide gap per group, quick to fill later, instead of a thin one per "
                          "strip; 0: automatic (groups whose gaps are about half a swath "
                          "wide, when the slack is under half a swath), 1: no groups",
                          ge(0))
    guided_passes: int = opt(1, "zig-zag passes along the strip before the UAV goes where "
                             "the value of looks is (gaps, suspicious cells)", ge(0))
    lane_reach: int = opt(1, "a waypoint counts as reached this many cells from its lane",
                          ge(0))
    goal_gain: float = opt(2.0, "below this value within the horizon the UAV heads for the "
                           "nearest valuable cell instead", gt(0))
