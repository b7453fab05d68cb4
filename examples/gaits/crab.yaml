# Crab walk: tripod straight to the left, the body keeping its heading.
name: crab
robot: ../robots/paper-hexapod.yaml
pattern:
  type: tripod
body:
  velocity: {y_mm_s: 40.0}
cycle:
  time_s: 1.2
  count: 3
swing:
  step_height_mm: 30.0
require_static_stability: true
