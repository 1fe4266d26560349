# planar_ur10_round_the_flange in 1.6 s instead of 12, under [2, 2] m/s and [8, 8] m/s^2: the base
# overtakes the flange round its -y side while joint 1 turns +2.92 rad. On the law of least clearance
# shoulder_pan_joint would turn at 2.14 times its limit of 2.094 rad/s; keeping twice r_C from the axis,
# at 1.10 times, and a wider berth has no law. The plan keeps rows on the joints' speeds, and the
# carriage spreads joint 1's turn over the segment.
version: 1
name: fast-turn-xy
robot:
  model: ur10
  flange: tool0
cart:
  axes: [x, y]
  limits: [[0.0, 2.0], [-0.5, 0.5]]
  max_velocity: [2, 2]
  max_acceleration: [8, 8]
singularity:
  radius: 0.2
planner:
  step: 0.02
waypoints:
  - name: A
    joints: [0.4, 0.0, -0.259847, -1.844005, 2.446666, -2.173458, -1.570796, -1.830643]
  - name: B
    joints: [1.6, 0.0, 2.660432, -1.844005, 2.446666, -2.173458, -1.570796, 1.089635]
    move: line
    duration: 1.6
    timing: quintic
