"""gaits: YAML gait spec -> validated spec -> foot trajectories, contacts, stability.

The first stage of hexaplan; it imports no other stage. Public API::

    spec = load_gait_spec("examples/gaits/tripod.yaml")   # GaitSpec, mm and radians
    feet = foot_trajectory(geometry, spec.samples_per_cycle)   # FootTrajectory
    lib = load_library("examples/library/moves.yaml")     # LibrarySpec: moves, sequences

Errors: every error hexaplan raises on purpose is a :class:`HexaplanError`; malformed
input is a :class:`SpecError` naming file, line, column, key, value and what was expected.
"""

from typing import TYPE_CHECKING

from gaits.infra.lazy_exports import lazy_exports

_MODULES = {
    ".infra.errors": ("HexaplanError", "InputError", "SpecError", "SourceLocation",),
    ".trajectory": ("StabilityError", "GaitGeometry", "FootPath", "FootTrajectory",
        "foot_trajectory",),
    ".spec": ("GaitSpec", "load_gait_spec", "build_gait_spec", "gait_json_schema",),
    ".patterns": ("Pattern", "built_in",),
    ".stability": ("support_margin",),
    ".infra.yaml_source": ("YamlDocument", "parse_yaml", "read_yaml",),
    ".infra.fields": ("LEG_NAMES",),
    ".library.library_file": ("LibrarySpec", "PoseSpec", "SequenceEntry", "load_library",
        "build_library",
        "library_json_schema",),
    ".library.transition": ("TransitionPath", "TransitionError",),
    ".library.blend_search": ("transition_path",),
    ".library.pose_blend": ("Pose", "PoseBlendPath",),
}
if TYPE_CHECKING:  # what mypy and editors see; _MODULES serves the same names lazily
    from .infra.errors import HexaplanError, InputError, SourceLocation, SpecError
    from .infra.fields import LEG_NAMES
    from .infra.yaml_source import YamlDocument, parse_yaml, read_yaml
    from .library.blend_search import transition_path
    from .library.library_file import (
        LibrarySpec,
        PoseSpec,
        SequenceEntry,
        build_library,
        library_json_schema,
        load_library,
    )
    from .library.pose_blend import Pose, PoseBlendPath
    from .library.transition import TransitionError, TransitionPath
    from .patterns import Pattern, built_in
    from .spec import GaitSpec, build_gait_spec, gait_json_schema, load_gait_spec
    from .stability import support_margin
    from .trajectory import FootPath, FootTrajectory, GaitGeometry, StabilityError, foot_trajectory

__all__ = [name for names in _MODULES.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, _MODULES)
