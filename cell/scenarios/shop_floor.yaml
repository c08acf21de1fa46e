# A machining shop floor (after Kim & Lee's FMS cell): nine machine blocks in three rows of three,
# aisles 2.0-2.4 m wide between the rows, between the columns and along the walls, a set-up bay on
# the left. The AMR leaves the set-up station for the grinder m3's load port; the straight line
# between them cuts through the press m4, so the route turns into the middle aisle (one corner).
#
#   y [m]  0.0-2.1 bottom aisle | 2.1-3.9 row A (m1 m2 m3) | 3.9-6.1 aisle AB (the robot's)
#          6.1-7.9 row B (m4 m5 m6) | 7.9-10.1 aisle BC | 10.1-11.9 row C (m7 m8 m9) | 11.9-14 top aisle
#   x [m]  0.0-4.8 set-up bay | 4.8-7.8 column 1 | 7.8-10.0 cross aisle X1 | 10.0-12.6 column 2
#          12.6-14.8 cross aisle X2 | 14.8-17.8 column 3 | 17.8-20.0 right aisle
#
# Robot route (~16.7 m: 2.6 m down-right out of the bay, 13.7 m east along aisle AB, 0.4 m to the
# port): ~38 s at 0.45 m/s. On the way it meets the forklift crossing at X1 (~21 s), the operator
# shuttling across aisle AB at x = 11.3 m (~26 s), agv2 coming down X2 (~31 s) and agv1 patrolling
# the north lane of aisle AB near the goal (~25-40 s).
version: 2
name: shop_floor
description: >-
  A 20 m x 14 m shop floor with nine machines in a 3 x 3 grid; one AMR drives from the set-up
  station to machine m3's load port round a corner, past two AGVs on known routes, a forklift
  crossing at an intersection and an operator (route unknown) crossing its aisle.
dt: 0.1              # [s] control period, one world tick
duration: 120        # [s] sim time limit (~3x the ~38 s route time)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m]
sonar:               # the defaults, spelled out
  count: 16          # sensors evenly spaced around the rim, sensor 0 facing forward
  beam_width: 25     # [deg] full cone
  min_range: 0.15    # [m]
  max_range: 5.0     # [m]
  noise_std: 0.01    # [m]
  dropout: 0.0       # probability that a reading returns max_range
stations:            # pose: [x, y, heading]: [m, m, deg] the robot's docked pose
  - {id: setup, kind: setup, pose: [1.0, 7.0, 0]}        # set-up bench on the left wall
  - {id: depot, kind: depot, pose: [1.0, 1.2, 180]}      # finished parts, bottom left
  - {id: charger, kind: charger, pose: [1.0, 12.9, 180]} # top left
  # machine load ports, 0.7 m in front of the load face, facing the machine
  - {id: m1_port, kind: machine, pose: [6.3, 4.6, 270]}   # row A loads from aisle AB (north face y = 3.9)
  - {id: m2_port, kind: machine, pose: [11.3, 4.6, 270]}
  - {id: m3_port, kind: machine, pose: [16.3, 4.6, 270]}
  - {id: m4_port, kind: machine, pose: [6.3, 8.6, 270]}   # row B loads from aisle BC (north face y = 7.9)
  - {id: m5_port, kind: machine, pose: [11.3, 8.6, 270]}
  - {id: m6_port, kind: machine, pose: [16.3, 8.6, 270]}
  - {id: m7_port, kind: machine, pose: [6.3, 9.4, 90]}    # row C loads from aisle BC (south face y = 10.1)
  - {id: m8_port, kind: machine, pose: [11.3, 9.4, 90]}
  - {id: m9_port, kind: machine, pose: [16.3, 9.4, 90]}
machines:            # closed polygons [m]: walls to the robots and their sonar
  - {id: m1, polygon: [[4.8, 2.1], [7.8, 2.1], [7.8, 3.9], [4.8, 3.9]]}      # CNC mill 3.0 x 1.8
  - {id: m2, polygon: [[10.0, 2.3], [12.6, 2.3], [12.6, 3.9], [10.0, 3.9]]}  # lathe 2.6 x 1.6
  - {id: m3, polygon: [[14.8, 2.1], [17.8, 2.1], [17.8, 3.9], [14.8, 3.9]]}  # grinder 3.0 x 1.8
  - {id: m4, polygon: [[4.8, 6.1], [7.8, 6.1], [7.8, 7.9], [4.8, 7.9]]}      # press 3.0 x 1.8
  - {id: m5, polygon: [[10.0, 6.3], [12.6, 6.3], [12.6, 7.9], [10.0, 7.9]]}  # washer 2.6 x 1.6
  - {id: m6, polygon: [[14.8, 6.1], [17.8, 6.1], [17.8, 7.9], [14.8, 7.9]]}  # CNC mill 3.0 x 1.8
  - {id: m7, polygon: [[4.8, 10.1], [7.8, 10.1], [7.8, 11.9], [4.8, 11.9]]}  # CNC mill 3.0 x 1.8
  - {id: m8, polygon: [[9.8, 10.1], [12.8, 10.1], [12.8, 11.7], [9.8, 11.7]]} # laser cutter 3.0 x 1.6
  - {id: m9, polygon: [[14.8, 10.1], [17.8, 10.1], [17.8, 11.9], [14.8, 11.9]]} # bending 3.0 x 1.8
robots:
  - id: amr1
    start: [1.0, 7.0]    # [m] at the set-up station
    heading: 0           # [deg] facing into the floor (+x)
    goal: m3_port        # a station id: its position is the goal
    max_speed: 0.45      # [m/s]
    max_turn_rate: 100   # [deg/s]
    max_accel: 0.5       # [m/s^2]
    radius: 0.25         # [m]
# Every route keeps radius + 0.1 m from the machines and the walls (tests/deploy/test_fms_suite.py).
obstacles:
  - id: agv1
    kind: agv
    route_known: true                                # the workcell dispatches it
    waypoints: [[18.9, 12.0], [18.9, 5.5], [15.2, 5.5]]  # [m] down the right aisle, west in aisle AB's north lane
    repeat: patrol                                   # back and forth
    speed: 0.35                                      # [m/s]
    radius: 0.35                                     # [m]
  - id: agv2
    kind: agv
    route_known: true
    waypoints: [[7.0, 9.0], [13.7, 9.0], [13.7, 1.05], [17.0, 1.05]]  # aisle BC east, down X2 across aisle AB
    repeat: patrol
    speed: 0.35
    radius: 0.35
  - id: forklift1
    kind: forklift
    route_known: true                                # on the dispatch board too
    waypoints: [[8.9, 12.95], [8.9, 1.05]]           # straight down X1, crossing aisle AB at ~21 s
    repeat: once
    speed: 0.38
    radius: 0.5
  - id: operator
    kind: person
    route_known: false                               # the workcell sees only its track
    waypoints: [[11.3, 4.3], [11.3, 5.9]]            # shuttles between the lathe m2 and the washer m5
    repeat: patrol
    speed: 0.4
    radius: 0.25
walls:
  - [[0, 0], [20, 0], [20, 14], [0, 14], [0, 0]]    # outer wall
