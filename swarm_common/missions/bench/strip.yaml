# Benchmark: a long thin area (60 x 15 cells of 1 km) for just 2 UAVs, launched in the
# south-west corner beside a threat; 8 targets, 4 threats; 250 steps.
name: strip
grid: {cols: 60, rows: 15, cell_size: 1000.0}
sensor: {radius: 3000.0, p_detect: 0.9, p_false: 0.1, trigger_radius: 100.0}
steps: 250
uavs:
  - {sysid: 1, cell: [0, 0], heading: 90}
  - {sysid: 2, cell: [1, 0], heading: 90}
truth:
  targets:
    - {x: 1000, y: 1100}
    - {x: 50800, y: 3000}
    - {x: 28800, y: 2200}
    - {x: 43600, y: 12500}
    - {x: 44100, y: 200}
    - {x: 3800, y: 11800}
    - {x: 58400, y: 4100}
    - {x: 43000, y: 2700}
  threats:
    - {x: 4000, y: 3500, radius: 1500}
    - {x: 20000, y: 10000, radius: 3000}
    - {x: 38000, y: 5000, radius: 2500}
    - {x: 50000, y: 11000, radius: 2000}
