"""Data flows one way: gaits -> planner -> firmware_export; a lower stage never imports a
higher one (typing-only imports excepted). The CLI lives in the last stage, so no module
is exempt."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HIGHER = {"gaits": ("planner", "firmware_export"), "planner": ("firmware_export",)}


def runtime_imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text())
    typing_only: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            typing_only.update(id(n) for n in ast.walk(node))
    found = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.append((node.lineno, node.module))
    return found


@pytest.mark.parametrize("package", sorted(HIGHER))
def test_no_stage_imports_a_later_one(package):
    bad = []
    for path in sorted((ROOT / package).glob("*.py")):
        for line, module in runtime_imports(path):
            if module.split(".")[0] in HIGHER[package]:
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    assert not bad, "\n".join(bad)


def test_modules_stay_small_enough_to_read():
    """One concept per module: none of the library's modules grows past ~350 lines."""
    long = [f"{p.relative_to(ROOT)}: {n} lines"
            for package in ("gaits", "planner", "firmware_export")
            for p in sorted((ROOT / package).glob("*.py"))
            if (n := len(p.read_text().splitlines())) > 370]
    assert not long, "\n".join(long)
