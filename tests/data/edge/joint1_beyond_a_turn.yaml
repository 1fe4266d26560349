# A UR10 taught near the top of joint 1 (6.0 and 6.147 rad), an arc whose middle carries joint 1 past 2 pi:
# refused at the farthest row out, 6.376 rad at t = 3.16 s, first out at t = 2.5 s.
version: 1
name: joint1-beyond-a-turn
robot: {model: ur10}
cart:
  limits: [0, 1.0]
singularity: {radius: 0.2}
planner: {step: 0.02}
waypoints:
- name: A
  joints: [0.5, 6.0, -1.3, 1.7, -1.97, -1.5708, 0.0]
- name: C
  joints: [0.5, 6.14715386, -0.89425835, 1.08832855, -1.76407091, -1.57076246, 0.04715385]
  move: arc
  via: [1.4094505060502978, 0.24912118303508726, 0.4018413864059565]
  duration: 6.0
