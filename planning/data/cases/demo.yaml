format: remp-case/1
name: demo
frame: robot_base
workspace:
  x: [-0.36, 0.42]
  y: [-0.76, -0.24]
tolerance:
  position: 0.015
  angle_deg: 10.0
objects:
- name: ellipse0
  primitives:
  - push
  polygon:
  - [0.099, 0.0]
  - [0.09303, 0.02094]
  - [0.07584, 0.03935]
  - [0.0495, 0.05301]
  - [0.01719, 0.06028]
  - [-0.01719, 0.06028]
  - [-0.0495, 0.05301]
  - [-0.07584, 0.03935]
  - [-0.09303, 0.02094]
  - [-0.099, 0.0]
  - [-0.09303, -0.02094]
  - [-0.07584, -0.03935]
  - [-0.0495, -0.05301]
  - [-0.01719, -0.06028]
  - [0.01719, -0.06028]
  - [0.0495, -0.05301]
  - [0.07584, -0.03935]
  - [0.09303, -0.02094]
  height: 0.0663
  symmetry: 2
  color: [0.836, 0.349, 0.358]
  start: [0.350399, -0.494137, 1.6490609999999997]
  goal: [0.050496, -0.593818, 1.0872729999999997]
- name: convex1
  primitives:
  - push
  polygon:
  - [0.02911, 0.06131]
  - [-0.06698, 0.02991]
  - [-0.08946, -0.01106]
  - [-0.06626, -0.02476]
  - [0.0878, -0.0575]
  height: 0.0523
  symmetry: 1
  color: [0.473, 0.9, 0.915]
  start: [0.105562, -0.605948, 1.9714590000000003]
  goal: [0.118958, -0.403219, 1.048393]
- name: convex2
  primitives:
  - pick_place
  polygon:
  - [0.07922, -0.03635]
  - [0.03736, 0.03025]
  - [-0.01788, 0.04631]
  - [-0.10363, 0.0091]
  - [0.01671, -0.03653]
  - [0.06379, -0.05421]
  height: 0.0394
  symmetry: 1
  color: [0.494, 0.935, 0.591]
  start: [-0.085275, -0.624095, 1.730334]
  goal: [-0.050742, -0.504435, -2.568118]
- name: L3
  primitives:
  - pick_place
  polygon:
  - [-0.01557, -0.01559]
  - [0.07877, -0.01559]
  - [0.07877, 0.00498]
  - [0.01472, 0.00498]
  - [0.01472, 0.04709]
  - [-0.01557, 0.04709]
  height: 0.069
  symmetry: 1
  color: [0.599, 0.592, 0.95]
  start: [-0.003561, -0.478057, -1.255795]
  goal: [-0.107861, -0.625547, -3.105064]
- name: T4
  primitives:
  - pick_place
  polygon:
  - [-0.02588, 0.02015]
  - [-0.02588, -0.00038]
  - [-0.01204, -0.00038]
  - [-0.01204, -0.02954]
  - [0.01204, -0.02954]
  - [0.01204, -0.00038]
  - [0.02588, -0.00038]
  - [0.02588, 0.02015]
  height: 0.0407
  symmetry: 1
  color: [0.321, 0.866, 0.596]
  start: [0.228948, -0.421989, -1.667624]
  goal: [-0.037672, -0.326544, -0.7311559999999999]
meta:
  source: planning.generator
  difficulty: normal
  generator:
    version: 1
    n_objects: 5
    seed: 6
    attempt: 0
    workspace: [-0.36, 0.42, -0.76, -0.24]
    params:
      family_weights: [0.25, 0.2, 0.2, 0.1, 0.1, 0.15]
      diameter_range: [0.05, 0.3]
      diameter_beta: [1.5, 2.5]
      min_side: 0.03
      height_range: [0.03, 0.08]
      density: 600.0
      payload: 0.3
      max_lift_dimension: 0.22
      light_can_push: false
      max_fill: 0.35
      clearance: 0.01
      wall_clearance: 0.005
      push_margin: 0.004
      push_reach: 0.35
      min_move: 0.04
      min_turn_deg: 25.0
      buffer_share: 0.35
      anchor_prob: 0.8
      anchor_spread: 0.03
      cycle_anchor_weight: 6.0
      batch: 48
      rounds: 6
      path_checks: 6
      max_attempts: 200
  witness_actions: 6
  witness:
  - object: convex1
    kind: push
    path:
    - [0.105562, -0.605948, 1.9714590000000003]
    - [0.118958, -0.403219, 1.048393]
  - object: T4
    kind: pick_place
    path:
    - [0.228948, -0.421989, -1.667624]
    - [-0.037672, -0.326544, -0.7311559999999999]
  - object: L3
    kind: pick_place
    path:
    - [-0.003561, -0.478057, -1.255795]
    - [0.145495, -0.278421, -3.030364]
  - object: ellipse0
    kind: push
    path:
    - [0.350399, -0.494137, 1.6490609999999997]
    - [0.050496, -0.593818, 1.0872729999999997]
  - object: convex2
    kind: pick_place
    path:
    - [-0.085275, -0.624095, 1.730334]
    - [-0.050742, -0.504435, -2.568118]
  - object: L3
    kind: pick_place
    path:
    - [0.145495, -0.278421, -3.030364]
    - [-0.107861, -0.625547, -3.105064]
  lower_bound_actions: 6
