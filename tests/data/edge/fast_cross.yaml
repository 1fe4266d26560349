# A UR5 draws a 0.94 s quintic line 0.4 m long across the front of joint 1's axis, the tool pointing
# down, with its flange starting and ending 1.37 r_C from the axis; the cart has no speed limits. On the
# law of least clearance wrist_3_joint would turn at 1.84 times its limit of pi rad/s, and a berth of
# twice r_C has no law at the ends. The rounds of rows on the joints' speeds bring it within its limit
# only after more than 8 rounds, shedding half the excess each. (An independent checker's program: its
# own law peaked at 0.974 of the limit.)
version: 1
name: fast-cross
robot: {model: ur5}
cart:
  limits: [0.0, 1.2]
singularity: {radius: 0.15}
planner: {step: 0.01}
waypoints:
- name: A
  joints: [0.5, 0.7678593, -2.3951086, 2.383535, -1.5592227, -1.5707963, -0.802937]
- name: B
  joints: [0.5, -1.8837762, -2.3951087, 2.383535, -1.5592227, -1.5707962, -3.4545725]
  move: line
  duration: 0.94
  timing: quintic
