"""The AVR players' generated code.

The Mega's software-PWM player (C and its cycle-counted pulse window), the Uno's PCA9685
player, what they share (commands, routes, the compressed table's decoder), the PROGMEM
tables, and avr-gcc wrapped.
"""
