# Benchmark: the smallest, 10 x 10 cells of 1 km, 2 UAVs launched in the south-west corner,
# R = 1 km, a threat just north-east of them and one more; 40 steps.
name: tiny
grid: {cols: 10, rows: 10, cell_size: 1000.0}
sensor: {radius: 1000.0, p_detect: 0.9, p_false: 0.1, trigger_radius: 100.0}
steps: 40
uavs:
  - {sysid: 1, cell: [0, 0], heading: 0}
  - {sysid: 2, cell: [1, 0], heading: 0}
acoapf: {d_t: 1000.0, d_m: 1000.0}
truth:
  targets:
    - {x: 1500, y: 8500}
    - {x: 7500, y: 7500}
    - {x: 8500, y: 1500}
    - {x: 4500, y: 5500}
  threats:
    - {x: 3500, y: 2500, radius: 1000}
    - {x: 6500, y: 6000, radius: 800}
