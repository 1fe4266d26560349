# fast_turn in 1.4 s, then a slow 6 s quintic line back. The flange rests at T3 and so does the cart:
# rows on the joints' speeds that find no law for the first segment must not buy one by letting the
# cart pass T3 moving (the cart has no limits that would make it).
version: 1
name: fast-turn-and-back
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
    duration: 1.4
    timing: quintic
  - name: T4
    joints: [0.45, 0.538408, -1.414102, 1.00815, -4.306436, -1.570796, 1.032388]
    move: line
    duration: 6.0
    timing: quintic
