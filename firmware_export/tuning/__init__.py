"""tuning: a gait's fastest variant within its servos' limits, and a robot's speed envelope.

Public API::

    result = tune("examples/gaits/tripod.yaml", TuneSettings(budget=200))
    result.best.speed, result.best_values(), result.best.constraint
    files = tune_files(result, Path("out/tuned"))      # tuned.yaml, tune.json, tune.png
    env = envelope("examples/robots/paper-hexapod.yaml", EnvelopeSettings("tripod"))
    files = envelope_files(env)                         # envelope.json, envelope.png
"""

from typing import TYPE_CHECKING

from gaits.infra.lazy_exports import lazy_exports

_MODULES = {
    ".tuner": ("tune", "TuneSettings", "TuneResult", "InfeasibleStartError", "DEFAULT_BUDGET"),
    ".candidate": ("Evaluation",),
    ".search": ("BudgetError",),
    ".tune_output": ("tune_files",),
    ".envelope_search": ("envelope", "EnvelopeSettings"),
    ".envelope_output": ("envelope_files",),
}
if TYPE_CHECKING:  # what mypy and editors see; _MODULES serves the same names lazily
    from .candidate import Evaluation
    from .envelope_output import envelope_files
    from .envelope_search import EnvelopeSettings, envelope
    from .search import BudgetError
    from .tune_output import tune_files
    from .tuner import DEFAULT_BUDGET, InfeasibleStartError, TuneResult, TuneSettings, tune

__all__ = [name for names in _MODULES.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, _MODULES)
