"""The live link: exports played on a connected servo controller.

``hexaplan play`` streams frames (SSC-32, Maestro) or commands a player (PIC18), and
``hexaplan calibrate`` sets each servo's trim with the robot connected.
"""
