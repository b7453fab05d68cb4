"""One module per ``hexaplan`` command.

Each has ``run(args) -> exit code`` and is imported only when its command runs.
"""
