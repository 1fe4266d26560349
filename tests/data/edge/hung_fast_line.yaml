# A UR10e hung from its cart (pitch pi, yaw 30 deg) with a tool draws a 1.8 s quintic line that turns
# joint 1 by 2.83 rad, then a 10 s arc, under cart.max_velocity 1.0 m/s and max_acceleration 5.0 m/s^2.
# On the law of least clearance shoulder_pan_joint would turn at 2.92 times its limit of 2.094 rad/s;
# keeping twice r_C + margin (0.42 m) from the axis, at 1.19 times, and a wider berth has no law. A
# cart that moves with the flange spreads the turn over the segment: the plan keeps rows on the joints'
# speeds. (An independent checker's program: its own law had joint 1 at 1.83 rad/s.)
version: 1
name: hung-fast-line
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
  max_velocity: 1.0
  max_acceleration: 5.0
singularity: {radius: 0.2, margin: 0.01}
planner: {step: 0.02}
waypoints:
- name: A
  joints: [0.5, -1.5931441, -0.002223, -1.5923839, 3.1654032, -1.5707963, 0.5459465]
- name: B
  joints: [0.6, -4.4227624, 0.0786759, -1.6969842, 3.1891046, -1.5707963, 2.9392325]
  move: line
  duration: 1.8
  timing: quintic
- name: C
  joints: [0.9, -2.7006663, 0.1414016, -1.9213167, 3.3507114, -1.5707963, 2.0025346]
  move: arc
  duration: 10.0
  timing: trapezoidal
  via: [1.2, 0.7, 0.55]
