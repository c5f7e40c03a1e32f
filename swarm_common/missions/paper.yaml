# ACOAPF paper, Section 3 (Xing et al., "Cooperative Search of UAV Swarm Based on Ant Colony
# Optimization with Artificial Potential Field"). Values the paper gives are marked (paper);
# every other value is our reading, with the reason beside it. Lengths are metres in the
# mission frame: x east, y north, origin at the area's south-west corner.
name: paper

origin:                 # where the area's south-west corner is on the ground
  lat: -35.363262       # ArduPilot SITL's default home (CMAC); any place works
  lon: 149.165237
  alt: 584.0            # metres AMSL of the ground there

grid:
  cols: 100             # L (paper: 100 x 100 grid over 100 km x 100 km)
  rows: 100             # W (paper)
  cell_size: 1000.0     # one decision step moves one 1 km cell (paper)

sensor:
  radius: 3000.0        # R = 3 km (paper)
  p_detect: 0.9         # P_D (paper)
  p_false: 0.1          # P_F (paper)
  trigger_radius: 100.0 # the scan is taken within 100 m of a cell centre (a tenth of a cell)

steps: 200              # decision steps (paper: 200 iterations)
case: 2                 # 1: without eta and N_T; 2: full ACOAPF (paper's two cases)
method: sweep           # our search (gcs_planner/methods/sweep/); `--case 1|2` flies the paper's rules

uavs:                   # 10 UAVs (paper). Start points are not given: a launch line along
                        # the southern edge, one per 10 km, heading north, on unsearched ground
  - {sysid: 1, cell: [5, 0], heading: 0}
  - {sysid: 2, cell: [15, 0], heading: 0}
  - {sysid: 3, cell: [25, 0], heading: 0}
  - {sysid: 4, cell: [35, 0], heading: 0}
  - {sysid: 5, cell: [45, 0], heading: 0}
  - {sysid: 6, cell: [55, 0], heading: 0}
  - {sysid: 7, cell: [65, 0], heading: 0}
  - {sysid: 8, cell: [75, 0], heading: 0}
  - {sysid: 9, cell: [85, 0], heading: 0}
  - {sysid: 10, cell: [95, 0], heading: 0}

flight:
  altitude: 100.0       # metres above the launch point; the paper's search is 2-D

vehicle:                # the simulated copter
  speed: 15.0           # m/s, within ArduCopter's WPNAV_SPEED range
  accel: 2.5            # m/s^2 (WPNAV_ACCEL default 250 cm/s/s)
  climb_rate: 2.5       # m/s (WPNAV_SPEED_UP default 250 cm/s)
  ekf_ready_s: 5.0      # seconds from boot to a good EKF position, as on a real vehicle
  descent_rate: 2.5     # m/s descent in GUIDED and RTL (WPNAV_SPEED_DN); same as the climb
  rtl_altitude: 15.0    # m, RTL climbs to this first when lower (RTL_ALT default 1500 cm)
  land_speed: 0.5       # m/s for the last 10 m of a landing (LAND_SPEED default 50 cm/s)

acoapf:
  theta_max: 45.0       # maximum turning angle per step, degrees (paper)
  # target probability map, Eq. 5-6
  prior: 0.5            # no prior knowledge either way
  tau: 1.0              # retention per step of what was learnt; 1 = never forget (static
                        # targets). The printed tau*p would turn "unseen" into "no target".
  confirm_threshold: 0.9999  # five more detections than misses. An empty cell gets there
                             # with odds (P_F/P_D)^5 = 1/59049 however often it is seen:
                             # < 0.2 false targets a mission. 0.99 (net +3) gave ~15.
  # pheromone map, Eq. 9-12
  pheromone_initial: 10.0  # every cell starts at the cap: nothing is known to be searched
  pheromone_min: 0.1    # floor, keeps tau^alpha > 0 on well-searched cells
  pheromone_max: 10.0   # cap; without one Eq. 12 changes no argmax (PAPER-NOTES 5)
  local_decrement: 0.8  # delta-tau_l0 (paper)
  global_increment: 80.0   # delta-tau_g0 (paper)
  uncertainty: 0.02     # F (paper)
  global_interval: 10   # steps between global updates; the paper gives none, N_T's 10
  alpha: 1.0            # (paper)
  beta: 3.0             # (paper)
  n_t: 10               # N_T (paper)
  omega: 0.0            # eta is the coverage gain alone, as Section 2.3 says
  eta_floor: 0.01       # keeps eta > 0 where the whole neighbourhood is searched
  # potential field, Eq. 7-8 and 13
  d_t: 3000.0           # a target-like cell within R can trigger the deterministic rule
  k_a: 1.0              # attraction gain
  k_r: 3.0              # repulsion gain (distances in cells): above the threshold within
                        # about 2 cells of the safety margin
  d_0: 500.0            # safety margin beyond a threat's edge: half a cell
  d_m: 3000.0           # repulsion felt up to R beyond the edge, i.e. as soon as it is seen
  force_threshold: 0.9  # deterministic rule above this force: attraction from p > 0.95
                        # (net +2 detections), so one false alarm (p = 0.9) is not chased
  # cooperation and constraints
  d_min: 500.0          # minimum separation of any two UAV paths, half a cell (Eq. 4)
  comm_range: 20000.0   # neighbours within 20 km share what they know (a mesh radio)
  share: observations   # positions, claims, scans and threats; 'positions' = Eq. 11 only

sweep:                  # the 'sweep' method (ours); the paper has none of these
  horizon: 5            # moves looked ahead when choosing where to look next
  discount: 0.9         # each further move's looks weigh this much of the previous one's
  target_weight: 3.0    # a look at a cell sure to hold an unconfirmed target = 3 new cells
  target_density: 0.01  # prior under which evidence is weighed for revisits (the map's is 0.5)
  outside_weight: 0.1   # looks outside the UAV's own strip count a tenth
  goal_gain: 2.0        # less value than this in reach: head for the nearest valuable cell
  lane_margin: 0        # the first pass zig-zags between the strip's edges
  lane_group: 0         # automatic: groups of 5 strips here, see README "Our search method"
  guided_passes: 1      # one zig-zag pass along the strip, then wherever looks are worth most
  lane_reach: 1         # a zig-zag waypoint counts as reached one cell from its lane

planner:
  heartbeat_timeout_s: 5.0   # a vehicle silent this long is lost
  command_timeout_s: 3.0     # wait this long for a COMMAND_ACK before retrying
  command_retries: 5
  end_action: RTL            # when the search ends
  interrupt_action: RTL      # on Ctrl-C or SIGTERM

truth:                  # ground truth: read by the simulator and scoring only
  lethal: false         # entering a threat is recorded, not fatal
  targets:              # Table 1 (paper), km -> m
    - {x: 8000, y: 15000}
    - {x: 15000, y: 60000}
    - {x: 22000, y: 35000}
    - {x: 25000, y: 82000}
    - {x: 29000, y: 50000}
    - {x: 35000, y: 90000}
    - {x: 38000, y: 12000}
    - {x: 45000, y: 41000}
    - {x: 50000, y: 70000}
    - {x: 55000, y: 20000}
    - {x: 60000, y: 85000}
    - {x: 64000, y: 39000}
    - {x: 72000, y: 31000}
    - {x: 75000, y: 90000}
    - {x: 80000, y: 65000}
    - {x: 85000, y: 13000}
    - {x: 92000, y: 48000}
    - {x: 95000, y: 95000}
  threats:              # Table 2 (paper), km -> m
    - {x: 20000, y: 70000, radius: 6000}
    - {x: 85000, y: 60000, radius: 4000}
    - {x: 60000, y: 30000, radius: 6000}
    - {x: 25000, y: 25000, radius: 2000}
    - {x: 70000, y: 85000, radius: 3000}
