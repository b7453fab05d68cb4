"""A motion library planned: every move, transition and pose blend as a segment of servo
frames, and sequences of them.
"""
