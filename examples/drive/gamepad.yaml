# The gamepad mapping of `hexaplan drive --input gamepad` (docs/drive.md): this file is the
# default, written out; give your own with --gamepad-map FILE.yaml (any key left out keeps
# its default). Numbers are SDL's for an Xbox-style pad; `pygame` lists a pad's axes and
# buttons as you move them (docs/drive.md says how).
axes: {vx: 1, vy: 0, yaw: 3}          # left stick up/down, left/right; right stick left/right
invert: {vx: true, vy: true, yaw: true}   # SDL: up and left are -1; forward, left, ccw are +
deadzone: 0.15                        # of the stick's travel; beyond it the command rises from 0
buttons: {deadman: 4, quit: 7, faster: 3, slower: 0}   # LB held to move; start ends; Y/A speed
# max_speed_mm_s: 120                 # full travel (default: the bank's fastest walk)
# max_yaw_deg_s: 30                   # full travel (default: the bank's fastest turn)
