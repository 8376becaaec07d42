format: remp-case/1
name: gen_4_a
frame: robot_base
workspace:
  x: [-0.36, 0.42]
  y: [-0.76, -0.24]
tolerance:
  position: 0.015
  angle_deg: 10.0
objects:
- name: convex0
  primitives:
  - push
  polygon:
  - [-0.03805, -0.05429]
  - [0.04053, -0.0277]
  - [0.08168, 0.02359]
  - [0.0109, 0.06023]
  - [-0.0506, 0.01677]
  - [-0.07307, -0.05543]
  height: 0.0521
  symmetry: 1
  color: [0.945, 0.393, 0.471]
  start: [-0.235628, -0.472, 1.9869919999999999]
  goal: [-0.220949, -0.371647, 2.6533420000000003]
- name: star1
  primitives:
  - pick_place
  polygon:
  - [0.05788, -0.00563]
  - [0.03596, 0.04065]
  - [0.00102, 0.05189]
  - [-0.02023, 0.03794]
  - [-0.06499, 0.02911]
  - [-0.03896, -0.0113]
  - [-0.02537, -0.04967]
  - [0.01186, -0.05909]
  - [0.03192, -0.02899]
  height: 0.0567
  symmetry: 1
  color: [0.286, 0.776, 0.9]
  start: [0.021783, -0.420731, -2.51163]
  goal: [0.222578, -0.30937, 0.659535]
- name: convex2
  primitives:
  - push
  polygon:
  - [0.0467, -0.03316]
  - [0.05522, 0.00424]
  - [0.02551, 0.0398]
  - [0.00819, 0.05058]
  - [-0.01795, 0.05492]
  - [-0.06089, 0.01283]
  - [-0.03309, -0.03836]
  - [0.03135, -0.0539]
  height: 0.0705
  symmetry: 1
  color: [0.549, 0.942, 0.902]
  start: [0.040875, -0.591295, -1.764963]
  goal: [0.023528, -0.343087, 1.876481]
- name: T3
  primitives:
  - pick_place
  polygon:
  - [-0.0468, 0.02171]
  - [-0.0468, -0.00704]
  - [-0.01733, -0.00704]
  - [-0.01733, -0.03447]
  - [0.01733, -0.03447]
  - [0.01733, -0.00704]
  - [0.0468, -0.00704]
  - [0.0468, 0.02171]
  height: 0.0426
  symmetry: 1
  color: [0.809, 0.445, 0.264]
  start: [0.270699, -0.325321, 0.6324969999999999]
  goal: [-0.103673, -0.618149, -1.963377]
meta:
  source: planning.generator
  difficulty: normal
  generator:
    version: 1
    n_objects: 4
    seed: 0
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
  witness_actions: 4
  witness:
  - object: T3
    kind: pick_place
    path:
    - [0.270699, -0.325321, 0.6324969999999999]
    - [-0.103673, -0.618149, -1.963377]
  - object: star1
    kind: pick_place
    path:
    - [0.021783, -0.420731, -2.51163]
    - [0.222578, -0.30937, 0.659535]
  - object: convex2
    kind: push
    path:
    - [0.040875, -0.591295, -1.764963]
    - [0.023528, -0.343087, 1.876481]
  - object: convex0
    kind: push
    path:
    - [-0.235628, -0.472, 1.9869919999999999]
    - [-0.220949, -0.371647, 2.6533420000000003]
  lower_bound_actions: 4
