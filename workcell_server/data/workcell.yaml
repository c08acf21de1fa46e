# Workcell computer planner parameters (SI units: m, s, rad). Loaded by
# workcell_server.config.load_workcell_config(); every field is validated at start-up.
# C_t was chosen in closed loop with the real fuzzy onboard planner (deploy.inprocess):
# shipped table1, head_on, crossing, crossing_both_sides, patrol_corridor plus 20 generated
# moving scenes (tests/workcell_server/moving_scenes.py), seeds 0-4, clean link and 200 +- 50 ms
# latency with 10 % loss: 250 runs per value.
#   C_t [s]   clean reached / collisions   impaired reached / collisions   table1 time ratio
#   3         115 / 10                     115 / 10                        1.24-1.26
#   4         125 / 0                      125 / 0                         1.204
#   5         125 / 0                      123 / 2                         1.18
#   6         125 / 0                      122 / 3                         1.135
#   7         (3 seeds) 9 collisions in 150 runs, mostly patrol corridors  1.126
# C_t = 4 s is the only value without a collision; larger values start the avoidance earlier
# (table1 faster) but in a corridor the workcell, which does not know the walls, then steers
# the robot into the narrow lane beside the patrolling AGV.

# [s] C_t: the workcell starts coordinating a robot when its smallest approaching
# collision index C_i(t) drops below this value.
c_threshold_s: 4.0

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

# [s] how long a subgoal stays valid after the time it takes effect.
valid_for_s: 0.3

# keep turning to the side first chosen against the same obstacle while the episode lasts
# (the two mirror turns of a head-on meeting are nearly tied; flipping between them under
# link delay makes the robot weave into the obstacle).
commit_side: true
