# Wave: one leg swings at a time, LR, LM, LF, then RR, RM, RF; five feet always down.
name: wave
robot: ../robots/paper-hexapod.yaml
pattern:
  type: wave
body:
  velocity: {x_mm_s: 20.0}
cycle:
  time_s: 3.0
  count: 2
swing:
  step_height_mm: 25.0
require_static_stability: true
