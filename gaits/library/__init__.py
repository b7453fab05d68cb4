"""The motion library: its YAML file, its walking moves, and the foot paths that join them
(transitions between loops, body blends, pose blends).
"""
