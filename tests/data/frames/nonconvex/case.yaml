format: remp-case/1
name: frame_nonconvex
frame: robot_base
workspace:
  x: [-0.36, 0.42]
  y: [-0.76, -0.24]
tolerance:
  position: 0.015
  angle_deg: 10.0
objects:
- name: L_big
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.05166, -0.04088]
  - [0.07121, -0.04088]
  - [0.07121, 0.01305]
  - [-0.00079, 0.01305]
  - [-0.00079, 0.0616]
  - [-0.05166, 0.0616]
  height: 0.05
  symmetry: 1
  color: [0.8, 0.3, 0.6]
  start: [-0.22, -0.38, 2.6]
  goal: [-0.22, -0.38, 2.6]
- name: T_shape
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.07186, 0.03805]
  - [-0.07186, -0.00492]
  - [-0.02936, -0.00492]
  - [-0.02936, -0.05923]
  - [0.02936, -0.05923]
  - [0.02936, -0.00492]
  - [0.07186, -0.00492]
  - [0.07186, 0.03805]
  height: 0.045
  symmetry: 1
  color: [0.3, 0.6, 0.85]
  start: [0.05, -0.42, -0.9]
  goal: [0.05, -0.42, -0.9]
- name: star
  primitives:
  - pick_place
  - push
  polygon:
  - [0.0452, 0.00261]
  - [0.05777, 0.02751]
  - [0.01706, 0.05632]
  - [-0.02117, 0.0531]
  - [-0.04431, 0.06307]
  - [-0.05508, 0.02183]
  - [-0.04945, -0.01269]
  - [-0.03078, -0.04372]
  - [-0.01134, -0.06725]
  - [0.02819, -0.05669]
  - [0.0556, -0.0348]
  height: 0.04
  symmetry: 1
  color: [0.9, 0.8, 0.2]
  start: [0.25, -0.62, 1.7]
  goal: [0.25, -0.62, 1.7]
- name: L_small
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.02294, -0.02958]
  - [0.06974, -0.02958]
  - [0.06974, -0.01142]
  - [0.02293, -0.01142]
  - [0.02293, 0.02967]
  - [-0.02294, 0.02967]
  height: 0.06
  symmetry: 1
  color: [0.35, 0.8, 0.45]
  start: [-0.12, -0.63, -2.2]
  goal: [-0.12, -0.63, -2.2]
meta:
  made_by: tests/perception/record_frames.py
