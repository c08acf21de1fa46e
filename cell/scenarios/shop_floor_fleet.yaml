# A production shift on a machining floor: four AMRs carry 24 transport jobs (tools and blanks)
# from the set-up station's two ports to eight machines, dispatched by the workcell computer,
# among two AGVs on known routes, a forklift and two people.
#
#   y [m]  0.0-4.0 south aisle (agv1) | 4.0-5.8 row A (m1-m4) | 5.8-10.2 main aisle (ports on both
#          sides, y = 6.5 and 9.5) | 10.2-12.0 row B (m5-m8) | 12.0-16.0 north aisle (agv1, operator2)
#   x [m]  0.0-6.0 set-up bay (ports at the west wall, parking either side of the main aisle) | machines at
#          6-9, 11-14, 16-19, 21-24 | cross aisles X1 9-11 (forklift), X2 14-16, X3 19-21 | 24-28 east aisle
#
# Each job: drive to a set-up port (empty), load 5 s, carry it to the machine's load port, unload 5 s.
# The robots park in the set-up bay when they have nothing to do.
version: 2
name: shop_floor_fleet
description: >-
  A 28 m x 16 m machining floor with eight machines in two rows; four AMRs do 24 transport jobs
  from the set-up station (two ports) to the machines, dispatched by the workcell, among two AGVs
  on known routes, a forklift crossing the main aisle and two people (routes unknown).
dt: 0.1              # [s] control period, one world tick
duration: 1500       # [s] sim time limit (the 24 jobs take about 8 minutes)
seed: 0              # sensor-noise seed, overridden by --seed
goal_tolerance: 0.15 # [m] a station is reached (and docked at) within this
sonar:
  count: 16
  beam_width: 25     # [deg]
  min_range: 0.15    # [m]
  max_range: 5.0     # [m]
  noise_std: 0.01    # [m]
  dropout: 0.0
stations:            # pose: [x, y, heading]: [m, m, deg]
  - {id: setup_a, kind: setup, pose: [1.0, 9.0, 180]}    # set-up bench on the west wall, two ports
  - {id: setup_b, kind: setup, pose: [1.0, 7.0, 180]}
  # machine load ports, 0.7 m in front of the load face, facing the machine
  - {id: m1_port, kind: machine, pose: [7.5, 6.5, 270]}  # row A loads from the main aisle (north face y = 5.8)
  - {id: m2_port, kind: machine, pose: [12.5, 6.5, 270]}
  - {id: m3_port, kind: machine, pose: [17.5, 6.5, 270]}
  - {id: m4_port, kind: machine, pose: [22.5, 6.5, 270]}
  - {id: m5_port, kind: machine, pose: [7.5, 9.5, 90]}   # row B loads from the main aisle (south face y = 10.2)
  - {id: m6_port, kind: machine, pose: [12.5, 9.5, 90]}
  - {id: m7_port, kind: machine, pose: [17.5, 9.5, 90]}
  - {id: m8_port, kind: machine, pose: [22.5, 9.5, 90]}
  # parking in the set-up bay, beside the main aisle's mouth (kind depot): the robots' park places,
  # four north of the aisle and four south of it (room for a fleet of 8)
  - {id: park1, kind: depot, pose: [0.8, 12.2, 270]}
  - {id: park2, kind: depot, pose: [2.2, 12.2, 270]}
  - {id: park3, kind: depot, pose: [3.6, 12.2, 270]}
  - {id: park4, kind: depot, pose: [5.0, 12.2, 270]}
  - {id: park5, kind: depot, pose: [0.8, 3.8, 90]}
  - {id: park6, kind: depot, pose: [2.2, 3.8, 90]}
  - {id: park7, kind: depot, pose: [3.6, 3.8, 90]}
  - {id: park8, kind: depot, pose: [5.0, 3.8, 90]}
machines:            # closed polygons [m]
  - {id: m1, polygon: [[6.0, 4.0], [9.0, 4.0], [9.0, 5.8], [6.0, 5.8]]}        # CNC mill
  - {id: m2, polygon: [[11.0, 4.0], [14.0, 4.0], [14.0, 5.8], [11.0, 5.8]]}    # lathe
  - {id: m3, polygon: [[16.0, 4.0], [19.0, 4.0], [19.0, 5.8], [16.0, 5.8]]}    # grinder
  - {id: m4, polygon: [[21.0, 4.0], [24.0, 4.0], [24.0, 5.8], [21.0, 5.8]]}    # CNC mill
  - {id: m5, polygon: [[6.0, 10.2], [9.0, 10.2], [9.0, 12.0], [6.0, 12.0]]}    # press
  - {id: m6, polygon: [[11.0, 10.2], [14.0, 10.2], [14.0, 12.0], [11.0, 12.0]]} # washer
  - {id: m7, polygon: [[16.0, 10.2], [19.0, 10.2], [19.0, 12.0], [16.0, 12.0]]} # laser cutter
  - {id: m8, polygon: [[21.0, 10.2], [24.0, 10.2], [24.0, 12.0], [21.0, 12.0]]} # bending
robots:              # goal left out: each parks where it starts when it has no job
  - {id: amr1, start: [0.8, 12.2], heading: 270, max_speed: 0.45, max_turn_rate: 100, max_accel: 0.5, radius: 0.25}
  - {id: amr2, start: [2.2, 12.2], heading: 270, max_speed: 0.45, max_turn_rate: 100, max_accel: 0.5, radius: 0.25}
  - {id: amr3, start: [3.6, 12.2], heading: 270, max_speed: 0.45, max_turn_rate: 100, max_accel: 0.5, radius: 0.25}
  - {id: amr4, start: [5.0, 12.2], heading: 270, max_speed: 0.45, max_turn_rate: 100, max_accel: 0.5, radius: 0.25}
schedule:            # 24 jobs, Poisson releases at 360/h (one every 10 s on average), the same every run
  rate_per_h: 360
  seed: 7
  from: [setup_a, setup_b]   # taken in turn
  to: [m1_port, m2_port, m3_port, m4_port, m5_port, m6_port, m7_port, m8_port]  # drawn uniformly
  deadline_s: 300    # [s] after release
  count: 24
  load_s: 5          # [s]
  unload_s: 5        # [s]
obstacles:
  - id: agv1
    kind: agv
    route_known: true                      # the workcell dispatches it
    waypoints: [[7.0, 2.0], [26.0, 2.0], [26.0, 14.0], [10.0, 14.0]]  # south aisle east, up the east aisle, north aisle west
    repeat: patrol
    speed: 0.35
    radius: 0.35
  - id: agv2
    kind: agv
    route_known: true
    waypoints: [[15.0, 1.0], [15.0, 13.0]]   # up and down cross aisle X2, across the main aisle
    repeat: patrol
    speed: 0.3
    radius: 0.35
  - id: forklift1
    kind: forklift
    route_known: true
    waypoints: [[10.0, 15.0], [10.0, 1.0]]   # down cross aisle X1 and back, across the main aisle
    repeat: patrol
    speed: 0.4
    radius: 0.5
  - id: operator1
    kind: person
    route_known: false                     # the workcell sees only its track
    waypoints: [[20.0, 6.3], [20.0, 9.7]]    # crosses the main aisle between m3/m4 and m7/m8
    repeat: patrol
    speed: 0.4
    radius: 0.25
  - id: operator2
    kind: person
    route_known: false
    waypoints: [[12.0, 12.8], [24.0, 12.8]]  # walks the north aisle behind row B
    repeat: patrol
    speed: 0.5
    radius: 0.25
walls:
  - [[0, 0], [28, 0], [28, 16], [0, 16], [0, 0]]
