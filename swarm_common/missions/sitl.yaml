# Three ArduCopter SITL copters (gcs-planner sitl) over a 500 m x 500 m area of 50 m cells:
# a short search that a test flies in about a minute at 10x. The vehicle: section says what
# SITL's copter.parm gives (WPNAV_SPEED 10 m/s, WPNAV_SPEED_UP 2.5 m/s, WPNAV_SPEED_DN
# 1.5 m/s, RTL_ALT 15 m, LAND_SPEED 0.5 m/s, EKF origin at ~20 s and armable at ~43 s,
# docs/conformance.md), so the planner's timeouts fit and vehicle-sim flies it the same way.
name: sitl

grid: {cols: 10, rows: 10, cell_size: 50.0}
sensor: {radius: 100.0, p_detect: 0.9, p_false: 0.1}
steps: 8
case: 2

uavs:                          # each stands somewhere in its launch cell, not at its centre
  - {sysid: 1, cell: [1, 0], heading: 0, home: {lat: -35.3631362, lon: 149.1659200}}
  - {sysid: 2, cell: [5, 0], heading: 0, home: {lat: -35.3629476, lon: 149.1683324}}
  - {sysid: 3, cell: [8, 0], heading: 0, home: {lat: -35.3630734, lon: 149.1700067}}

flight: {altitude: 20.0}
vehicle: {speed: 10.0, climb_rate: 2.5, descent_rate: 1.5, ekf_ready_s: 20.0,
          arm_ready_s: 43.0, rtl_altitude: 15.0, land_speed: 0.5}

acoapf:                        # the paper's metres scaled to 50 m cells
  d_t: 100.0
  d_0: 25.0
  d_m: 100.0
  d_min: 25.0
  comm_range: 1000.0

truth:
  targets:
    - {x: 120, y: 220}
    - {x: 380, y: 310}
  threats:
    - {x: 260, y: 260, radius: 40}
