# Moving test: three obstacles cross the straight path, from both sides, at different times.
version: 1
name: crossing
description: >-
  Open floor; obstacles cross the robot's straight 10 m path from the right (t ~ 7.5 s),
  the left (t ~ 16 s) and the right again (t ~ 21 s).
dt: 0.1              # [s] control period, one world tick
duration: 75         # [s] sim time limit (3x the 25 s straight-line lower bound)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
robots:
  - id: amr1
    start: [0.0, 0.0]    # [m]
    heading: 0           # [deg] facing +x
    goal: [10.0, 0.0]    # [m]
    max_speed: 0.4       # [m/s]
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2]
    radius: 0.25         # [m]
obstacles:
  - id: right1
    start: [3.0, -3.0]   # [m] from the robot's right
    heading: 90          # [deg] +y, crosses y = 0 at t = 7.5 s
    speed: 0.4           # [m/s]
    radius: 0.25         # [m]
  - id: left1
    start: [6.0, 4.0]    # from the left
    heading: 270         # crosses y = 0 at t = 16 s
    speed: 0.25
    radius: 0.3
  - id: right2
    start: [8.5, -3.5]   # from the right
    heading: 90          # crosses y = 0 at t = 20.6 s
    speed: 0.17
    radius: 0.25
walls: []
