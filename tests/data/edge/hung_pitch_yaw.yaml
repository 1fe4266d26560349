# A UR10e hung from a carriage (pitch pi, yaw 30 deg) with a tool, a line then an arc, under
# cart.max_acceleration 0.3 m/s^2: the variational law keeps clear of r_C and reaches the taught joints,
# but its cart starts and ends at 1.03 and 1.5 m/s^2; the corridor keeps the limit.
version: 1
name: hung-pitch-yaw
robot:
  model: ur10e
  mount:
    xyz: [0, 0.25, 1.5]
    rpy: [0.0, 3.141592653589793, 0.5235987755982988]
  tcp:
    xyz: [0.02, 0, 0.18]
    rpy: [0, 0, 0]
cart:
  limits: [0, 1.5]
  max_velocity: 0.2
  max_acceleration: 0.3
singularity: {radius: 0.2, margin: 0.01}
planner: {step: 0.02}
waypoints:
- name: A
  joints: [0.5, -1.5931441, -0.002223, -1.5923839, 3.1654032, -1.5707963, 0.5459465]
- name: B
  joints: [0.6, -4.4227624, 0.0786759, -1.6969842, 3.1891046, -1.5707963, 2.9392325]
  move: line
  duration: 8.0
  timing: quintic
- name: C
  joints: [0.9, -2.7006663, 0.1414016, -1.9213167, 3.3507114, -1.5707963, 2.0025346]
  move: arc
  duration: 10.0
  timing: trapezoidal
  via: [1.2, 0.7, 0.55]
