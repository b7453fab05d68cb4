"""The robot model: the robot file, legs, joints and servos, kinematics and servo calibration.
"""
