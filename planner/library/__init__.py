"""A motion library planned.

Every move, transition and pose blend as a segment of servo frames, and sequences of them.
"""
