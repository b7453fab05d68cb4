"""gaits: YAML gait spec -> validated spec -> foot trajectories, contacts, stability.

The first stage of hexaplan; it imports no other stage. Public API::

    spec = load_gait_spec("examples/gaits/tripod.yaml")   # GaitSpec, mm and radians
    feet = foot_trajectory(geometry, spec.samples_per_cycle)   # FootTrajectory
    lib = load_library("examples/library/moves.yaml")     # LibrarySpec: moves, sequences

Errors: every error hexaplan raises on purpose is a :class:`HexaplanError`; malformed
input is a :class:`SpecError` naming file, line, column, key, value and what was expected.
"""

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
__all__ = [name for names in _MODULES.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, _MODULES)
