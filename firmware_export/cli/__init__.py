"""The ``hexaplan`` command line.

Argument parsing, one module per command, and the lines the commands print. Only this
package spells command-line flags.
"""

import sys

__all__ = ["main"]


def main() -> int:
    """The ``hexaplan`` console entry point.

    Ctrl-C while the command line's own modules import is one line and exit 130, as it is
    anywhere later (:func:`firmware_export.cli.main.main`).
    """
    try:
        from firmware_export.cli.main import run_program
    except KeyboardInterrupt:
        print("hexaplan: interrupted (nothing half-written)", file=sys.stderr)
        return 130
    run_program()
