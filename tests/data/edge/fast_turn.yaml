# A UR10e hung from a cart (mount rpy [pi, 0, 0], base 1.6 m above the rail) draws a 1.8 s quintic
# line past joint 1's axis that turns joint 1 by 2.37 rad. On the law of least clearance
# shoulder_pan_joint would turn at 2.96 times its limit of 2.094 rad/s; keeping twice r_C from the axis
# it still turns at 1.11 times, and a wider berth has no law. The cart can: moving with the flange, it
# spreads joint 1's turn over the whole segment (the plan keeps rows on the joints' speeds).
version: 1
name: fast-turn
robot:
  model: ur10e
  flange: tool0
  mount:
    xyz: [0.0, 0.0, 1.6]
    rpy: [3.141592653589793, 0.0, 0.0]
cart:
  limits: [0.0, 1.2]
singularity:
  radius: 0.2
planner:
  step: 0.01
waypoints:
  - name: T2
    joints: [0.45, 0.538408, -1.414102, 1.00815, -4.306436, -1.570796, 1.032388]
  - name: T3
    joints: [0.55, -1.830643, -1.556375, 1.164519, -4.320533, -1.570796, 3.837772]
    move: line
    duration: 1.8
    timing: quintic
