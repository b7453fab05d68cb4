"""firmware_export: angles -> pulses -> servo steps -> firmware arrays, and the CLI.

The last stage of hexaplan (it imports ``gaits`` and ``planner``). Public API::

    export = export_walk(plan, ("pic18", "arduino"))   # limits rounding, re-plans if needed
    write_files("out/tripod", export.files)            # all-or-nothing folder
    frames, loop = read_export_frames("out/tripod", robot)

Names are imported on first use, so ``import firmware_export`` stays cheap. Functions
named like their module (``quantise.quantise``, ``limit_rounding.limit_rounding``) are
reached through the module.
"""

from gaits.lazy import lazy_exports

__all__ = ["Export", "export_walk", "build_export", "frame_layout", "rounding_comparison",
           "TARGETS", "Quantised", "SEQUENCE_ROUNDING", "FrameLayout",
           "RoundingInfeasibleError", "FrameTable", "frame_table",
           "TargetMemory", "Decoded", "read_export", "read_export_frames", "decode",
           "robot_order", "Comparison", "compare_walk", "PulseRangeError",
           "FlashBudgetError", "QuantisedLimitError", "main"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "Export": "export", "export_walk": "export", "build_export": "export",
    "frame_layout": "export", "rounding_comparison": "export", "TARGETS": "export",
    "Quantised": "quantise", "SEQUENCE_ROUNDING": "quantise", "FrameLayout": "table",
    "RoundingInfeasibleError": "errors", "FrameTable": "table",
    "frame_table": "table", "TargetMemory": "memory", "Decoded": "readback",
    "read_export": "readback", "read_export_frames": "readback", "decode": "readback",
    "robot_order": "readback", "Comparison": "compare", "compare_walk": "compare",
    "PulseRangeError": "errors", "FlashBudgetError": "errors",
    "QuantisedLimitError": "errors", "main": "cli",
})
