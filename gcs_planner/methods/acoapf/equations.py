"""The paper's equations as small pure functions (numpy in, numpy out).

Each one carries the equation number it implements and is unit-tested against values worked
by hand (`tests/test_equations.py`). The maps and the agent are built from these.

Distances in the potential field (Eq. 7-8, 13) are in cells, so a mission scaled in metres
makes the same decisions.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "DIRECTIONS",
    "bayes_update",
    "log_odds_steps",
    "repulsion",
    "local_decrement",
    "global_increment",
    "candidate_directions",
    "deterministic_choice",
    "heuristic_scores",
    "segment_distance",
    "point_segment_distance",
]

# The eight moves, clockwise from north, as (di east, dj north).
DIRECTIONS: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1),
)


def bayes_update(p, detected, p_detect: float, p_false: float):
    """Eq. 6, for cells inside the footprint.

    detected:  p' = P_D p / (P_F + (P_D - P_F) p)
    not:       p' = (1 - P_D) p / (1 - P_F + (P_F - P_D) p)
    """
    p = np.asarray(p, dtype=float)
    hit = p_detect * p / (p_false + (p_detect - p_false) * p)
    miss = (1.0 - p_detect) * p / (1.0 - p_false + (p_false - p_detect) * p)
    return np.where(detected, hit, miss)


def log_odds_steps(p_detect: float, p_false: float) -> tuple[float, float]:
    """Eq. 6 in log-odds: what one detection and one miss add to log(p / (1 - p)).

    Exactly equivalent to `bayes_update` and what the map stores, because then the
    updates are sums (order-free across neighbours) and need no division per cell.
    """
    return (math.log(p_detect / p_false), math.log((1.0 - p_detect) / (1.0 - p_false)))


def repulsion(d_edge, k_r: float, d_0: float, d_m: float, floor: float = 0.05):
    """Eq. 8, magnitude of the repulsion from one threat, read as in PAPER-NOTES 1.

    d_edge is the distance from the UAV to the threat's edge (not its centre), in cells;
    with d = d_edge - d_0 the force is K_r (1/d^2 - 1/(d_m - d_0)^2) for d_edge < d_m and 0
    beyond. It is repulsive everywhere in range, 0 at d_m, and grows without bound towards
    the safety margin d_0 (capped by taking d >= floor).
    """
    d_edge = np.asarray(d_edge, dtype=float)
    d = np.maximum(d_edge - d_0, floor)
    force = k_r * (1.0 / d**2 - 1.0 / (d_m - d_0) ** 2)
    return np.where(d_edge < d_m, np.maximum(force, 0.0), 0.0)


def local_decrement(d, radius: float, delta_l0: float):
    """Eq. 11: Delta-tau_l0 (R^4 - d^4) / R^4 within R of an ant, 0 beyond."""
    d = np.asarray(d, dtype=float)
    return np.where(d**4 <= radius**4, delta_l0 * (radius**4 - d**4) / radius**4, 0.0)


def global_increment(uncertainty: float, delta_g0: float) -> float:
    """Eq. 12: what every cell gains at a global update, F x Delta-tau_g0."""
    return uncertainty * delta_g0


def candidate_directions(heading: int, theta_max: float) -> list[int]:
    """Direction indices within theta_max of `heading`, straight ahead first then by turn."""
    out = [heading]
    for k in range(1, 5):
        if 45.0 * k <= theta_max + 1e-9:
            out.append((heading + k) % 8)
            if k < 4:
                out.append((heading - k) % 8)
    return out


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in radians between vector a (2,) and each row of b (n, 2)."""
    na = np.hypot(*a)
    nb = np.hypot(b[:, 0], b[:, 1])
    cos = (b @ a) / np.maximum(na * nb, 1e-300)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def deterministic_choice(force: np.ndarray, moves: np.ndarray) -> int:
    """Eq. 13: index of the move (rows of (di, dj)) at the smallest angle to the force.

    Ties (the force exactly between two moves) go to the earlier move in the list, which
    lists straight ahead first. Angles are compared to 1e-4 rad, so that a force whose
    direction carries the rounding of a reported position still sees an exact tie as one.
    """
    theta = _angle(np.asarray(force, dtype=float), np.asarray(moves, dtype=float))
    return int(np.argmin(np.round(theta, 4)))


def heuristic_scores(tau, eta, alpha: float, beta: float, use_eta: bool = True):
    """Eq. 14's objective tau^alpha x eta^beta (Case 1 drops eta)."""
    score = np.asarray(tau, dtype=float) ** alpha
    if use_eta:
        score = score * np.asarray(eta, dtype=float) ** beta
    return score


def segment_distance(p0, p1, q0, q1) -> float:
    """Smallest distance between segments p0-p1 and q0-q1 (2-D points as pairs of floats).

    Used for the collision constraint (Eq. 4, G_c): two moves are compatible if no point of
    one comes within d_min of any point of the other, so no relative timing of the two
    vehicles can bring them closer.
    """
    if _segments_cross(p0, p1, q0, q1):
        return 0.0
    return min(point_segment_distance(p0, q0, q1), point_segment_distance(p1, q0, q1),
               point_segment_distance(q0, p0, p1), point_segment_distance(q1, p0, p1))


def point_segment_distance(p, a, b) -> float:
    """Distance from point p to segment a-b."""
    abx, aby = b[0] - a[0], b[1] - a[1]
    denom = abx * abx + aby * aby
    t = 0.0 if denom == 0.0 else ((p[0] - a[0]) * abx + (p[1] - a[1]) * aby) / denom
    t = min(max(t, 0.0), 1.0)
    return math.hypot(a[0] + t * abx - p[0], a[1] + t * aby - p[1])


def _segments_cross(p0, p1, q0, q1) -> bool:
    """Proper crossing (each segment strictly separates the other's end points)."""

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    d1, d2 = cross(q0, q1, p0), cross(q0, q1, p1)
    d3, d4 = cross(p0, p1, q0), cross(p0, p1, q1)
    return d1 * d2 < 0 and d3 * d4 < 0
