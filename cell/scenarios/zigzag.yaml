# Static test: a zig-zag passage made of three baffles alternating from floor and ceiling.
version: 1
name: zigzag
description: >-
  Three baffles (x = 3.5, 7, 10.5 m) leave 1.6 m gaps alternately at the top, bottom and top
  of a 6 m tall box, forcing an S-shaped path.
dt: 0.1              # [s] control period, one world tick
duration: 120        # [s] sim time limit (~4x the 29.4 s straight-line lower bound; the
                     #     passage itself is ~1.6x longer than the straight line)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
robots:
  - id: amr1
    start: [1.5, 1.0]    # [m]
    heading: 0           # [deg]
    goal: [12.5, 5.0]    # [m]
    max_speed: 0.4       # [m/s]
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2]
    radius: 0.25         # [m]
obstacles: []
walls:
  - [[0, 0], [14, 0], [14, 6], [0, 6], [0, 0]]   # boundary box
  - [[3.5, 0], [3.5, 4.4]]                       # baffle 1, gap at the top (y 4.4-6)
  - [[7.0, 1.6], [7.0, 6]]                       # baffle 2, gap at the bottom (y 0-1.6)
  - [[10.5, 0], [10.5, 4.4]]                     # baffle 3, gap at the top
