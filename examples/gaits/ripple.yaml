# Ripple: each side walks a rear-to-front wave, the two sides half a cycle apart.
name: ripple
robot: ../robots/paper-hexapod.yaml
pattern:
  type: ripple
body:
  velocity: {x_mm_s: 40.0}
cycle:
  time_s: 1.5
  count: 3
swing:
  step_height_mm: 25.0
require_static_stability: true
