"""Rounding planned angles to servo steps.

The four modes, the limit-keeping search and the rounding of a whole motion library.
"""
