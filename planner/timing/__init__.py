"""Timing onto servo frames.

toppra's path profile, the time-parameterisation, whole-frame segments and the sampled
servo frames.
"""
