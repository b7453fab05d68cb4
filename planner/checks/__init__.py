"""Checks of a plan: servo limits (speed, acceleration, joint limits, pulse range), clearance
and quasi-static torques.
"""
