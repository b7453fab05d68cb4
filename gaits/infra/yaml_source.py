"""Read YAML documents with the line and column of every key.

A document is read once, at the edge, into plain data plus a map from key path to source
position (:class:`YamlDocument`); :mod:`gaits.infra.validation` turns it into a pydantic
model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from gaits.infra.errors import InputError, SourceLocation, SpecError
from gaits.infra.input_files import MAX_INPUT_BYTES, read_bytes_bounded

KeyPath = tuple[str | int, ...]
#: libyaml's safe loader where PyYAML was built with it (same results, faster).
_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass(frozen=True)
class YamlDocument:
    """Plain data read from YAML plus the source position of each key path."""

    data: Any
    path: Path | None
    marks: dict[KeyPath, tuple[int, int]] = field(default_factory=dict)

    def locate(self, key: KeyPath) -> SourceLocation:
        """Position of ``key`` or of its nearest ancestor that has one."""
        probe = tuple(key)
        while probe:
            if probe in self.marks:
                line, col = self.marks[probe]
                return SourceLocation(self.path, line, col)
            probe = probe[:-1]
        if () in self.marks:
            line, col = self.marks[()]
            return SourceLocation(self.path, line, col)
        return SourceLocation(self.path)

    def sub(self, key: KeyPath) -> YamlDocument:
        """The sub-document at ``key`` (data and marks re-rooted there)."""
        data = self.data
        for part in key:
            data = data[part]
        n = len(key)
        marks = {k[n:]: v for k, v in self.marks.items() if k[:n] == tuple(key)}
        return YamlDocument(data, self.path, marks)


#: Most values a document may expand to, aliases counted at every use.
MAX_NODES = 50_000
#: Deepest nesting of mappings and lists.
MAX_DEPTH = 32


def _position_of(text: str, err: Exception) -> tuple[int, int] | None:
    """Line and column (from 1) of a reader error's character position, if it has one."""
    position = getattr(err, "position", None)
    if not isinstance(position, int) or not 0 <= position <= len(text):
        return None
    before = text[:position]
    return before.count("\n") + 1, position - (before.rfind("\n") + 1) + 1


def referenced_file(doc: YamlDocument, key: KeyPath, value: str, expected: str,
                    problem: str | None = None) -> Path:
    """The file a document's ``key`` names (``value``), resolved against its folder.

    Raises:
        SpecError: at the key, when no such file is there (``expected``: what it should be;
            the path looked for is added).
    """
    base = doc.path.parent if doc.path is not None else Path.cwd()
    try:
        path = Path(value) if Path(value).is_absolute() else (base / value).resolve()
        found = path.is_file()
    except (OSError, RuntimeError) as err:   # a link loop, a name too long
        raise SpecError(doc.locate(key), ".".join(map(str, key)), value,
                        f"{expected} (a file, not a link loop)",
                        problem=f"cannot follow it ({err})") from None
    if not found:
        raise SpecError(doc.locate(key), ".".join(map(str, key)), value,
                        f"{expected} (looked for {path})", problem=problem)
    return path


#: Longest number read from YAML or JSON [characters] (a longer one is refused, not parsed).
MAX_NUMBER_CHARS = 40
_NUMBER_TAGS = frozenset({"tag:yaml.org,2002:int", "tag:yaml.org,2002:float"})


def _walk(root: yaml.Node, marks: dict[KeyPath, tuple[int, int]], path: Path | None) -> None:
    """Record every key's position; refuse duplicate keys, alias cycles and alias bombs.

    Iterative, so that no nesting depth can exhaust Python's stack, and bounded: an alias
    is walked at every use, so the count is of values as the validator would see them.
    """
    stack: list[tuple[yaml.Node, KeyPath, tuple[int, ...]]] = [(root, (), ())]
    visited = 0
    while stack:
        node, key, ancestors = stack.pop()
        loc = SourceLocation(path, node.start_mark.line + 1, node.start_mark.column + 1)
        visited += 1
        if visited > MAX_NODES:
            raise SpecError(loc, ".".join(map(str, key)), None,
                            f"a document of at most {MAX_NODES} values",
                            problem="the document expands to too many values (aliases?)")
        if len(key) > MAX_DEPTH:
            raise SpecError(loc, ".".join(map(str, key[:4])) + "...", None,
                            f"nesting at most {MAX_DEPTH} levels deep",
                            problem="the document is nested too deeply")
        marks.setdefault(key, (node.start_mark.line + 1, node.start_mark.column + 1))
        if isinstance(node, yaml.ScalarNode) and node.tag in _NUMBER_TAGS and \
                len(str(node.value)) > MAX_NUMBER_CHARS:
            raise SpecError(loc, ".".join(map(str, key)), f"{str(node.value)[:12]}...",
                            f"a number of at most {MAX_NUMBER_CHARS} characters",
                            problem=f"a number of {len(str(node.value))} characters")
        if not isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
            continue
        if id(node) in ancestors:
            raise SpecError(loc, ".".join(map(str, key)), None, "a value that does not "
                            "contain itself", problem="recursive alias")
        inner = ancestors + (id(node),)
        children: list[tuple[yaml.Node, KeyPath, tuple[int, ...]]] = []
        if isinstance(node, yaml.MappingNode):
            seen: set[str] = set()
            for k_node, v_node in node.value:
                if k_node.tag == "tag:yaml.org,2002:merge":
                    children.append((v_node, key, inner))
                    continue
                if not isinstance(k_node, yaml.ScalarNode):
                    kloc = SourceLocation(path, k_node.start_mark.line + 1,
                                          k_node.start_mark.column + 1)
                    raise SpecError(kloc, ".".join(map(str, key)), None, "a plain key",
                                    problem="a key that is a mapping or a list")
                name = str(k_node.value)
                if name in seen:
                    kloc = SourceLocation(path, k_node.start_mark.line + 1,
                                          k_node.start_mark.column + 1)
                    raise SpecError(kloc, ".".join(map(str, key + (name,))), name,
                                    "each key once per mapping", problem="duplicate key")
                seen.add(name)
                marks[key + (name,)] = (k_node.start_mark.line + 1,
                                        k_node.start_mark.column + 1)
                children.append((v_node, key + (name,), inner))
        else:
            children = [(item, key + (i,), inner) for i, item in enumerate(node.value)]
        stack.extend(reversed(children))


def parse_yaml(text: str, path: Path | None = None) -> YamlDocument:
    """Parse YAML text; a syntax error becomes a :class:`SpecError` with its position.

    The text is composed once; the node graph is checked (size, depth, alias cycles,
    duplicate keys) before any value is constructed from it.
    """
    if len(text) > MAX_INPUT_BYTES:
        raise SpecError(SourceLocation(path), "", f"{len(text)} characters",
                        f"at most {MAX_INPUT_BYTES} characters", problem="input too large")
    try:
        loader = _LOADER(text)
        try:
            node = loader.get_single_node()
            if node is None:
                raise SpecError(SourceLocation(path), "", None, "a YAML mapping",
                                problem="the document is empty")
            marks: dict[KeyPath, tuple[int, int]] = {}
            _walk(node, marks, path)
            data = loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark
        loc = SourceLocation(path, mark.line + 1 if mark else None,
                             mark.column + 1 if mark else None)
        raise SpecError(loc, "", None, "valid YAML",
                        problem=f"YAML syntax error: {err.problem}") from err
    except yaml.YAMLError as err:
        at = _position_of(text, err)
        raise SpecError(SourceLocation(path, *at) if at else SourceLocation(path), "", None,
                        "valid YAML", problem="YAML error: " + " ".join(
                            line.strip() for line in str(err).splitlines()
                            if "<unicode string>" not in line)) from err
    except RecursionError as err:  # pragma: no cover - _walk bounds the depth first
        raise SpecError(SourceLocation(path), "", None, "a shallower document",
                        problem="the document is nested too deeply") from err
    if not isinstance(data, dict):
        raise SpecError(SourceLocation(path, 1, 1), "", data, "a YAML mapping at the top")
    return YamlDocument(data, path, marks)


def read_text_bounded(path: Path, what: str = "a readable UTF-8 file",
                      limit: int = MAX_INPUT_BYTES,
                      error: type[InputError] = SpecError) -> str:
    """The UTF-8 text of the regular file ``path``, at most ``limit`` bytes.

    A missing, unreadable, non-UTF-8 or larger file, or a FIFO or device in its place, is
    a one-line error (:func:`gaits.infra.input_files.read_bytes_bounded`; nothing blocks).
    """
    raw = read_bytes_bounded(Path(path), what, limit, error)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[:err.start].count(b"\n") + 1
        raise error(SourceLocation(Path(path), line), "", None, what,
                    problem=f"not UTF-8 text (byte {err.start})") from err


def read_yaml(path: Path) -> YamlDocument:
    """Read and parse a YAML file; a missing, unreadable or huge file is a SpecError."""
    return parse_yaml(read_text_bounded(Path(path)), Path(path))
