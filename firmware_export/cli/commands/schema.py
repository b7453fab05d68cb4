"""``hexaplan schema``: the JSON Schema of the gait spec, robot file or motion library."""

from __future__ import annotations

import argparse

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan schema``; returns the exit code."""
    import json

    from firmware_export.targets import robot_json_schema
    from gaits.spec import gait_json_schema

    if args.kind == "robot":
        schema = robot_json_schema()
    elif args.kind == "library":
        from gaits.library.library_file import library_json_schema

        schema = library_json_schema()
    else:
        schema = gait_json_schema()
    print(json.dumps(schema, indent=2, sort_keys=True))
    return 0
