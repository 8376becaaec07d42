format: remp-case/1
name: frame_twins
frame: robot_base
workspace:
  x: [-0.36, 0.42]
  y: [-0.76, -0.24]
tolerance:
  position: 0.015
  angle_deg: 10.0
objects:
- name: twin0
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.05, -0.025]
  - [0.05, -0.025]
  - [0.05, 0.025]
  - [-0.05, 0.025]
  height: 0.05
  symmetry: 1
  start: [-0.2, -0.4, 2.8]
  goal: [-0.2, -0.4, 2.8]
- name: twin1
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.05, -0.025]
  - [0.05, -0.025]
  - [0.05, 0.025]
  - [-0.05, 0.025]
  height: 0.05
  symmetry: 1
  start: [0.1, -0.45, -0.4]
  goal: [0.1, -0.45, -0.4]
- name: twin2
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.05, -0.025]
  - [0.05, -0.025]
  - [0.05, 0.025]
  - [-0.05, 0.025]
  height: 0.05
  symmetry: 1
  start: [-0.05, -0.65, -2.9]
  goal: [-0.05, -0.65, -2.9]
- name: twin_slab
  primitives:
  - push
  polygon:
  - [-0.08, -0.05]
  - [0.08, -0.05]
  - [0.08, 0.05]
  - [-0.08, 0.05]
  height: 0.04
  symmetry: 1
  start: [0.25, -0.62, 1.9]
  goal: [0.25, -0.62, 1.9]
meta:
  made_by: tests/perception/record_frames.py
