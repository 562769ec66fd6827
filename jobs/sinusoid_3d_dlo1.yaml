# DLO1 (black branched SDLO), 3D sinusoid, camera moved (thesis 6.5).
# HSV thresholds: thesis tables 6.1 and 6.13. Depth band: table 6.13's near limit; its far
# limit 0.65 m cut off the trough the DLO sags into below the right gripper here (0.68 m from
# the camera at the end of the path, the table from 0.70 m): 0.69 m takes the whole DLO in.
name: sinusoid_3d_dlo1
description: DLO1 (black branched SDLO), 3D sinusoid, camera moved (thesis 6.5)
experiment: sinusoid_3d
dlo: DLO1
motion:
  instruction: MoveJ
  speed_mm_s: 40.0
  orientation_speed_deg_s: 10.0
  zone_mm: 10.0
  hold_s: 2.0
grip_offsets:
  right_mm: [-20.0, -20.0, 10.0]
  left_mm: [-10.0, 25.0, 0.0]
path:
  right:
  - position_mm: [400, -278.2, 150]
    orientation_q: [0.0, 0.707107, 0.707107, 0.0]
  - position_mm: [400, -219.3, 70]
    orientation_q: [0.212631, -0.67438, -0.67438, -0.212631]
  left:
  - position_mm: [400, 278.2, 150]
    orientation_q: [0.0, 0.707107, 0.707107, 0.0]
  - position_mm: [400, 219.3, 260]
    orientation_q: [0.212631, -0.67438, -0.67438, -0.212631]
camera:
  source: sim
  width_px: 848
  height_px: 480
  fps: 30
  frame_timeout_s: 1.0
  pose_base:
    position_m: [0.31, 0.0, 0.71]
    look_at_m: [0.34, 0.0, 0.0]
    image_right_base: [0.0, 1.0, 0.0]
tracker:
  depth_band_m: [0.38, 0.69]
  hsv_lower: [0, 0, 0]
  hsv_upper: [179, 255, 53]
robot:
  address: sim
  controller: virtual
  port: 1025
calibration:
  marker:
    dictionary: DICT_4X4_50
    marker_id: 0
    size_m: 0.1
    position_base_m: [0.205, 0.0, -0.005]
  frames: 10
scene:
  seed: 1
  held_length_m: 0.62
  robot_error_mm: [0.8, 0.8, 2.5]
  distractors: []
  occluders: []
