"""Generated code shared by the targets.

C and gpasm tables, the segment table, the PIC18 player's playback, and gpasm wrapped.
"""
