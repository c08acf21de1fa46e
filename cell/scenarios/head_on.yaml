# Moving test: one obstacle drives straight down the robot's path toward it.
version: 1
name: head_on
description: One obstacle approaching head-on along the robot's straight 10 m path.
dt: 0.1              # [s] control period, one world tick
duration: 75         # [s] sim time limit (3x the 25 s straight-line lower bound)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
robots:
  - id: amr1
    start: [0.0, 0.0]    # [m]
    heading: 0           # [deg]
    goal: [10.0, 0.0]    # [m]
    max_speed: 0.4       # [m/s]
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2]
    radius: 0.25         # [m]
obstacles:
  - id: oncoming
    start: [12.0, 0.0]   # [m] beyond the goal
    heading: 180         # [deg] toward the robot; centres would meet at t ~ 17 s
    speed: 0.3           # [m/s]
    radius: 0.3          # [m]
walls: []
