"""tuning: a gait's fastest variant within its servos' limits, and a robot's speed envelope.

Public API::

    result = tune("examples/gaits/tripod.yaml", TuneSettings(budget=200))
    result.best.speed, result.best_values(), result.best.constraint
    files = tune_files(result, Path("out/tuned"))      # tuned.yaml, tune.json, tune.png
    env = envelope("examples/robots/paper-hexapod.yaml", EnvelopeSettings("tripod"))
    files = envelope_files(env)                         # envelope.json, envelope.png
"""

from gaits.infra.lazy_exports import lazy_exports

_MODULES = {
    ".tuner": ("tune", "TuneSettings", "TuneResult", "InfeasibleStartError", "DEFAULT_BUDGET"),
    ".candidate": ("Evaluation",),
    ".search": ("BudgetError",),
    ".tune_files": ("tune_files",),
    ".envelope_search": ("envelope", "EnvelopeSettings"),
    ".envelope_files": ("envelope_files",),
}
__all__ = [name for names in _MODULES.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, _MODULES)
