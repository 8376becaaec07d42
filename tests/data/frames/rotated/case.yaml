format: remp-case/1
name: frame_rotated
frame: robot_base
workspace:
  x: [-0.36, 0.42]
  y: [-0.76, -0.24]
tolerance:
  position: 0.015
  angle_deg: 10.0
objects:
- name: rect_a
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.06, -0.025]
  - [0.06, -0.025]
  - [0.06, 0.025]
  - [-0.06, 0.025]
  height: 0.05
  symmetry: 2
  color: [0.85, 0.25, 0.25]
  start: [-0.22, -0.4, 0.7854]
  goal: [-0.22, -0.4, 0.7854]
- name: rect_b
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.045, -0.02]
  - [0.045, -0.02]
  - [0.045, 0.02]
  - [-0.045, 0.02]
  height: 0.07
  symmetry: 2
  color: [0.25, 0.35, 0.9]
  start: [0.0, -0.37, -1.31]
  goal: [0.0, -0.37, -1.31]
- name: rect_c
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.075, -0.035]
  - [0.075, -0.035]
  - [0.075, 0.035]
  - [-0.075, 0.035]
  height: 0.035
  symmetry: 2
  color: [0.3, 0.8, 0.35]
  start: [0.25, -0.45, 2.93]
  goal: [0.25, -0.45, 2.93]
- name: square
  primitives:
  - pick_place
  - push
  polygon:
  - [-0.035, -0.035]
  - [0.035, -0.035]
  - [0.035, 0.035]
  - [-0.035, 0.035]
  height: 0.06
  symmetry: 4
  color: [0.9, 0.75, 0.2]
  start: [-0.15, -0.63, 0.52]
  goal: [-0.15, -0.63, 0.52]
- name: convex
  primitives:
  - pick_place
  - push
  polygon:
  - [0.04655, 0.03656]
  - [-0.05133, 0.0278]
  - [-0.07069, 0.01753]
  - [-0.0161, -0.03705]
  - [0.04564, -0.0405]
  height: 0.045
  symmetry: 1
  color: [0.7, 0.35, 0.85]
  start: [0.12, -0.62, -2.45]
  goal: [0.12, -0.62, -2.45]
meta:
  made_by: tests/perception/record_frames.py
