"""The files a tune writes: ``tuned.yaml``, ``tune.json`` and ``tune.png``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from firmware_export.tuning.tune_plots import tune_png
from firmware_export.tuning.tuner import TuneResult, result_summary
from gaits.infra.output_folder import json_file

__all__ = ["tune_files", "tuned_data", "relative_robot"]

#: Longest spec name (a gait name has at most 64 characters).
_NAME_MAX = 64


def relative_robot(robot: Any, source: Path | None, out_dir: Path) -> Any:
    """The spec's ``robot`` value for a spec written to ``out_dir`` (a path from there)."""
    if not isinstance(robot, str):
        return robot                         # an inline robot section is kept as it is
    base = source.parent if source is not None else Path.cwd()
    target = Path(robot) if Path(robot).is_absolute() else (base / robot)
    return Path(os.path.relpath(target.resolve(), out_dir.resolve())).as_posix()


def tuned_data(result: TuneResult, out_dir: Path) -> dict[str, Any]:
    """The tuned spec's YAML data, its robot path working from ``out_dir``."""
    data = result.space.variant(result.best.values)
    data["name"] = (result.spec.name[:_NAME_MAX - 6] + "-tuned")
    data["robot"] = relative_robot(data["robot"], result.spec.source, out_dir)
    ordered = {"name": data.pop("name"), "robot": data.pop("robot")}
    ordered.update(data)
    return ordered


def _header(result: TuneResult) -> str:
    values = ", ".join(f"{k} {v:g}" for k, v in result.best_values().items())
    lines = [f"Tuned by hexaplan tune from {result.spec.name}: {result.best.speed:.1f} "
             f"{result.unit} (the spec's own: {result.start.speed:.1f} {result.unit}, "
             f"x{result.speedup:.2f}),",
             f"with {values};",
             f"bound by {result.binding}; every candidate rounded for "
             f"{result.target}, stability margin at least {result.min_margin_mm:g} mm.",
             "See tune.json for every candidate and tune.png for the search."]
    return "".join(f"# {line}\n" for line in lines)


def tune_files(result: TuneResult, out_dir: Path) -> dict[str, bytes]:
    """``tuned.yaml`` (planned from ``out_dir``), ``tune.json`` and ``tune.png``."""
    text = yaml.safe_dump(tuned_data(result, out_dir), sort_keys=False,
                          default_flow_style=None, allow_unicode=True, width=100)
    return {"tuned.yaml": (_header(result) + text).encode(),
            "tune.json": json_file(result_summary(result)),
            "tune.png": tune_png(result)}
