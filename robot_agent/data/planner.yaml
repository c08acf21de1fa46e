# Onboard fuzzy planner parameters (Kohonen map + fuzzy steering/speed), loaded by
# robot_agent.config.load_config into frozen models and validated once.
# Units: SI (m, s, m/s) except keys ending in _deg, which are degrees (converted on load).
# Sector / term order is always right to left: index 0 = -90 deg (right), 6 = +90 deg (left).

som:
  rows: 10                    # map height [nodes]
  cols: 10                    # map width [nodes]
  weights_file: som_weights.npz  # in robot_agent/data/, written by `python -m deploy.tuning.train_som`
  train:
    samples: 12000            # generated readings (a fifth is held back for the error report)
    holdout_fraction: 0.2
    epochs: 4                 # passes over the training readings
    lr_start: 0.5             # learning rate, decays exponentially to lr_end
    lr_end: 0.01
    sigma_start: 4.0          # Gaussian neighbourhood radius [nodes], decays to sigma_end
    sigma_end: 0.6
    seed: 7                   # seed of the shipped weights

sectors:
  centres_deg: [-90, -60, -30, 0, 30, 60, 90]   # steering sector directions (Fig. 2)
  corridor_margin_m: 0.07     # clearance added to the robot radius for a sector's swept corridor [m]
  arc_points: 7               # points modelled across each sonar cone
  live_blend: 0.5             # 0 = pure pattern depth; the live depth only ever lowers the result

# Safety of a steering sector: linguistic terms over its free depth [m]; the safety value
# t(T_m) in [0, 1] is the membership-weighted mean of the term values. Speed uses the same
# term set (paper Sec. III), with its own value per term (speed.term_speed_fraction).
safety:
  terms:
    - {name: danger,  mf: [0.0, 0.0, 0.12, 0.45]}
    - {name: low,     mf: [0.12, 0.45, 0.45, 1.0]}
    - {name: medium,  mf: [0.45, 1.0, 1.0, 2.0]}
    - {name: high,    mf: [1.0, 2.0, 2.0, 3.5]}
    - {name: safe,    mf: [2.0, 3.5, 100.0, 100.0]}
  values: [0.0, 0.2, 0.45, 0.75, 1.0]
  # Pass-through bound: steering out to a sector sweeps the sectors between it and the
  # heading, so its safety is capped at min over those j of t_j + pass_slack * |j - m|. An
  # open sector behind a blocked one (the far side of a corner being rounded) then no
  # longer pulls the centre of area across the corner. 1 = off.
  pass_slack: 0.4
  # Tie-break: when the front sector is not safe, a wall dead ahead is passed on one side
  # instead of being averaged into "straight on": the right sectors keep (1 - tie_break *
  # (1 - t_front) * p) of their safety and the left ones (1 - tie_break * (1 - t_front) *
  # (1 - p)), where p = clip(0.5 + 0.5 * (diff / tie_break_open_span_m + bias), 0, 1) is how
  # much the robot passes on the left, diff [m] the mean range of the front-left sonars
  # (+22.5..+67.5 deg) minus that of the front-right ones, and bias = +tie_break_bias for
  # tie_break_side left (- for right). So the more open side wins; on a tie the robot keeps
  # to tie_break_side, which is what carries it out of a U trap along one wall. Span 0 =
  # always tie_break_side (p = 1 or 0). Off in open space where t_front = 1.
  tie_break: 1.0
  tie_break_side: left
  tie_break_bias: 0.3
  tie_break_open_span_m: 2.0
  reach_margin_m: 0.0         # a sector free to this far beyond the target is fully safe [m]

# Dead-reckoning sector (Fig. 3): direction to the target relative to the heading [deg].
dead_reckoning:
  terms:
    - {name: RB, mf: [-180, -180, -90, -60]}
    - {name: RM, mf: [-90, -60, -60, -30]}
    - {name: RS, mf: [-60, -30, -30, 0]}
    - {name: ZE, mf: [-30, 0, 0, 30]}
    - {name: LS, mf: [0, 30, 30, 60]}
    - {name: LM, mf: [30, 60, 60, 90]}
    - {name: LB, mf: [60, 90, 180, 180]}

# Turning (steering direction) output terms: vertex values theta_n [deg].
output:
  names: [TRB, TRM, TRS, TZE, TLS, TLM, TLB]
  vertices_deg: [-90, -60, -30, 0, 30, 60, 90]
  turn_gain_per_s: 2.5        # jog rate = gain * steering direction, clipped to the max turn rate [1/s]

# Rule base: rules[l][m] = output term when the target is in dead-reckoning term l and
# steering sector m is safe; weights[l][m] = strength of that rule (mu_R).
inference:
  aggregate: sum_dr_terms     # "sum_dr_terms": COA over 7 components per active DR term (paper's
                              # jograte); "max": one component per output term (max over all rules)
  rules:
    - [0, 1, 2, 3, 4, 5, 6]
    - [0, 1, 2, 3, 4, 5, 6]
    - [0, 1, 2, 3, 4, 5, 6]
    - [0, 1, 2, 3, 4, 5, 6]
    - [0, 1, 2, 3, 4, 5, 6]
    - [0, 1, 2, 3, 4, 5, 6]
    - [0, 1, 2, 3, 4, 5, 6]
  weights:
    - [1.00, 0.80, 0.60, 0.42, 0.30, 0.22, 0.16]
    - [0.80, 1.00, 0.80, 0.60, 0.42, 0.30, 0.22]
    - [0.60, 0.80, 1.00, 0.80, 0.60, 0.42, 0.30]
    - [0.42, 0.60, 0.80, 1.00, 0.80, 0.60, 0.42]
    - [0.30, 0.42, 0.60, 0.80, 1.00, 0.80, 0.60]
    - [0.22, 0.30, 0.42, 0.60, 0.80, 1.00, 0.80]
    - [0.16, 0.22, 0.30, 0.42, 0.60, 0.80, 1.00]

speed:
  term_speed_fraction: [0.0, 0.25, 0.55, 0.85, 1.0]  # speed per safety term, fraction of max speed
  brake_decel_mps2: 0.35      # stop-within-free-depth law on the live forward corridor [m/s^2]
  brake_margin_m: 0.05        # depth kept free when stopped [m]
  goal_decel_mps2: 0.4        # v <= sqrt(2 a d_goal) near the final goal [m/s^2]
  goal_stop_m: 0.03           # distance short of the goal where the speed law reaches 0 [m]
  min_goal_speed_mps: 0.03    # creep speed kept until inside goal_stop_m [m/s]

# Tracking a workcell subgoal (while one is held; the agent then passes speed_cap_mps). The
# dead-reckoning input is the direction phi to the subgoal; the fuzzy inference is run as
# always and its deviation from the open-space answer, correction = steer(phi, safeties) -
# steer(phi, all safe), is what the static surroundings ask for. The jog rate is
# turn_gain_per_s * (phi + correction): the prescribed direction is matched crisply in the
# open and bent by the onboard avoidance near walls.
subgoal:
  turn_gain_per_s: 3.0        # [1/s]
  sector_speed: false         # false: the advised speed, capped by the braking law only
