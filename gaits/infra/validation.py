"""A document validated by a pydantic model; its first failure as one line.

:func:`validate` turns a :class:`~gaits.infra.yaml_source.YamlDocument` into a model and
any validation failure into a one-line :class:`~gaits.infra.errors.SpecError` naming file,
line, column, key path, value and what was expected (with the nearest valid key suggested
for a misspelt one, and how to write a number YAML 1.1 reads as text).
"""

from __future__ import annotations

import difflib
import types
import typing
from typing import Any, TypeVar, Union, get_args, get_origin

import pydantic

from gaits.infra.errors import InputError, SpecError
from gaits.infra.yaml_source import KeyPath, YamlDocument

__all__ = ["validate"]

M = TypeVar("M", bound=pydantic.BaseModel)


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
        "tuple_type": lambda: "a list",
        "string_too_long": lambda: f"at most {ctx.get('max_length')} characters",
        "string_too_short": lambda: f"at least {ctx.get('min_length')} characters",
        "string_pattern_mismatch": lambda: f"text matching {ctx.get('pattern')}",
        "dict_attributes_type": lambda: "a mapping",
    }
    if kind in table:
        return table[kind]()
    if kind == "value_error":
        msg = str(err.get("msg", ""))
        return msg.removeprefix("Value error, ")
    return str(err.get("msg", "a valid value"))


def _data_path(data: Any, loc: tuple[Any, ...], keep_last: bool) -> KeyPath:
    """``loc`` without pydantic's union and validator tags: only keys found in ``data``.

    The last part is kept when it names a missing key (``keep_last``).
    """
    out: list[str | int] = []
    for i, part in enumerate(loc):
        if isinstance(data, dict) and part in data:
            data = data[part]
            out.append(part)
        elif isinstance(data, list) and isinstance(part, int) and 0 <= part < len(data):
            data = data[part]
            out.append(part)
        elif keep_last and i == len(loc) - 1 and isinstance(part, str):
            out.append(part)
    return tuple(out)


def _mapping_at(data: Any, path: KeyPath) -> dict[str, Any]:
    """The mapping at ``path`` in ``data`` ({} when there is none)."""
    for part in path:
        if isinstance(data, dict) and part in data:
            data = data[part]
        elif isinstance(data, list) and isinstance(part, int) and 0 <= part < len(data):
            data = data[part]
        else:
            return {}
    return data if isinstance(data, dict) else {}


def _numeric_text_hint(text: str, integer: bool) -> str:
    """How to write a number YAML 1.1 reads as text (``1e3``) so that it reads as one."""
    value = float(text)
    if integer and value.is_integer():
        return f" (YAML reads {text!r} as text: write it in digits, {int(value)})"
    mantissa, exponent = f"{value:.6e}".split("e")
    mantissa = mantissa.rstrip("0")
    mantissa = mantissa + "0" if mantissa.endswith(".") else mantissa
    written = f"{mantissa}e{int(exponent):+d}"
    return (f" (YAML reads {text!r} as text: write a number with a dot and a signed "
            f"exponent, {written})")


def _looks_numeric(text: str) -> bool:
    """Text that Python reads as a number but YAML 1.1 does not (``1e3``, ``1e-3``)."""
    try:
        float(text)
    except ValueError:
        return False
    return any(c in text for c in "eE") and text.strip().lower() not in ("inf", "nan")


def validate(doc: YamlDocument, model: type[M], context: dict[str, Any] | None = None,
             error: type[InputError] = SpecError) -> M:
    """Validate ``doc.data`` as ``model``; the first failure becomes a :class:`SpecError`.

    ``error`` picks the subclass raised (e.g. for frame files and manifests).

    Alternatives of one union (``time_s``: a number or ``fastest``) are named together.
    """
    try:
        return model.model_validate(doc.data, context=context)
    except pydantic.ValidationError as exc:
        errs: list[dict[str, Any]] = [dict(e) for e in exc.errors()]
    for e in errs:
        e["path"] = _data_path(doc.data, tuple(e["loc"]), e["type"] == "missing")
    errs.sort(key=lambda e: ("[key]" not in e["loc"], e["type"] != "extra_forbidden",
                             len(e["path"])))
    err = errs[0]
    loc: KeyPath = err["path"]
    key = ".".join(str(p) for p in loc)
    where = doc.locate(loc)
    if err["type"] == "extra_forbidden":
        parent = _model_at(model, loc[:-1])
        valid = sorted(
            (info.alias or name) for name, info in parent.model_fields.items()
        ) if parent else []
        given = _mapping_at(doc.data, loc[:-1])        # a key already given is no hint
        near = difflib.get_close_matches(str(loc[-1]), [k for k in valid if k not in given],
                                         n=1)
        hint = f" (did you mean '{near[0]}'?)" if near else ""
        raise error(where, key, loc[-1], f"one of {', '.join(valid)}{hint}",
                        problem="unknown key")
    if err["type"] == "missing":
        raise error(where, key, None, "this key to be present",
                        problem="missing required key")
    alternatives = list(dict.fromkeys(_expected(e) for e in errs if e["path"] == loc))
    value = err.get("input")
    if isinstance(value, str) and _looks_numeric(value):
        alternatives[-1] += _numeric_text_hint(value, "integer" in alternatives[-1])
    if isinstance(value, (dict, list)) and err["type"] == "value_error":
        raise error(where, key, None, " or ".join(alternatives),
                    problem="inconsistent values")  # a whole mapping is no help to print
    raise error(where, key, value, " or ".join(alternatives))
