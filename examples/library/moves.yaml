# A hexapod's repertoire: stand, sit, walk forward and back, crab, turn, change speed and
# change gait, switching on command without stopping (see README, "Motion libraries").
name: moves
robot: ../robots/paper-hexapod.yaml
envelope: ../envelopes/paper-hexapod-tripod.json   # fixed-cycle tripod moves held to it
defaults:                       # merged into every walking move
  pattern: {type: tripod}
  body: {height_mm: 90.0}
  cycle: {time_s: fastest}
  swing: {step_height_mm: 30.0, profile: smooth}
  require_static_stability: true
stand: {}                       # the robot's standing pose
rest: {height_mm: 55.0}         # sitting: the body lowered onto the ground
moves:
  forward: {body: {stride: {x_mm: 60.0}}}
  backward: {body: {stride: {x_mm: -60.0}}}
  crab_left: {body: {stride: {y_mm: 40.0}}}
  crab_right: {body: {stride: {y_mm: -40.0}}}
  turn_left: {body: {stride: {yaw_deg: 12.0}}}
  turn_right: {body: {stride: {yaw_deg: -12.0}}}
  slow_forward:                 # a fixed, slower cycle: a speed change from forward
    body: {stride: {x_mm: 40.0}}
    cycle: {time_s: 1.6}
  fast_forward: {body: {stride: {x_mm: 80.0}}}
  wave_forward:                 # one leg at a time: a pattern change
    pattern: {type: wave}
    body: {stride: {x_mm: 40.0}}
    swing: {step_height_mm: 30.0}
transitions:
  # The pairs that fit the PIC18F46K22's flash beside the player: the tour's, forward to
  # and from backward, slow and fast, and wave to forward (40,118 of 57,344 bytes). Of
  # all 72 ordered pairs, 64 pass every check (8 into or out of wave_forward do not, and
  # are listed with their figures) and take 5,164 frames, 94,640 bytes: `pairs: all`
  # exports them for the streamed targets (ssc32, maestro) and shows the figures for pic18.
  pairs:
    - [forward, turn_left]
    - [turn_left, crab_right]
    - [crab_right, wave_forward]
    - [forward, backward]
    - [backward, forward]
    - [forward, slow_forward]
    - [slow_forward, forward]
    - [forward, fast_forward]
    - [fast_forward, forward]
    - [wave_forward, forward]
  blend_cycles: 1.0
  max_blend_cycles: 3.0
  through_standing: false
sequences:
  tour:
    - {move: forward, cycles: 3}
    - {move: turn_left, cycles: 2}
    - {move: crab_right, cycles: 2}
    - {move: wave_forward, cycles: 2}
