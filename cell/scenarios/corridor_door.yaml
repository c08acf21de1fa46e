# Static test: a 2 m corridor closed by a cross wall with one off-centre 1.2 m door.
version: 1
name: corridor_door
description: >-
  A 2 m wide corridor with a wall across it at x = 6 m holding a 1.2 m door (y 0.2-1.4 m);
  the straight line at y = 1.5 m hits the wall beside the door.
dt: 0.1              # [s] control period, one world tick
duration: 100        # [s] sim time limit (~3x the 33.3 s straight-line lower bound)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
robots:
  - id: amr1
    start: [1.0, 1.5]    # [m]
    heading: 0           # [deg] facing down the corridor (+x)
    goal: [11.0, 1.5]    # [m]
    max_speed: 0.3       # [m/s]
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2]
    radius: 0.25         # [m]
obstacles: []
walls:
  - [[0, 0], [12, 0], [12, 2], [0, 2], [0, 0]]   # corridor, closed at both ends
  - [[6, 0], [6, 0.2]]                           # cross wall below the door
  - [[6, 1.4], [6, 2]]                           # cross wall above the door
