"""Checks of a plan.

Servo limits (speed, acceleration, joint limits, pulse range), clearance and quasi-static
torques.
"""
