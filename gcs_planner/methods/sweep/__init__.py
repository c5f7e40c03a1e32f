"""The default search method, "sweep": the ACOAPF ant, made to out-search a survey.

Every UAV still decides on its own, every step, from its own maps (the same target
probability map, searched map and known threats as the paper's ant, fed by its own scans and
those its neighbours within communication range share) which neighbouring cell to fly to
next, over the same MAVLink loop. What changes is how it chooses. Measured on the paper's
map, the paper's one-step rules leave half of each move's new footprint edge on ground
already searched, a third of the moves add no cell at all, and confirmations depend on luck
(a target seen at the footprint's edge is seen once or twice and never confirmed).

How it works, per decision (after the scans of the step are in, as for the paper's ant):

1. **Value of a look at each cell.** A cell never searched is worth 1 (Eq. 2's coverage);
   every cell is also worth `target_weight` x the probability that it holds a target not yet
   confirmed, from the agent's own map (Eq. 6, in log-odds) read under a sparse prior
   (`target_density`, 1 in 100 cells) rather than the map's 0.5: one false alarm (net +1
   detection) is worth little, net +2 is worth more than new ground, net +4 almost three new
   cells. So the UAV goes back to a suspicious cell and keeps it in view until the evidence
   decides it: confirmed at the map's threshold (net +5, p >= 0.9999, as for the paper's
   ant) or dismissed (net <= 0, the value falls back to that of searched ground): a
   sequential test that stops as soon as the cell is decided, at the cost of the looks it
   needs. Whatever the strategy, an empty cell reaches net +5 with odds at most
   (P_F / P_D)^5 (a likelihood-ratio martingale), so revisits cannot inflate false targets.
2. **The area divided.** The area is cut into one strip per UAV (along the axis on which the
   launch points are spread, in launch order, as a survey would), computed by every agent
   alike from the mission's UAV list. Looks at cells outside the UAV's own strip are worth
   `outside_weight` of the value, so neighbours do not sweep the same ground. When a UAV
   drops out of the roster its strip is split between its nearest surviving strip
   neighbours, at the point that gives each half its unsearched cells (re-division).
   **Groups.** The first pass zig-zags between the strip's edges (see `ZigZag.plan`): a
   diagonal leg sweeps a band one diagonal swath wide (`diagonal_swath`, 9 cells a row for
   R = 3 cells), and side by side, in phase, the zig-zags of strips one slack wider than
   that (10 cells on the paper's map) leave a thin diagonal hole between every two strips,
   which a later pass can fill only a cell or two a step. So the strips are taken in
   groups (`lane_group`, automatically about half a swath of slack per group: 5 strips
   on the paper's map) whose lanes close up to one swath apart, towards the group's first
   strip; the slack of a group's strips is then one gap between groups (5 cells on the
   paper's map), which a later pass fills several cells a step. A strip changed by a
   re-division is swept between its own edges.
3. **Look-ahead.** Every turn-limited path of `horizon` moves is scored by the value of the
   cells its footprints see, discounted by `discount` per step (a cell's coverage counts at
   its first look along the path, its target value at every look); a path is scored only
   up to its first cell off the grid or inside a known threat's margin. The first move of
   the best path is taken, among the moves the paper's constraints admit (grid, threats'
   margins d_0, d_min from other UAVs' positions and claims, turn limit widened only when
   nothing else is left). With 45-degree turns and diagonal moves worth as much time as
   straight ones, the best paths are diagonal zig-zags that sweep a band wider than the
   footprint.
4. **Frontier.** When no path within the horizon finds `goal_gain` of value, the UAV heads
   for the nearest valuable cell outside a threat (its own strip first, then any), along the
   shortest 8-connected route clear of known threats, until a path finds value again.
5. **A way out.** The zig-zag and the frontier route steer, they do not look ahead: they
   take only moves after which some turn-limited path stays on the grid and clear of known
   threats for three moves (`open_moves`), so they never lead the UAV into a corner it
   could leave only by turning beyond the limit. The look-ahead's first move is one of
   those too: a path is scored only up to its first cell off the grid, so a move into a
   corner can win on the value of its first look alone.

All of it is pure numpy; ties are broken by the agent's own seeded generator.

The modules, by job: `passes` (the strips, their lanes and groups, the zig-zag passes: 2),
`lookahead` (the turn-limited paths, their scores and the open moves: 3 and 5),
`frontier` (the route to the nearest valuable cell: 4) and `agent` (`SweepAgent`, the
value of looks, 1, and the decision that joins the three).
"""

from gcs_planner.methods.sweep.agent import SweepAgent
from gcs_planner.methods.sweep.passes import diagonal_swath, lane_groups, split_strips

__all__ = ["SweepAgent", "diagonal_swath", "lane_groups", "split_strips"]
