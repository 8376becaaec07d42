# The REMP paper's published results, which `remp-app reproduce` prints beside ours.
#
# Paper: "Toward Optimal Tabletop Rearrangement with Multiple Manipulation Primitives"
# (ICRA 2024). Protocol: its 40 cases (25 simulated + 15 real), 5 trials each, on a
# 10-core i9, in Python. Copied by hand from the paper's tables as summarised in the
# project's ../shared/DESIGN.md ("Paper's results"); every number names its table, row
# and column. Units: robot_time_s and plan_time_s in seconds (robot time is the paper's
# PyBullet wall-clock, not our kinematic model), completion_pct in percent, actions the
# mean over solved trials. A number the paper's tables do not give (in our sources) is
# left out: the report prints "-" for it. `budget_ours: true` marks a budget the paper
# does not give (the report says so).
schema: remp-paper-results/1
paper: "Toward Optimal Tabletop Rearrangement with Multiple Manipulation Primitives (REMP), ICRA 2024"
protocol: {cases: 40, trials: 5, cores: 10}
columns:
  robot_time_s: robot time
  completion_pct: completion
  actions: actions
  plan_time_s: planning time per case
rows:
  - key: pmmr-40
    table: I
    row: PMMR-40
    planner: pmmr:paper
    budget_s: 40          # per step
    robot_time_s: 29.17
    completion_pct: 98.0
    actions: 8.90
    plan_time_s: 264.99
  - key: hbfs
    table: I
    row: HBFS
    planner: hbfs:paper
    budget_s: 60          # ours: the paper gives no HBFS budget (its mean use: 30 s)
    budget_ours: true
    robot_time_s: 36.22
    completion_pct: 54.5
    actions: 13.72
    plan_time_s: 30.04
  - key: pmmr-10
    table: II
    row: PMMR-10
    planner: pmmr:paper
    budget_s: 10
    robot_time_s: 35.60
    completion_pct: 94.0
    actions: 10.51
    plan_time_s: 103.6
  - key: pmmr-20
    table: II
    row: PMMR-20
    planner: pmmr:paper
    budget_s: 20
    robot_time_s: 32.46
    completion_pct: 96.0
    actions: 9.86
    plan_time_s: 155.7
  - key: pmmr-60
    table: II
    row: PMMR-60
    planner: pmmr:paper
    budget_s: 60
    robot_time_s: 27.93
    completion_pct: 99.5
    actions: 8.53
    plan_time_s: 358.4
  - key: pmmr-40-depth3
    table: II
    row: PMMR-40, depth 3
    planner: pmmr:paper
    budget_s: 40
    options: {depth: 3}
    robot_time_s: 57.83
    completion_pct: 32.5
    actions: 16.62
    plan_time_s: 641.8
  - key: pmmr-40-no-base-reward
    table: II
    row: PMMR-40, no R_b
    planner: pmmr:paper
    budget_s: 40
    options: {base_reward: false}
    robot_time_s: 32.92
    completion_pct: 94.0
    actions: 9.83
    plan_time_s: 270.7
  - key: pmmr-40-top1
    table: II
    row: PMMR-40, top-k = 1 (Q = the best reward)
    planner: pmmr:paper
    budget_s: 40
    options: {top_k: 1}
    # the top-k ablation's numbers are not in our sources (DESIGN.md lists only depth 3
    # and no R_b): the row runs, the paper's column stays empty
