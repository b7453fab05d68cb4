"""Studies over a plan.

The CasADi plan against the paper's geometric IK, and the paper's rounding study.
"""
