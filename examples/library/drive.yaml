# A drive library: the bank of moves `hexaplan drive` steers the robot with, made from the
# robot's speed envelope (docs/drive.md). Eight headings at half the envelope's speed at
# each, and turning on the spot at half its turn, each way; the transitions between
# neighbours. On a streamed controller (SSC-32, Maestro) `hexaplan drive` plans the commands
# between them ahead, up to `top` of the envelope (continuous mode). Its players stand after 0.5 s without a byte (the drive library's default
# link watchdog).
name: drive
robot: ../robots/paper-hexapod.yaml
envelope: ../envelopes/paper-hexapod-tripod.json
defaults:
  pattern: {type: tripod}
  swing: {step_height_mm: 25.0}     # the clearance kept at every speed (else the envelope's)
stand: {}
drive:
  headings: 8
  speeds: [0.5]
  turns: [0.5]
  top: 0.7
