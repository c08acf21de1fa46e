version: 1
name: two_robots
description: Two AMRs swapping ends of an open floor while a cart crosses between them; the workcell treats each robot as a moving obstacle of the other.
dt: 0.1              # [s] control period
duration: 80         # [s] ~3x the 26.7 s lower bound
seed: 0
goal_tolerance: 0.15
robots:
  - id: amr1
    start: [1.0, 5.0]
    heading: 0
    goal: [9.0, 5.0]
    max_speed: 0.3
    max_turn_rate: 100
    max_accel: 0.5
    radius: 0.25
  - id: amr2
    start: [9.0, 5.2]
    heading: 180
    goal: [1.0, 5.2]
    max_speed: 0.3
    max_turn_rate: 100
    max_accel: 0.5
    radius: 0.25
obstacles:
  - id: cart
    start: [5.0, 0.5]
    heading: 90
    speed: 0.25
    radius: 0.3
walls:
  - [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]
