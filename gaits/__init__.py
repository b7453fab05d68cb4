"""gaits: YAML gait spec -> validated spec -> foot trajectories, contacts, stability.

The first stage of hexaplan; it imports no other stage. Public API::

    spec = load_gait_spec("examples/gaits/tripod.yaml")   # GaitSpec, mm and radians
    feet = foot_trajectory(geometry, spec.samples_per_cycle)   # FootTrajectory

Errors: every error hexaplan raises on purpose is a :class:`HexaplanError`; malformed
input is a :class:`SpecError` naming file, line, column, key, value and what was expected.
"""

from gaits.lazy import lazy_exports

__all__ = ["HexaplanError", "InputError", "SpecError", "SourceLocation", "StabilityError",
           "GaitSpec", "load_gait_spec", "build_gait_spec", "gait_json_schema",
           "Pattern", "built_in", "GaitGeometry", "FootPath", "FootTrajectory",
           "foot_trajectory", "support_margin", "YamlDocument", "parse_yaml", "read_yaml",
           "LEG_NAMES"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "HexaplanError": "errors", "InputError": "errors", "SpecError": "errors",
    "SourceLocation": "errors", "StabilityError": "trajectory",
    "GaitSpec": "spec", "load_gait_spec": "spec", "build_gait_spec": "spec",
    "gait_json_schema": "spec", "Pattern": "patterns", "built_in": "patterns",
    "GaitGeometry": "trajectory", "FootPath": "trajectory", "FootTrajectory": "trajectory",
    "foot_trajectory": "trajectory", "support_margin": "stability",
    "YamlDocument": "yaml_source", "parse_yaml": "yaml_source", "read_yaml": "yaml_source",
    "LEG_NAMES": "fields",
})
