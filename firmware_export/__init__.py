"""firmware_export: angles -> pulses -> servo steps -> firmware arrays, and the CLI.

The last stage of hexaplan (it imports ``gaits`` and ``planner``). Public API::

    export = export_walk(plan, ("pic18", "arduino"))   # limits rounding, re-plans if needed
    write_files("out/tripod", export.files)            # all-or-nothing folder
    frames, loop = read_export_frames("out/tripod", robot)
    export = export_library(library_plan)              # every segment, with its table
    result = tune("examples/gaits/tripod.yaml")         # the fastest variant (tuning)

Names are imported on first use, so ``import firmware_export`` stays cheap. Functions
named like their module (``quantise.quantise``, ``limit_rounding.limit_rounding``) are
reached through the module.
"""

from typing import TYPE_CHECKING

from gaits.infra.lazy_exports import lazy_exports

_MODULES = {
    ".export": ("Export", "export_walk", "build_export", "rounding_comparison",),
    ".targets": ("target_names", "get_target", "register", "robot_json_schema",),
    ".targets.base": ("Target", "TargetJob", "Grid", "ControllerError",),
    ".rounding.quantise": ("Quantised",),
    ".rounding.modes": ("SEQUENCE_ROUNDING",),
    ".table": ("FrameLayout", "FrameTable", "SegmentRow", "frame_table", "frame_layout",),
    ".errors": ("RoundingInfeasibleError", "PulseRangeError", "FlashBudgetError",
        "QuantisedLimitError",),
    ".memory": ("TargetMemory",),
    ".readback": ("Decoded", "read_export", "decode", "robot_order",),
    ".verified_export": ("VerifiedExport", "read_export_frames", "read_export_segments",
                         "read_verified", "verify_export",),
    ".studies.compare": ("Comparison", "compare_walk",),
    ".tuning": ("tune", "TuneSettings", "TuneResult", "envelope", "EnvelopeSettings",
                "tune_files", "envelope_files",),
    ".library_export": ("LibraryExport", "SequenceExport", "export_library", "export_sequence",),
}
if TYPE_CHECKING:  # what mypy and editors see; _MODULES serves the same names lazily
    from .errors import (
        FlashBudgetError,
        PulseRangeError,
        QuantisedLimitError,
        RoundingInfeasibleError,
    )
    from .export import Export, build_export, export_walk, rounding_comparison
    from .library_export import LibraryExport, SequenceExport, export_library, export_sequence
    from .memory import TargetMemory
    from .readback import Decoded, decode, read_export, robot_order
    from .rounding.modes import SEQUENCE_ROUNDING
    from .rounding.quantise import Quantised
    from .studies.compare import Comparison, compare_walk
    from .table import FrameLayout, FrameTable, SegmentRow, frame_layout, frame_table
    from .targets import get_target, register, robot_json_schema, target_names
    from .targets.base import ControllerError, Grid, Target, TargetJob
    from .tuning import (
        EnvelopeSettings,
        TuneResult,
        TuneSettings,
        envelope,
        envelope_files,
        tune,
        tune_files,
    )
    from .verified_export import (
        VerifiedExport,
        read_export_frames,
        read_export_segments,
        read_verified,
        verify_export,
    )

__all__ = [name for names in _MODULES.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, _MODULES)
