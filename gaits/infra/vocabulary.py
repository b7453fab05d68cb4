"""The names every stage and the command line share, as plain tuples (no imports).

The command line offers these as its choices, so ``hexaplan --help`` lists the code's own
names without importing numpy or pydantic.
"""

__all__ = ["LEG_NAMES", "JOINT_NAMES", "BUILT_IN_PATTERNS", "FRAME_UNITS"]

#: The six legs, in robot-file order: left front, middle, rear; right front, middle, rear.
LEG_NAMES: tuple[str, ...] = ("LF", "LM", "LR", "RF", "RM", "RR")
#: A leg's three joints, body outward.
JOINT_NAMES: tuple[str, ...] = ("coxa", "femur", "tibia")
#: The gait patterns with a built-in phase table (a spec may also give a custom one).
BUILT_IN_PATTERNS: tuple[str, ...] = ("tripod", "tetrapod", "ripple", "wave")
#: The units of a frames file's values: degrees, microseconds of pulse, servo steps.
FRAME_UNITS: tuple[str, ...] = ("deg", "us", "step")
