# Static test: a 10 m room with eight small boxes and posts, at least 1.2 m apart.
version: 1
name: cluttered_room
description: >-
  A 10 x 10 m room with eight box and post obstacles (closed polygons); the diagonal from
  start to goal runs into a post and then the central box.
dt: 0.1              # [s] control period, one world tick
duration: 120        # [s] sim time limit (~3.2x the 37.7 s straight-line lower bound)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
robots:
  - id: amr1
    start: [1.0, 1.0]    # [m]
    heading: 45          # [deg] facing the goal
    goal: [9.0, 9.0]     # [m]
    max_speed: 0.3       # [m/s]
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2]
    radius: 0.25         # [m]
obstacles: []
walls:
  - [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]                  # room
  - [[4.6, 4.6], [5.4, 4.6], [5.4, 5.4], [4.6, 5.4], [4.6, 4.6]]  # central box 0.8 m
  - [[2.8, 2.2], [3.3, 2.2], [3.3, 2.7], [2.8, 2.7], [2.8, 2.2]]  # post 0.5 m
  - [[1.8, 5.0], [2.4, 5.0], [2.4, 5.6], [1.8, 5.6], [1.8, 5.0]]  # box 0.6 m
  - [[6.6, 2.6], [7.2, 2.6], [7.2, 3.2], [6.6, 3.2], [6.6, 2.6]]  # box 0.6 m
  - [[7.2, 6.4], [7.8, 6.4], [7.8, 7.0], [7.2, 7.0], [7.2, 6.4]]  # box 0.6 m
  - [[4.0, 7.6], [4.5, 7.6], [4.5, 8.1], [4.0, 8.1], [4.0, 7.6]]  # post 0.5 m
  - [[8.0, 1.2], [8.5, 1.2], [8.5, 1.7], [8.0, 1.7], [8.0, 1.2]]  # post 0.5 m
  - [[5.8, 8.2], [6.4, 8.2], [6.4, 8.8], [5.8, 8.8], [5.8, 8.2]]  # box 0.6 m, near the goal
