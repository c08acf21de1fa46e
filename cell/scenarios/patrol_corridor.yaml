# Moving test: a vehicle patrols back and forth along the corridor the robot must traverse.
version: 1
name: patrol_corridor
description: >-
  A 3 m wide, 12 m long corridor; an AGV patrols along it slightly below the centre line
  (y = 1.3 m), leaving a 1.4 m lane above it for the robot to pass.
dt: 0.1              # [s] control period, one world tick
duration: 90         # [s] sim time limit (~3.5x the 26 s straight-line lower bound)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
robots:
  - id: amr1
    start: [0.8, 1.5]    # [m]
    heading: 0           # [deg] down the corridor (+x)
    goal: [11.2, 1.5]    # [m]
    max_speed: 0.4       # [m/s]
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2]
    radius: 0.25         # [m]
obstacles:
  - id: agv2
    waypoints: [[10.0, 1.3], [2.0, 1.3]]   # [m] starts at the far end, heading toward the robot
    repeat: patrol                          # back and forth
    speed: 0.3                              # [m/s]
    radius: 0.3                             # [m]
walls:
  - [[0, 0], [12, 0], [12, 3], [0, 3], [0, 0]]   # corridor, closed at both ends
