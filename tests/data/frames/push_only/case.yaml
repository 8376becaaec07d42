format: remp-case/1
name: frame_push_only
frame: robot_base
workspace:
  x: [-0.36, 0.42]
  y: [-0.76, -0.24]
tolerance:
  position: 0.015
  angle_deg: 10.0
objects:
- name: slab
  primitives:
  - push
  polygon:
  - [-0.13, -0.08]
  - [0.13, -0.08]
  - [0.13, 0.08]
  - [-0.13, 0.08]
  height: 0.08
  symmetry: 2
  color: [0.55, 0.45, 0.35]
  start: [0.02, -0.5, 0.35]
  goal: [0.02, -0.5, 0.35]
- name: cube
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.03, -0.03]
  - [0.03, -0.03]
  - [0.03, 0.03]
  - [-0.03, 0.03]
  height: 0.05
  symmetry: 4
  color: [0.85, 0.25, 0.25]
  start: [0.1707693204120043, -0.44496490190340005, 0.35]
  goal: [0.1707693204120043, -0.44496490190340005, 0.35]
- name: bar
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.055, -0.0175]
  - [0.055, -0.0175]
  - [0.055, 0.0175]
  - [-0.055, 0.0175]
  height: 0.04
  symmetry: 2
  color: [0.25, 0.35, 0.9]
  start: [-0.25, -0.35, -0.4]
  goal: [-0.25, -0.35, -0.4]
- name: blob
  primitives:
  - pick_place
  - push
  polygon:
  - [0.03508, -0.01432]
  - [0.04441, 0.00114]
  - [-0.00194, 0.01882]
  - [-0.04451, 0.01508]
  - [-0.01704, -0.01916]
  height: 0.055
  symmetry: 1
  color: [0.3, 0.8, 0.35]
  start: [-0.22, -0.66, 1.1]
  goal: [-0.22, -0.66, 1.1]
meta:
  made_by: tests/perception/record_frames.py
