# Tripod walk straight ahead: {LF, RM, LR} and {RF, LM, RR} swing in turn.
name: tripod
robot: ../robots/paper-hexapod.yaml
pattern:
  type: tripod
body:
  stride: {x_mm: 60.0}         # per cycle; with a fastest cycle the speed follows
  height_mm: 90.0
cycle:
  time_s: fastest
  count: 4
  start_from_standing: true
  end_standing: true
swing:
  step_height_mm: 30.0
  profile: smooth
require_static_stability: true
