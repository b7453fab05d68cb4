# Turn on the spot: tripod, the body yawing 12 degrees per cycle about its centre.
name: turn-on-the-spot
robot: ../robots/paper-hexapod.yaml
pattern:
  type: tripod
body:
  stride: {yaw_deg: 12.0}
cycle:
  time_s: fastest
  count: 5
swing:
  step_height_mm: 30.0
require_static_stability: true
