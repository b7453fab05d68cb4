"""Inverse kinematics.

The paper's geometric IK, the CasADi IK (compiled through :mod:`planner.ik.native_call`)
and the 18-joint path of a walk.
"""
