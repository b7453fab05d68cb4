"""The robot model: robot file, legs, joints, servos, kinematics, servo calibration."""
