"""The ``hexaplan`` command line.

Argument parsing, one module per command, and the lines the commands print. Only this
package spells command-line flags.
"""
