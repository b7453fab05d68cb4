"""Timing: toppra's path profile, time-parameterisation onto servo frames, whole-frame
segments and the sampled servo frames.
"""
