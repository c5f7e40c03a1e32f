# Benchmark: the paper's mission with events: UAVs 3, 6 and 9 are lost at step 50; a
# pop-up threat appears at step 60 and a pop-up target at step 80.
name: loss
grid: {cols: 100, rows: 100, cell_size: 1000.0}
sensor: {radius: 3000.0, p_detect: 0.9, p_false: 0.1, trigger_radius: 100.0}
steps: 200
uavs: {count: 10}
events:
  - {step: 50, kind: lost, uavs: [3, 6, 9]}
  - {step: 60, kind: threat, x: 45000, y: 62000, radius: 4000}
  - {step: 80, kind: target, x: 52500, y: 88500}
truth:
  targets:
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
  threats:
    - {x: 20000, y: 70000, radius: 6000}
    - {x: 85000, y: 60000, radius: 4000}
    - {x: 60000, y: 30000, radius: 6000}
    - {x: 25000, y: 25000, radius: 2000}
    - {x: 70000, y: 85000, radius: 3000}
