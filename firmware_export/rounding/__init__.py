"""Rounding planned angles to servo steps: the four modes, the limit-keeping search and the
rounding of a whole motion library.
"""
