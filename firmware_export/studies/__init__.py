"""Studies over a plan: the CasADi plan against the paper's geometric IK, and the paper's
rounding study.
"""
