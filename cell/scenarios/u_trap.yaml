# Static local-minimum test: a shallow U-shaped cup between the robot and its goal.
version: 1
name: u_trap
description: >-
  A U-shaped cup (2.5 m wide, 1.5 m deep) opening toward the robot, goal straight behind it;
  shallow enough for a reactive planner to slide out round either side.
dt: 0.1              # [s] control period, one world tick
duration: 80         # [s] sim time limit (~3.3x the 24.4 s straight-line lower bound)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
robots:
  - id: amr1
    start: [5.0, 1.0]    # [m]
    heading: 90          # [deg] facing the cup
    goal: [5.0, 8.3]     # [m] straight behind the cup
    max_speed: 0.3       # [m/s]
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2]
    radius: 0.25         # [m]
obstacles: []        # no moving obstacles
walls:               # static polylines [m]; a closed polygon repeats its first point
  - [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]            # boundary box
  - [[3.75, 4.0], [3.75, 5.5], [6.25, 5.5], [6.25, 4.0]]    # the cup, open toward -y
