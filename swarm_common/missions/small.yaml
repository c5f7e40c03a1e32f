# A small mission for quick tests and a fast live demo: 3 UAVs over a 2 km x 2 km area of
# 100 m cells. Fields left out take the defaults documented in swarm_common/mission/
# (the paper's values and our readings, see missions/paper.yaml).
name: small

grid: {cols: 20, rows: 20, cell_size: 100.0}
sensor: {radius: 300.0, p_detect: 0.9, p_false: 0.1}
steps: 40
case: 2

uavs:
  - {sysid: 1, cell: [3, 0], heading: 0}
  - {sysid: 2, cell: [10, 0], heading: 0}
  - {sysid: 3, cell: [16, 0], heading: 0}

flight: {altitude: 30.0}       # low and short: a quick flight for tests
vehicle: {speed: 10.0, ekf_ready_s: 2.0}

acoapf:                        # the paper's metres scaled to 100 m cells
  d_t: 300.0
  d_0: 50.0
  d_m: 300.0
  d_min: 50.0
  comm_range: 2000.0

truth:
  targets:
    - {x: 450, y: 1250}
    - {x: 1520, y: 880}
    - {x: 1010, y: 1740}
  threats:
    - {x: 1000, y: 1000, radius: 250}
    - {x: 400, y: 600, radius: 150}
