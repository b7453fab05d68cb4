"""Read YAML documents with the line and column of every key, and validate them.

A document is read once, at the edge, into plain data plus a map from key path to source
position; :func:`validate` turns it into a pydantic model and any validation failure into
a one-line :class:`~gaits.errors.SpecError` naming file, line, column, key path, value and
what was expected (with the nearest valid key suggested for a misspelt one).
"""

from __future__ import annotations

import difflib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar, Union, get_args, get_origin

import pydantic
import yaml

from gaits.errors import SourceLocation, SpecError

KeyPath = tuple[str | int, ...]
#: libyaml's safe loader where PyYAML was built with it (same results, faster).
_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
M = TypeVar("M", bound=pydantic.BaseModel)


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


def _walk(node: yaml.Node, key: KeyPath, marks: dict[KeyPath, tuple[int, int]],
          path: Path | None) -> None:
    marks.setdefault(key, (node.start_mark.line + 1, node.start_mark.column + 1))
    if isinstance(node, yaml.MappingNode):
        seen: set[str] = set()
        for k_node, v_node in node.value:
            if k_node.tag == "tag:yaml.org,2002:merge":
                continue
            name = str(k_node.value)
            if name in seen:
                loc = SourceLocation(path, k_node.start_mark.line + 1,
                                     k_node.start_mark.column + 1)
                raise SpecError(loc, ".".join(map(str, key + (name,))), name,
                                "each key once per mapping", problem="duplicate key")
            seen.add(name)
            marks[key + (name,)] = (k_node.start_mark.line + 1, k_node.start_mark.column + 1)
            _walk(v_node, key + (name,), marks, path)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _walk(item, key + (i,), marks, path)


def parse_yaml(text: str, path: Path | None = None) -> YamlDocument:
    """Parse YAML text; a syntax error becomes a :class:`SpecError` with its position."""
    try:
        node = yaml.compose(text, Loader=_LOADER)
        marks: dict[KeyPath, tuple[int, int]] = {}
        if node is None:
            raise SpecError(SourceLocation(path), "", None, "a YAML mapping",
                            problem="the document is empty")
        _walk(node, (), marks, path)
        data = yaml.load(text, Loader=_LOADER)  # noqa: S506 - a safe loader
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark
        loc = SourceLocation(path, mark.line + 1 if mark else None,
                             mark.column + 1 if mark else None)
        raise SpecError(loc, "", None, "valid YAML",
                        problem=f"YAML syntax error: {err.problem}") from err
    except yaml.YAMLError as err:
        raise SpecError(SourceLocation(path), "", None, "valid YAML",
                        problem=f"YAML error: {err}") from err
    if not isinstance(data, dict):
        raise SpecError(SourceLocation(path, 1, 1), "", data, "a YAML mapping at the top")
    return YamlDocument(data, path, marks)


def read_yaml(path: Path) -> YamlDocument:
    """Read and parse a YAML file; a missing or unreadable file is a :class:`SpecError`."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError as err:
        raise SpecError(SourceLocation(Path(path)), "", str(path), "an existing file",
                        problem="file not found") from err
    except (OSError, UnicodeDecodeError) as err:
        raise SpecError(SourceLocation(Path(path)), "", str(path), "a readable UTF-8 file",
                        problem=f"cannot read file ({err.__class__.__name__})") from err
    return parse_yaml(text, Path(path))


def _unwrap(annotation: Any) -> list[Any]:
    origin = get_origin(annotation)
    if origin in (Union, types.UnionType):
        out: list[Any] = []
        for arg in get_args(annotation):
            out.extend(_unwrap(arg))
        return out
    if origin is typing.Annotated:
        return _unwrap(get_args(annotation)[0])
    return [annotation]


def _model_at(model: type[pydantic.BaseModel], loc: KeyPath) -> type[pydantic.BaseModel] | None:
    """The model class that validates the mapping at ``loc`` (None if not a model)."""
    current: list[Any] = [model]
    for part in loc:
        nxt: list[Any] = []
        for ann in current:
            for cand in _unwrap(ann):
                if isinstance(cand, type) and issubclass(cand, pydantic.BaseModel):
                    for name, info in cand.model_fields.items():
                        if part in (name, info.alias):
                            nxt.append(info.annotation)
                elif get_origin(cand) in (dict, list, tuple):
                    args = get_args(cand)
                    if args:
                        nxt.append(args[-1] if get_origin(cand) is dict else args[0])
        current = nxt
    for ann in current:
        for cand in _unwrap(ann):
            if isinstance(cand, type) and issubclass(cand, pydantic.BaseModel):
                return cand
    return None


def _expected(err: Any) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    table = {
        "greater_than": lambda: f"a number > {ctx.get('gt')}",
        "greater_than_equal": lambda: f"a number >= {ctx.get('ge')}",
        "less_than": lambda: f"a number < {ctx.get('lt')}",
        "less_than_equal": lambda: f"a number <= {ctx.get('le')}",
        "float_parsing": lambda: "a number",
        "float_type": lambda: "a number",
        "int_parsing": lambda: "an integer",
        "int_type": lambda: "an integer",
        "int_from_float": lambda: "an integer",
        "bool_parsing": lambda: "true or false",
        "bool_type": lambda: "true or false",
        "string_type": lambda: "a string",
        "dict_type": lambda: "a mapping",
        "model_type": lambda: "a mapping",
        "list_type": lambda: "a list",
        "missing": lambda: "this key to be present",
        "literal_error": lambda: f"one of {ctx.get('expected')}",
        "too_short": lambda: f"at least {ctx.get('min_length')} items",
        "too_long": lambda: f"at most {ctx.get('max_length')} items",
        "finite_number": lambda: "a finite number",
    }
    if kind in table:
        return table[kind]()
    if kind == "value_error":
        msg = str(err.get("msg", ""))
        return msg.removeprefix("Value error, ")
    return str(err.get("msg", "a valid value"))


def validate(doc: YamlDocument, model: type[M], context: dict[str, Any] | None = None) -> M:
    """Validate ``doc.data`` as ``model``; the first failure becomes a :class:`SpecError`."""
    try:
        return model.model_validate(doc.data, context=context)
    except pydantic.ValidationError as exc:
        errs = exc.errors()
        errs.sort(key=lambda e: ("[key]" not in e["loc"], e["type"] != "extra_forbidden",
                                 len(e["loc"])))
        err = errs[0]
        loc: KeyPath = tuple(p for p in err["loc"] if not (isinstance(p, str) and "[" in p))
        key = ".".join(str(p) for p in loc)
        where = doc.locate(loc)
        if err["type"] == "extra_forbidden":
            parent = _model_at(model, loc[:-1])
            valid = sorted(
                (info.alias or name) for name, info in parent.model_fields.items()
            ) if parent else []
            near = difflib.get_close_matches(str(loc[-1]), valid, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise SpecError(where, key, loc[-1], f"one of {', '.join(valid)}{hint}",
                            problem=f"unknown key '{loc[-1]}'") from None
        if err["type"] == "missing":
            raise SpecError(where, key, None, "this key to be present",
                            problem="missing required key") from None
        raise SpecError(where, key, err.get("input"), _expected(err)) from None
