# The paper's Table I experiment (Kim & Lee), converted from mm to m.
version: 2
name: table1
description: >-
  The paper's Table I: one AMR driving 6.9 m north past four moving obstacles in open space.
dt: 0.1              # [s] control period, one world tick
duration: 90         # [s] sim time limit (~3.9x the 23 s straight-line lower bound)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
sonar:               # the defaults, spelled out
  count: 16          # sensors evenly spaced around the rim, sensor 0 facing forward
  beam_width: 25     # [deg] full cone
  min_range: 0.15    # [m]
  max_range: 5.0     # [m]
  noise_std: 0.01    # [m]
  dropout: 0.0       # probability that a reading returns max_range
robots:
  - id: amr1
    start: [3.0, 0.1]    # [m] (3000, 100) mm
    heading: 90          # [deg] facing +y
    goal: [3.0, 7.0]     # [m] (3000, 7000) mm
    max_speed: 0.3       # [m/s] 300 mm/s
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2] not in the paper; a plausible drive limit
    radius: 0.25         # [m] not in the paper
# Headings: the paper's "direc." column (180, 130, 250, 110 deg) read from +x would send every
# obstacle away from the robot; read from the robot's initial heading (+y) all four move toward
# its path, matching "four objects were detected moving toward the robot". Stored here as
# standard headings CCW from +x = direc + 90 deg. obs1 then meets the robot head-on near
# y = 3.0 m at t = 9.8 s (centres), first contact at t = 8.8 s.
# The paper's workcell knows the moving obstacles' paths: each moves straight on at its speed
# (route_known; with --workcell-knows tracks the workcell has their tracks only).
obstacles:
  - id: obs1
    start: [3.0, 5.0]    # [m]
    heading: 270         # [deg] direc 180 + 90: straight down the robot's path
    speed: 0.2           # [m/s]
    radius: 0.25         # [m]
    route_known: true    # its straight path
  - id: obs2
    start: [7.0, 6.0]
    heading: 220         # direc 130 + 90
    speed: 0.31
    radius: 0.25
    route_known: true
  - id: obs3
    start: [-2.0, 5.5]
    heading: 340         # direc 250 + 90
    speed: 0.15
    radius: 0.25
    route_known: true
  - id: obs4
    start: [8.0, 5.0]
    heading: 200         # direc 110 + 90
    speed: 0.15
    radius: 0.25
    route_known: true
walls: []            # open floor
