"""Generated code shared by the targets.

The segment table and comments every table writer uses; ``pic18`` (the PIC18 players, their
tables, gpasm) and ``avr`` (the AVR players, their tables, avr-gcc); the ROS 2 messages.
"""
