# Tetrapod arc walk: forward while turning left, about a centre 600 mm to the left;
# a lowered, slightly pitched body and a custom neutral stance.
name: tetrapod-arc
robot: ../robots/paper-hexapod.yaml
pattern:
  type: tetrapod
body:
  velocity: {x_mm_s: 30.0, yaw_deg_s: 2.8648}   # 30 mm/s / 600 mm = 0.05 rad/s
  height_mm: 85.0
  pose: {pitch_deg: 3.0}
stance:
  LF: {radius_mm: 190.0, angle_deg: 42.0}
  LM: {radius_mm: 170.0, angle_deg: 90.0}
  LR: {radius_mm: 190.0, angle_deg: 138.0}
  RF: {radius_mm: 190.0, angle_deg: -42.0}
  RM: {radius_mm: 170.0, angle_deg: -90.0}
  RR: {radius_mm: 190.0, angle_deg: -138.0}
cycle:
  time_s: 1.5
  count: 3
swing:
  step_height_mm: 25.0
require_static_stability: true
