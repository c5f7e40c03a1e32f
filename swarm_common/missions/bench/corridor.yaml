# Benchmark: threat-dense, with a narrow corridor. A wall of ten overlapping threat discs
# crosses the area at y = 50 km, open only in a corridor two cells wide (x 48.5-51.5 km);
# one threat sits 2.5 km in front of UAV 3's launch point, another up north. 10 UAVs.
name: corridor
grid: {cols: 100, rows: 100, cell_size: 1000.0}
sensor: {radius: 3000.0, p_detect: 0.9, p_false: 0.1, trigger_radius: 100.0}
steps: 200
uavs: {count: 10}
truth:
  targets:
    - {x: 92400, y: 88500}
    - {x: 96500, y: 3400}
    - {x: 51000, y: 7000}
    - {x: 39500, y: 96600}
    - {x: 50100, y: 27900}
    - {x: 3100, y: 2000}
    - {x: 39700, y: 77000}
    - {x: 76100, y: 8300}
    - {x: 26900, y: 68300}
    - {x: 90300, y: 35700}
    - {x: 95800, y: 97300}
    - {x: 20700, y: 36700}
    - {x: 95100, y: 88700}
    - {x: 4000, y: 4200}
    - {x: 83700, y: 1700}
    - {x: 76900, y: 74400}
    - {x: 50600, y: 36000}
    - {x: 77000, y: 2200}
  threats:
    - {x: 4000, y: 50000, radius: 6000}
    - {x: 14000, y: 50000, radius: 6000}
    - {x: 24000, y: 50000, radius: 6000}
    - {x: 34000, y: 50000, radius: 6000}
    - {x: 42500, y: 50000, radius: 6000}
    - {x: 57500, y: 50000, radius: 6000}
    - {x: 66000, y: 50000, radius: 6000}
    - {x: 76000, y: 50000, radius: 6000}
    - {x: 86000, y: 50000, radius: 6000}
    - {x: 96000, y: 50000, radius: 6000}
    - {x: 25000, y: 7000, radius: 4000}
    - {x: 75000, y: 80000, radius: 5000}
