format: remp-case/1
name: frame_touching
frame: robot_base
workspace:
  x: [-0.36, 0.42]
  y: [-0.76, -0.24]
tolerance:
  position: 0.015
  angle_deg: 10.0
objects:
- name: red_box
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.05, -0.03]
  - [0.05, -0.03]
  - [0.05, 0.03]
  - [-0.05, 0.03]
  height: 0.05
  symmetry: 2
  color: [0.85, 0.2, 0.2]
  start: [-0.2, -0.4, 0.0]
  goal: [-0.2, -0.4, 0.0]
- name: blue_box
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.04, -0.04]
  - [0.04, -0.04]
  - [0.04, 0.04]
  - [-0.04, 0.04]
  height: 0.05
  symmetry: 4
  color: [0.2, 0.3, 0.85]
  start: [-0.10950000000000001, -0.4, 0.0]
  goal: [-0.10950000000000001, -0.4, 0.0]
- name: orange_slab
  primitives:
  - push
  polygon:
  - [-0.07, -0.045]
  - [0.07, -0.045]
  - [0.07, 0.045]
  - [-0.07, 0.045]
  height: 0.03
  symmetry: 2
  color: [0.9, 0.55, 0.15]
  start: [-0.05, -0.62, 0.0]
  goal: [-0.05, -0.62, 0.0]
- name: orange_tower
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.03, -0.025]
  - [0.03, -0.025]
  - [0.03, 0.025]
  - [-0.03, 0.025]
  height: 0.08
  symmetry: 2
  color: [0.92, 0.6, 0.2]
  start: [0.0505, -0.62, 0.0]
  goal: [0.0505, -0.62, 0.0]
- name: green_hex
  primitives:
  - pick_place
  - push
  polygon:
  - [0.04, 0.0]
  - [0.020000000000000004, 0.034641016151377546]
  - [-0.01999999999999999, 0.034641016151377546]
  - [-0.04, 4.898587196589413e-18]
  - [-0.020000000000000018, -0.03464101615137754]
  - [0.019999999999999973, -0.03464101615137756]
  height: 0.06
  symmetry: 6
  color: [0.25, 0.75, 0.3]
  start: [-0.10950000000000001, -0.4805, 1.5707963267948966]
  goal: [-0.10950000000000001, -0.4805, 1.5707963267948966]
meta:
  made_by: tests/perception/record_frames.py
