"""The PIC18 players' generated code.

gpasm programs (the walk player and the library player), their playback, the compressed
table's decoder, the C and gpasm tables, and gpasm wrapped.
"""
