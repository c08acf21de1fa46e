# Workcell computer planner parameters (SI units: m, s, rad). Loaded by
# workcell_server.config.load_workcell_config(); every field is validated at start-up.
# C_t and subgoal_turn_lead_s were chosen together in closed loop with the real fuzzy onboard
# planner (deploy.inprocess): shipped table1, head_on, crossing, crossing_both_sides,
# patrol_corridor plus 20 generated moving scenes (tests/workcell_server/moving_scenes.py),
# seeds 0-4, clean link and 200 +- 50 ms latency with 10 % loss: 250 runs per pair.
# Collisions are out of 125 runs; table1 time ratio (lower bound 23 s) over seeds 0-4.
#   lead [s]   C_t [s]   clean coll   impaired coll   table1 ratio clean / impaired
#   0.1 (=dt)  3         10           10              1.24-1.26
#   0.1        4         0            0               1.204 / 1.204-1.217   (previous default)
#   0.1        5         0            2               1.18
#   0.1        5.5       0            0               1.148 / 1.143-1.165 (min clearance 0.034 m)
#   0.1        6         0            3               1.135   (lead 0.1, C_t 3/5/6: earlier sweep)
#   0.2        4         0            0               1.196 / 1.196-1.209
#   0.2        5         0            1               1.157-1.170 / 1.161-1.174
#   0.2        5.5       0            0               1.143 / 1.135-1.157   <- shipped
#   0.2        6         0            1               1.130-1.135 / 1.139-1.148
#   0.333      4         0            0               1.196-1.200 / 1.196-1.204
#   0.333      5         0            0               1.161-1.170 / 1.152-1.165
#   0.333      5.5       0            0               1.148 / 1.143-1.157 (min clearance 0.019 m)
#   0.333      6         0            3               1.130-1.135 / 1.135-1.148
#   0.5        4         0            1               1.191 / 1.209-1.217
#   0.5        5         0            6 (+1 timeout) 1.161-1.170 / 1.148-1.165
#   0.5        6         5            4 (+3 timeouts) 1.139 / 1.135-1.161
# lead 0.2 / C_t 5.5 also has 0 / 0 collisions on seeds 5-9 (250 more runs); its smallest
# clearance is 0.078 m (crossing_3; 0.032 m there with the previous default).
# Larger C_t starts the avoidance earlier (table1 faster) but in a corridor the workcell, which
# does not know the walls, then steers the robot into the narrow lane beside the patrolling
# AGV; nearly every collision above is in a patrol scene. A longer lead makes the robot follow the
# chosen turn rate (see subgoal_turn_lead_s); 0.5 s adds corridor collisions again.

# [s] C_t: the workcell starts coordinating a robot when its smallest approaching
# collision index C_i(t) drops below this value.
c_threshold_s: 5.5

# [s] collision indices are capped here (inf -> cap) so relative costs stay finite.
c_cap_s: 100.0

# number of forward-speed values in the reachable window
# [max(0, v - a dt), min(v_max, v + a dt)] searched each control period.
speed_grid_size: 11

# number of turn-rate values in [-w_max, w_max]; odd so that "go straight" is a candidate.
turn_grid_size: 21

# [m/s] least-speed-change rule: among candidates that raise C_i, keep those whose |dv| is
# within this tolerance of the smallest |dv|, then take the maximum paper cost.
speed_change_tol_mps: 0.0

# number of control periods each candidate is held for during evaluation (1 = the paper).
horizon: 1

# how C over the horizon steps t+1..t+N is reduced: "min" (worst step, conservative) or
# "end" (the value at t+N only). Identical when horizon == 1.
horizon_reduce: min

# [m] the virtual subgoal is placed this far beyond the robot's next position along its
# next direction of travel (never farther than the goal).
subgoal_lookahead_m: 1.0

# direction of the subgoal from the next position: "heading" (the arc tangent, i.e. the
# heading the chosen control reaches after one period) or "chord" (p_now -> p_next, which
# carries only half of the chosen heading change).
subgoal_direction: heading

# [s] with subgoal_direction "heading" the subgoal lies along theta + omega * lead (theta the
# robot's heading at the time the subgoal takes effect, omega the chosen turn rate); null = one
# control period, the arc tangent at the next position. The fuzzy planner tracks a subgoal at
# jog = 3/s x bearing, so one period (0.1 s) yields only 0.3 omega; 1/3 s would yield omega.
subgoal_turn_lead_s: 0.2

# [s] how long a subgoal stays valid after the time it takes effect.
valid_for_s: 0.3

# keep turning to the side first chosen against the same obstacle while the episode lasts
# (the two mirror turns of a head-on meeting are nearly tied; flipping between them under
# link delay makes the robot weave into the obstacle).
commit_side: true
