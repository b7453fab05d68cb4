"""The motion library.

Its YAML file, its walking moves, and the foot paths that join them (transitions between
loops, body blends, pose blends).
"""
