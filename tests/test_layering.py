"""The import graph is a contract: layers in the data flow's order, no cycles, small modules.

Every import counts: module level, inside functions, in ``else:`` branches, literal
``importlib.import_module`` calls, a package's lazy exports (``_MODULES``) and the target
registry's discovered modules. Only the body of an ``if TYPE_CHECKING:`` is exempt.

Layers, lowest first: ``gaits.infra`` (shared infrastructure), ``gaits``, ``planner``,
``firmware_export``, then the command line (``firmware_export.cli`` and the benchmarks it
runs). A module imports its own layer or lower ones only, and only the command line
spells command-line flags.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("gaits", "planner", "firmware_export")
#: Dotted prefixes of each layer, lowest first (the longest matching prefix decides).
LAYERS = (("gaits.infra",), ("gaits",), ("planner",), ("firmware_export",),
          ("firmware_export.cli", "firmware_export.bench"))
MAX_LINES = 350
MAX_MODULES = 15
#: Folders whose modules are one concept each of the same kind, which may grow past the
#: guide: the command line's commands, one module a command.
ONE_CONCEPT_FOLDERS = {"firmware_export/cli/commands"}
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]+")


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for every module of the three packages."""
    out = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _typing_only(tree: ast.AST) -> set[int]:
    """Nodes inside the body (not the else) of ``if TYPE_CHECKING:``."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) in (
                "TYPE_CHECKING", "typing.TYPE_CHECKING"):
            for stmt in node.body:
                skip.update(id(n) for n in ast.walk(stmt))
    return skip


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The project module ``name`` is, or the nearest package that holds it."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> list[tuple[int, str]]:
    """(line, imported project module) of every import of ``module`` that counts."""
    tree = ast.parse(path.read_text())
    skip = _typing_only(tree)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            names += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1]
                                + ([base] if base else []))
            names += [(node.lineno, f"{base}.{a.name}" if f"{base}.{a.name}" in modules
                       else base) for a in node.names]
        elif (isinstance(node, ast.Call) and ast.unparse(node.func).endswith("import_module")
              and node.args):
            arg = node.args[0]
            if isinstance(arg, ast.Constant):
                names.append((node.lineno, str(arg.value)))
            elif (isinstance(arg, ast.JoinedStr) and arg.values
                  and isinstance(arg.values[0], ast.Constant)):  # f"pkg.{name}": all of pkg
                prefix = str(arg.values[0].value)
                names += [(node.lineno, m) for m in modules if m.startswith(prefix)]
        elif (isinstance(node, ast.Assign) and path.name == "__init__.py"
              and any(isinstance(t, ast.Name) and t.id == "_MODULES" for t in node.targets)
              and isinstance(node.value, ast.Dict)):
            for key in node.value.keys:
                if isinstance(key, ast.Constant):
                    rel = str(key.value)
                    names.append((node.lineno, module + rel if rel.startswith(".") else rel))
    if module == "firmware_export.targets":  # the registry imports every target module
        names += [(0, m) for m in modules if m.startswith(module + ".")]
    out = []
    for line, name in names:
        target = _resolve(name, modules)
        if target is not None and target != module:
            out.append((line, target))
    return out


def import_graph(root: Path = ROOT) -> dict[str, dict[str, int]]:
    """module -> {imported module: first line}."""
    modules = module_files(root)
    graph: dict[str, dict[str, int]] = {}
    for module, path in modules.items():
        edges: dict[str, int] = {}
        for line, target in imports_of(module, path, modules):
            edges.setdefault(target, line)
        graph[module] = edges
    return graph


def layer(module: str) -> int:
    """The layer of ``module`` (the longest prefix that matches)."""
    best, level = -1, -1
    for i, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, level = len(prefix), i
    return level


def upward_imports(graph: dict[str, dict[str, int]], files: dict[str, Path],
                   root: Path = ROOT) -> list[str]:
    return [f"{files[m].relative_to(root)}:{line} imports {t} (a higher layer)"
            for m, edges in graph.items() for t, line in edges.items() if layer(t) > layer(m)]


def cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def flag_strings(path: Path, root: Path = ROOT) -> list[str]:
    """Command-line flags spelled in a module's strings (docstrings excepted)."""
    tree = ast.parse(path.read_text())
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
            and n.body and isinstance(n.body[0], ast.Expr)
            and isinstance(n.body[0].value, ast.Constant)}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            found += [f"{path.relative_to(root)}:{node.lineno}: {m}"
                      for m in FLAG.findall(node.value)]
    return found


def long_modules(files: dict[str, Path], root: Path = ROOT) -> list[str]:
    return [f"{p.relative_to(root)}: {n} lines" for p in files.values()
            if (n := len(p.read_text().splitlines())) > MAX_LINES]


def crowded_folders(root: Path = ROOT) -> list[str]:
    out = []
    for package in PACKAGES:
        for folder in [root / package, *(p.parent for p in (root / package).rglob("__init__.py"))]:
            n = len([p for p in folder.glob("*.py") if p.name != "__init__.py"])
            if n > MAX_MODULES and str(folder.relative_to(root)) not in ONE_CONCEPT_FOLDERS:
                out.append(f"{folder.relative_to(root)}/: {n} modules")
    return sorted(set(out))


FILES = module_files()
GRAPH = import_graph()


def test_the_graph_sees_every_kind_of_import():
    """Function-level, else-branch, importlib and lazy-export imports are all edges."""
    assert "planner.ik.geometric_ik" in GRAPH["planner.ik.joint_path"]  # in a function
    assert "planner.model.robot" in GRAPH["planner"]                     # lazy export
    assert "firmware_export.targets.pca9685" in GRAPH["firmware_export.targets"]  # registry
    assert "firmware_export.cli.commands.plan" in GRAPH["firmware_export.cli.main"]  # dispatch
    assert "firmware_export.targets.base" not in GRAPH["firmware_export.manifest"]


def test_no_module_imports_a_higher_layer():
    bad = upward_imports(GRAPH, FILES)
    assert not bad, "\n".join(bad)


def test_no_import_cycle():
    found = cycles(GRAPH)
    assert not found, "\n".join(" <-> ".join(c) for c in found)


def test_flags_are_spelled_only_in_the_command_line():
    bad = [hit for m, p in FILES.items() if layer(m) < len(LAYERS) - 1 for hit in flag_strings(p)]
    assert not bad, "\n".join(bad)


def test_modules_stay_small_enough_to_read():
    """One concept per module: none of the library's modules grows past 350 lines."""
    bad = long_modules(FILES)
    assert not bad, "\n".join(bad)


def test_no_folder_holds_more_than_fifteen_modules():
    bad = crowded_folders()
    assert not bad, "\n".join(bad)


# The contract itself: each check fails on a tree that breaks it.

def _tree(tmp_path: Path, sources: dict[str, str]) -> Path:
    for name, text in sources.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    for package in PACKAGES:
        (tmp_path / package).mkdir(exist_ok=True)
        (tmp_path / package / "__init__.py").touch()
    return tmp_path


@pytest.mark.parametrize("how", [
    "def f():\n    import planner.b\n",
    "import sys\nif sys.version_info < (3,):\n    pass\nelse:\n    import planner.b\n",
    "from typing import TYPE_CHECKING\nif not TYPE_CHECKING:\n    import planner.b\n",
    "import importlib\nimportlib.import_module('planner.b')\n",
])
def test_a_cycle_is_found_however_it_is_imported(tmp_path, how):
    root = _tree(tmp_path, {"planner/a.py": how, "planner/b.py": "from planner import a\n"})
    assert cycles(import_graph(root)) == [["planner.a", "planner.b"]]


def test_a_typing_only_import_makes_no_cycle(tmp_path):
    root = _tree(tmp_path, {"planner/a.py": "from typing import TYPE_CHECKING\n"
                                            "if TYPE_CHECKING:\n    import planner.b\n",
                            "planner/b.py": "import planner.a\n"})
    assert cycles(import_graph(root)) == []


def test_an_upward_import_is_found(tmp_path):
    root = _tree(tmp_path, {"gaits/a.py": "def f():\n    from firmware_export import b\n",
                            "firmware_export/b.py": "", "gaits/infra/__init__.py": "",
                            "gaits/infra/c.py": "import gaits.a\n"})
    bad = upward_imports(import_graph(root), module_files(root), root)
    assert len(bad) == 2
    assert any("gaits/a.py:2 imports firmware_export.b" in b for b in bad)
    assert any("gaits/infra/c.py:1 imports gaits.a" in b for b in bad)


def test_a_flag_outside_the_command_line_is_found(tmp_path):
    path = tmp_path / "m.py"
    path.write_text('"""Docstrings may say --help."""\nMSG = "use --target pic18"\n')
    assert flag_strings(path, tmp_path) == ["m.py:2: --target"]


def test_a_351_line_module_and_a_crowded_folder_are_found(tmp_path):
    root = _tree(tmp_path, {"planner/long.py": "x = 1\n" * 351, "planner/ok.py": "x = 1\n" * 350,
                            **{f"gaits/m{i}.py": "" for i in range(16)}})
    assert long_modules(module_files(root), root) == ["planner/long.py: 351 lines"]
    assert crowded_folders(root) == ["gaits/: 16 modules"]
