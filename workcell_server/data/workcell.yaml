# Workcell computer planner parameters (SI units: m, s, rad). Loaded by
# workcell_server.config.load_workcell_config(); every field is validated at start-up.
# The defaults were chosen with workcell_server.closed_loop (heading-gain 5 1/s agent) on
# table1, head_on, crossing, crossing_both_sides and patrol_corridor, each with 0 s and 0.2 s
# report delay: C_t = 7 s is the only value of 3..10 s with no collision with a moving
# obstacle in any of those runs (3-5 s hit crossing obstacles, 8-10 s too under delay, or
# are slow: table1 34 s at 10 s); table1 takes 24.4-25.2 s (bound 23 s, limit 26.45 s) with
# 0.52-0.75 m clearance. patrol_corridor still hits the corridor wall at C_t >= 6 s: walls
# are the robot's own (Sec. II) job, the workcell planner does not know them.

# [s] C_t: the workcell starts coordinating a robot when its smallest approaching
# collision index C_i(t) drops below this value.
c_threshold_s: 7.0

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
