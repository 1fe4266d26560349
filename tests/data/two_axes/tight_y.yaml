# A UR5e on an XY carriage (yaw-mounted, a tool rolled 10 deg), three segments in mm and deg, its y travel
# cut to -19 mm: refused on the x speed limit; raised to 399.7 mm/s it plans, while a y limit of 2327 mm/s
# lets segment 1 pass but refuses segment 2 as a winding.
version: 1
name: two-axis-tight-y
units: {length: mm, angle: deg}
robot:
  model: ur5e
  mount:
    xyz: [50.0, -100.0, 20.0]
    rpy: [0.0, 0.0, 90.0]
  tcp:
    xyz: [0, 30.0, 100.0]
    rpy: [10.0, 0.0, 0.0]
cart:
  axes: [x, y]
  limits:
  - [0, 2000]
  - [-19, 300]
  max_velocity: [300, 200]
  max_acceleration: [500, 400]
singularity: {radius: 150, margin: 5, wrist: 5.0}
planner: {step: 0.02}
waypoints:
- name: A
  joints: [500.0, 100.0, -57.29578, -74.484513, 91.673247, -107.143108, -89.954374,
    17.188734]
- name: B
  joints: [900.0, 100.0, -110.293437, -115.915041, 132.983797, -107.025579, -90.04795,
    -75.808888]
  move: arc
  duration: 8.0
  timing: trapezoidal
  via: [1150.0, 350.0, 300.0]
- name: C
  joints: [1600.0, 100.0, 47.895602, -130.474478, 134.160431, -101.162024, -83.253601,
    82.818784]
  move: line
  duration: 6.0
  timing: linear
- name: D
  joints: [1400.0, 250.0, -8.027244, -118.292468, 131.517811, -106.993808, -80.668805,
    56.762319]
  move: arc
  duration: 10.0
  timing: quintic
  via: [1200.0, 250.0, 350.0]
