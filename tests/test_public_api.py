"""Each package lists its public API; every name resolves, and mypy sees it typed.

Each package lists its names twice: ``_MODULES`` (served on first use, so ``import planner``
stays cheap) and an ``if TYPE_CHECKING:`` block of plain imports (what mypy and editors
read). The two must stay equal, and mypy must infer real types in a user's script.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

PACKAGES = ("planner", "gaits", "firmware_export", "firmware_export.tuning")


def _declared(package: str) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(_MODULES, the TYPE_CHECKING imports) of ``package``: module -> names."""
    path = ROOT.joinpath(*package.split("."), "__init__.py")
    tree = ast.parse(path.read_text())
    lazy: dict[str, set[str]] = {}
    typed: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "_MODULES":
            lazy = {m: set(names) for m, names in ast.literal_eval(node.value).items()}
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING":
            for stmt in node.body:
                assert isinstance(stmt, ast.ImportFrom), ast.unparse(stmt)
                module = "." * stmt.level + (stmt.module or "")
                typed.setdefault(module, set()).update(a.name for a in stmt.names)
    return lazy, typed


@pytest.mark.parametrize("package", PACKAGES)
def test_typing_imports_mirror_the_lazy_exports(package):
    lazy, typed = _declared(package)
    assert lazy, f"{package} has no _MODULES"
    assert typed == lazy


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves(package):
    module = importlib.import_module(package)
    assert module.__all__ and len(set(module.__all__)) == len(module.__all__)
    for name in module.__all__:
        assert getattr(module, name) is not None, name
    assert sorted(dir(module)) == sorted(module.__all__)
    with pytest.raises(AttributeError):
        module.no_such_name  # noqa: B018
    # A public name must not be a submodule's name: importing the submodule would
    # replace it on the package.
    submodules = {p.stem for p in Path(module.__file__).parent.glob("*.py")}
    assert not set(module.__all__) & submodules


def test_importing_the_packages_loads_no_backend():
    code = ("import sys, gaits, planner, firmware_export; "
            "print(sorted(m for m in ('toppra', 'casadi', 'mujoco', 'matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_a_drifted_list_is_caught(tmp_path, monkeypatch):
    """The mirror test fails on a package whose two lists differ."""
    pkg = tmp_path / "drifted"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "from typing import TYPE_CHECKING\n_MODULES = {'.a': ('f', 'g')}\n"
        "if TYPE_CHECKING:\n    from .a import f\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    lazy, typed = _declared("drifted")
    assert lazy != typed


@pytest.mark.slow
def test_mypy_infers_real_types_in_a_users_script(tmp_path):
    script = tmp_path / "user.py"
    script.write_text(
        "from planner import load_walk, plan_walk\n"
        "from firmware_export import export_walk\n"
        "plan = plan_walk(load_walk('examples/gaits/tripod.yaml'))\n"
        "reveal_type(plan)\n"
        "reveal_type(export_walk(plan))\n"
        "reveal_type(plan.frames.angles_rad)\n"
        "plan.no_such_field\n")
    run = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental", "--follow-imports",
                          "silent", "--config-file", "/dev/null", str(script)],
                         capture_output=True, text=True, cwd=ROOT)
    out = run.stdout
    assert 'Revealed type is "planner.plan.Plan"' in out, out
    assert 'Revealed type is "firmware_export.export.Export"' in out, out
    assert "ndarray" in out.splitlines()[2], out
    assert '"Plan" has no attribute "no_such_field"' in out, out
