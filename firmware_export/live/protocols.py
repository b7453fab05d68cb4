"""The live link's protocols: their names, what each plays, and its default baud rate.

Plain data (no imports): the command line offers these names as ``--target`` choices.
"""

__all__ = ["PROTOCOLS", "PLAYERS", "STREAMS", "CALIBRATE_PROTOCOLS", "BAUDS"]

#: The live protocols and the export target each streams (or commands).
PROTOCOLS = {"ssc32": "ssc32", "maestro": "maestro", "pic18-player": "pic18-player",
             "avr-player": "avr-player", "pca9685-player": "pca9685-player"}
#: The protocols of library players: command bytes out, reported segments in.
PLAYERS = ("pic18-player", "avr-player", "pca9685-player")
#: The stream file of each streamed protocol.
STREAMS = {"ssc32": ".ssc32.txt", "maestro": ".maestro.bin"}
#: The protocols calibration sets single pulses with (a library player takes commands only).
CALIBRATE_PROTOCOLS = tuple(STREAMS)
#: Each protocol's default baud rate: 115200 for the SSC-32 and Maestro (a frame of 18
#: servos takes 12 ms and 3.4 ms there; at their factory 9600 it would not fit 20 ms), the
#: library players' UARTs (the PIC18's EUSART, the ATmega2560's and ATmega328P's USART0).
BAUDS = {"ssc32": 115200, "maestro": 115200, "pic18-player": 57600, "avr-player": 57600,
         "pca9685-player": 57600}
