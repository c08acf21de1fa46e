# Moving test: one obstacle from the left, one from the right.
version: 1
name: crossing_both_sides
description: >-
  One obstacle crosses the straight path from the left (t ~ 10 s), a slower one from the
  right (t ~ 16 s).
dt: 0.1              # [s] control period, one world tick
duration: 75         # [s] sim time limit (3x the 25 s straight-line lower bound)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
robots:
  - id: amr1
    start: [0.0, 0.0]    # [m]
    heading: 0           # [deg] facing +x, so the left is +y
    goal: [10.0, 0.0]    # [m]
    max_speed: 0.4       # [m/s]
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2]
    radius: 0.25         # [m]
obstacles:
  - id: from_left
    start: [4.0, 4.0]    # [m]
    heading: 270         # [deg] -y, crosses y = 0 at t = 10 s
    speed: 0.4           # [m/s]
    radius: 0.25         # [m]
  - id: from_right
    start: [7.0, -4.0]
    heading: 90          # +y, crosses y = 0 at t = 16 s
    speed: 0.25
    radius: 0.25
walls: []
