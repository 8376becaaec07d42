# cell.example.yaml: a complete remp-app configuration for the real UR5e cell, every key
# of every section (app/config.py, loaded by app.config.load_config), each with its unit.
# The values are the defaults unless a comment says otherwise; copy it to cell.yaml and
# change what your cell differs in. Walkthrough: docs/real-cell.md.
# Units: metres, seconds, kg, kPa; angles in degrees where the key ends in _deg, else rad.
# Unknown sections or keys are exit 2 naming the file and the key. null = the default.

planning:
  margin: 0.004              # m, safety inflation of the moved object's footprint
  max_actions: null          # actions before a plan stops unsolved; null: max(20, 2 x the case's lower bound)

robot_time:                  # planning.cost.RobotTimeModel: the UR5e's kinematic timing
  home: null                 # [x, y, z] m; null: from cell.home (set home in one place: cell.home)
  home_yaw: null             # rad; null: from cell.home_yaw_deg, else the workspace's rule
  joint_speed: 1.05          # rad/s, slowest joint in a joint-space transit (movej)
  joint_accel: 1.4           # rad/s^2, transit acceleration
  max_joint_rate: 3.0        # rad/s, shoulder pan / last wrist on straight lines (lowered to safety.max_joint_speed)
  max_transit_tool_speed: 0.95   # m/s, cup tip during a transit (lowered to 0.95 x safety.max_tool_speed)
  tool_speed: 0.5            # m/s, straight tool lines (approach, descend, lift, transfer, place, retreat)
  tool_accel: 1.0            # m/s^2
  push_speed: 0.1            # m/s, while dragging an object on the table
  push_accel: 0.5            # m/s^2
  wrist_speed: 1.5           # rad/s, tool yaw rate
  wrist_accel: 3.0           # rad/s^2
  approach_height: 0.13      # m above the table, the pre-grasp point
  lift_clearance: 0.05       # m, carried object's bottom over the tallest top while transferring
  suction_on_s: 0.3          # s, time to build vacuum after contact (the program waits this long)
  suction_off_s: 0.2         # s, time to release
  table_z: -0.02             # m, the table's surface in the base frame (any sign; default 0.0; example: 2 cm below)

perception:                  # perception.config.PerceptionConfig
  pixel_size: 0.002          # m per heightmap pixel
  margin: 0.03               # m, heightmap border around the workspace
  default_workspace: [-0.36, 0.42, -0.76, -0.24]   # m, x_min x_max y_min y_max used without a case
  max_height: 0.3            # m above the table; higher points are ignored
  max_depth: 3.0             # m; farther depths are invalid
  flying_jump: 0.01          # m, depth edges whose flying pixels are dropped; null keeps them
  plane_threshold: 0.004     # m, RANSAC inlier distance of the table plane
  plane_iterations: 300      # RANSAC iterations
  plane_sample: 20000        # points given to RANSAC (seeded subset)
  max_table_offset: 0.03     # m, the fitted plane must pass this close to the table under the workspace centre
  table_band: 0.01           # m, pixels this close to the plane are table
  max_table_extent: 2.0      # m, heightmap extent without a workspace
  seed: 0                    # seed of every random choice in perception
  top_percentile: 90.0       # percent, an object's height is this percentile of its mask's heights
  workspace_tolerance: 0.006 # m, a footprint may leave the workspace by this much
  coarse_step_deg: 5.0       # degrees, coarse yaw step of the pose fit
  fine_step_deg: 1.0         # degrees, fine yaw step
  top_tolerance: 0.012       # m, mask pixels farther than this from the top height are unknown
  min_score: 0.75            # IoU, a match below it is rejected
  sam_checkpoint: null       # path of a SAM/MobileSAM checkpoint (--segmenter sam); null: the sam extra's MobileSAM
  sam_model_type: vit_t      # vit_t (MobileSAM), vit_b, vit_l or vit_h (those need sam_checkpoint)

ur5e:                        # robot.ur.settings.UR5eSettings: the controller
  host: ur5e.example         # your controller's address (no default; --host overrides it)
  primary_port: 30001        # primary interface: URScript in, state out
  dashboard_port: 29999      # dashboard server: bring-up checks, power on, unlock
  suction_pin: 0             # the digital OUTPUT that switches the cup (tool 0-1, standard 0-7)
  suction_tool_output: true  # true: tool output (set_tool_digital_out); false: standard output
  suction_on_value: true     # the output's level that builds vacuum (false: the valve opens on low)
  vacuum_input: 0            # the vacuum switch's digital INPUT (tool 0-1, standard 0-7); default null:
                             # no vacuum sensing (a missed seal or a drop is found by the next observation)
  vacuum_input_tool: true    # true: a tool input; false: a standard input
  vacuum_active_level: true  # the input's level while the cup is sealed (true: high)
  vacuum_settle_s: 0.5       # s after the seal phase the input is given to report the seal (0 to 5)
  connect_timeout_s: 5.0     # s, to connect and receive the first state
  start_timeout_s: 5.0       # s, for a program to report that it started
  program_timeout_s: 120.0   # s, for one action's program to finish
  calibration: null          # path of a remp-calibration/1 file; null: the nominal camera mount
                             # (remp-app calibrate runs only in the simulator: on-arm calibration is planned)
  speed_fraction: 0.25       # (0, 1]: speeds x f, accelerations x f^2 (default 1.0; example: a quarter at first)
  power_on_timeout_s: 60.0   # s, --power-on waits this long for IDLE and again for RUNNING

case_building:               # perception.config.CaseBuildingConfig: cases from two frames
  push_only_above: 0.02      # m^2, larger footprints are push-only
  polygon_tolerance: 0.002   # m, built polygon to its mask's contour
  symmetry_iou: 0.95         # self-overlap that makes a rotation a symmetry
  max_match_cost: 15.0       # a start/goal pair costing more has no counterpart
  shape_scale: 0.5           # scale of the outline (Hu-moment) term in the pair cost
  alike_cost: 1.5            # objects closer than this look alike (paired by least travel)
  speck_area: 0.00015        # m^2, smaller masks are noise
  isolation: 0.02            # m, a small mask this far from every object is an error (too small to handle)
  max_separation: 0.002      # m, touching footprints are shrunk by up to this

cell:                        # app.config.CellConfig: the table area the arm serves
  workspace: [-0.36, 0.42, -0.76, -0.24]   # m, base frame, x_min x_max y_min y_max (required by --robot ur5e)
  home: null                 # [x, y, z] m, cup tip at home; null: 0.45 m above the workspace centre
  home_yaw_deg: null         # degrees, tool yaw at home and at the observe pose; null: the workspace's rule
  observe_height: 0.58       # m, camera above the table at the observe pose

safety:                      # robot.ur.envelope.SafetyEnvelope: every program is checked before it is sent
  box: [-0.50, 0.55, -0.85, -0.10, -0.02, 0.80]   # m, cup tip: x_min x_max y_min y_max z_min z_max (example)
                             # (without box: [-0.95, 0.95, -0.95, 0.95, z_min, 1.0], z_min 0.05 m below robot_time.table_z)
  min_tool_height: 0.0       # m above the table (robot_time.table_z)
  max_tool_speed: 0.8        # m/s, cup tip peak speed (default 1.0)
  max_tool_accel: 3.0        # m/s^2, cup tip peak acceleration (default 4.0)
  max_joint_speed: 2.5       # rad/s, any joint (default pi; the time model's lines slow to it)

recovery:                    # app.run.recovery.RecoveryPolicy: what the run loop does after a fault
  enabled: true              # false: every fault ends the run
  retries_per_action: 2      # recoveries for one action's faults
  retries_per_run: 10        # recoveries in the whole run
  backoff_s: 0.5             # s before the first retry, doubled per retry
  backoff_max_s: 8.0         # s, the longest backoff
  protective_stop_wait_s: 5.5    # s after a protective stop before the unlock
  reconnect_timeout_s: 60.0  # s of reconnect attempts before the run stops
  off_pose_m: 0.02           # m, an object farther than this from its belief is an off_pose fault
  off_pose_deg: 10.0         # degrees (modulo symmetry), the same for yaw
  retry_collisions: false    # true: recover from a collision too (on a real arm it wants a person)
  unlock_protective_stops: false   # true: unlock the run's first stop without contact, cup off

sim_camera:                  # robot.sim.depth_camera_noise.DepthCameraNoise: simulated cells only (sim, ur5e-loopback)
  model: d455                # d455 (noise model) or ideal (the renderer's frame)
  baseline_m: 0.095          # m, stereo baseline
  subpixel_px: 0.08          # px, RMS disparity error
  noise_correlation_px: 1.0  # px, blur that correlates the depth noise (0: white)
  shadow: true               # the stereo shadow removes depth
  edge_jump_m: 0.01          # m, depth step across 3x3 pixels that counts as an edge
  flying_share: 0.3          # share of edge pixels given a mixed depth
  dark_luma: 25.0            # luma 0-255 below which depth drops out ...
  dark_dropout: 0.6          # ... with this probability
  shiny_luma: 250.0          # luma at or above which (a highlight) depth drops out ...
  shiny_dropout: 0.8         # ... with this probability
  color_sigma: 2.0           # colour noise, levels of 255
  extrinsic_rotation_deg: 0.1      # degrees per axis, the simulated mount error
  extrinsic_translation_m: 0.001   # m per axis

suction:                     # robot.suction_model.SuctionModel: the cup's seal and hold
  cups: 1                    # cups sealing together
  cup_diameter_m: 0.016      # m, one cup's seal diameter
  vacuum_kpa: 60.0           # kPa below atmosphere the generator reaches
  safety_factor: 2.0         # holding force over the lift's load
  tilt_tolerance_deg: 10.0   # degrees between the top and the cup axis that still seals
  seal_margin_m: 0.001       # m, the lip must lie this far inside the top's edge
  seal_tolerance_m: 0.003    # m, margin a seal point keeps for perception + execution error (docs/simulator.md, "Seal points"); less anywhere on an object's top: refused
  press_depth_m: 0.003       # m (0 to 0.02) below the perceived top the cup is driven to seal (UR5e cells; default 0)
  press_speed_mps: 0.01      # m/s (0 to 0.05), the speed-limited final approach of that press

calibration:                 # calibration.board.BoardSettings: the printed board (remp-app board), as measured
  square_m: 0.035            # m, a chessboard square on your print (drawn at 35 mm; measure it)
  marker_m: 0.026            # m, an ArUco marker on your print (drawn at 26 mm; measure it)

tool:                        # planning.arm.tool.Tool: the suction tool on the flange (DH frame 6)
  tcp_xyz_m: [0.0, 0.0, 0.125]   # m, the cup tip (TCP) in the flange frame (z > 0; default 0.10)
  tcp_rpy_deg: [0.0, 0.0, 0.0]   # degrees, roll pitch yaw of the TCP frame in the flange frame
  mass_kg: 0.45              # kg (0 to 5; example); 0 (default): no payload is sent, the installation's stays
  cog_m: [0.0, 0.0, 0.05]    # m, the tool's centre of gravity in the flange frame

loopback:                    # robot.ur.loopback.LoopbackSettings: the loopback controller (ur5e-loopback) only
  remote_control: true       # false: Local mode (primary connections dropped)
  robot_mode: RUNNING        # at start: RUNNING, IDLE or POWER_OFF
  power_on_delay_s: 1.0      # s from 'power on' to IDLE
  brake_release_delay_s: 1.0 # s from 'brake release' to RUNNING
  unlock_lockout_s: 5.0      # s after a protective stop the unlock is refused
  camera_mount_offset: null  # the world camera's true mount against the nominal, in the nominal camera frame:
                             # {xyz_m: [dx, dy, dz], rpy_deg: [r, p, y]} (m, degrees, R = Rz(y) Ry(p) Rx(r)); null: none

camera:                      # robot.realsense.CameraSettings: the real cell's RealSense
  serial: null               # the device's serial number as a quoted string; null: the first device found
  width: 848                 # px, both streams
  height: 480                # px
  fps: 30                    # frames per second
  preset: high_accuracy      # a D4xx visual preset; null (default): keep the device's
  warmup_frames: 30          # framesets dropped after the streams start
  settle_frames: 3           # framesets dropped before each capture
  distortion: refuse         # refuse (default) or ignore a non-zero distortion model (frames are pinhole; undistorting is not built)
