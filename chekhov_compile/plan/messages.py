"""Pydantic validation errors rewritten for humans: our wording, "did you mean", positions."""

from __future__ import annotations

import types
import typing
from collections.abc import Callable, Mapping
from typing import Annotated, Any, Union

from pydantic import BaseModel, Tag

from chekhov_compile.exceptions import PlanIssue
from chekhov_compile.plan.limits import MAX_NAME_LENGTH
from chekhov_compile.plan.models import UNION_TAGS, Plan
from chekhov_compile.plan.text import describe, did_you_mean, show
from chekhov_compile.plan.yaml_source import Loc, YamlSource, format_loc


def _written_key(data: Any, parent: Loc, part: Any) -> Any:
    """Return the YAML key pydantic spells ``part`` in an error (``None`` as ``'None'``)."""
    node = data
    for step in parent:
        if isinstance(node, Mapping) and step in node:
            node = node[step]
        elif isinstance(node, list) and isinstance(step, int) and 0 <= step < len(node):
            node = node[step]
        else:
            return part
    if not isinstance(node, Mapping):
        return part
    for key in node:  # the same type first: a key `true` equals 1, as pydantic writes it
        if type(key) is type(part) and key == part:
            return key
    return next((key for key in node if key == part or str(key) == str(part)), part)


def _normalize(loc: tuple[Any, ...], yaml_source: YamlSource) -> tuple[Loc, bool]:
    """Drop pydantic's union tags from an error location; say if it was a dict key."""
    out: list[str | int] = []
    is_key = False
    for index, part in enumerate(loc):
        if part == "[key]":
            is_key = True
            continue
        if loc[index + 1 : index + 2] == ("[key]",):
            part = _written_key(yaml_source.data, tuple(out), part)
        candidate = (*out, part)
        if part in UNION_TAGS and candidate not in yaml_source.positions:
            continue
        out.append(part)
    return tuple(out), is_key


def _model_at(loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """Return the model validated at a raw pydantic error location (tags included)."""
    annotation: Any = Plan
    for part in loc:
        annotation = _step(annotation, part)
        if annotation is None:
            return None
    model = _unwrap(annotation, None)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _unwrap(annotation: Any, tag: str | None) -> Any:
    while True:
        origin = typing.get_origin(annotation)
        if origin is Annotated:
            annotation = typing.get_args(annotation)[0]
        elif origin is Union or origin is types.UnionType:
            members = [a for a in typing.get_args(annotation) if a is not type(None)]
            if tag is not None:
                for member in members:
                    meta = getattr(member, "__metadata__", ())
                    if any(isinstance(m, Tag) and m.tag == tag for m in meta):
                        return member
            if len(members) != 1:
                return annotation
            annotation = members[0]
        else:
            return annotation


def _step(annotation: Any, part: Any) -> Any:
    current = _unwrap(annotation, part if isinstance(part, str) else None)
    if isinstance(part, str) and part in UNION_TAGS and current is not _unwrap(annotation, None):
        return current
    if isinstance(current, type) and issubclass(current, BaseModel):
        for name, info in current.model_fields.items():
            if part in (name, info.alias):
                return info.annotation
        return None
    origin = typing.get_origin(current)
    args = typing.get_args(current)
    if origin in (list, tuple) and isinstance(part, int) and args:
        return args[0]
    if origin is dict and args:
        return args[1]
    return None


def _field_names(model: type[BaseModel]) -> list[str]:
    return [info.alias or name for name, info in model.model_fields.items()]


_LIMIT_NAMES = {
    "events": ("event(s)", "MAX_EVENTS"),
    "systems": ("systems", "MAX_SYSTEMS"),
    "activities": ("activities", "MAX_ACTIVITIES"),
    "constraints": ("constraints", "MAX_CONSTRAINTS"),
    "vertices": ("vertices", "MAX_VERTICES"),  # the only lists with a minimum: events, these
    "path_constraints": ("path constraints", "MAX_PATH_CONSTRAINTS"),
}


def _message(error: Any, loc: Loc, is_key: bool) -> str:
    """Rewrite one pydantic error dict for a human, or keep its message."""
    kind: str = error["type"]
    value = error.get("input")
    ctx = error.get("ctx") or {}
    last = loc[-1] if loc else None
    rewrites: dict[str, Callable[[], str]] = {
        "missing": lambda: f"missing required field {show(last)}",
        "extra_forbidden": lambda: _extra_message(error, str(last)),
        "finite_number": lambda: f"expected a finite number, got {show(value)}",
        "float_type": lambda: f"expected a number, got {describe(value)}",
        "float_parsing": lambda: f"expected a number, got {describe(value)}",
        "bool_type": lambda: f"expected true or false, got {describe(value)}",
        "string_type": lambda: f"expected a name or text, got {describe(value)}",
        "string_pattern_mismatch": lambda: (
            f"invalid name {show(value)}: use letters, digits, '_', '-' or '.', starting "
            f"with a letter or '_', at most {MAX_NAME_LENGTH} characters"
        ),
        "string_too_long": lambda: (
            f"invalid name: longer than {MAX_NAME_LENGTH} characters (MAX_NAME_LENGTH)"
        ),
        "list_type": lambda: f"expected a list, got {describe(value)}",
        "tuple_type": lambda: f"expected a pair [lo, hi] or [y, ydot], got {describe(value)}",
        "dict_type": lambda: f"expected a mapping, got {describe(value)}",
        "model_type": lambda: f"expected a mapping, got {describe(value)}",
        "model_attributes_type": lambda: f"expected a mapping, got {describe(value)}",
        "too_short": lambda: _length_message(loc, ctx, short=True),
        "too_long": lambda: _length_message(loc, ctx, short=False),
    }
    if kind in rewrites:
        message = rewrites[kind]()
    else:
        message = str(error["msg"])
        if kind == "value_error" and message.startswith("Value error, "):
            message = message.removeprefix("Value error, ")
    if is_key:
        message = f"invalid key: {message}"
    return message


def _extra_message(error: Any, name: str) -> str:
    model = _model_at(tuple(error["loc"])[:-1])
    if model is None:
        return f"unknown field '{name}'"
    allowed = _field_names(model)
    hint = did_you_mean(name, allowed)
    return f"unknown field '{name}'{hint}; allowed fields are: {', '.join(allowed)}"


def _length_message(loc: Loc, ctx: Mapping[str, Any], short: bool) -> str:
    field_name = next((p for p in reversed(loc) if isinstance(p, str)), "")
    actual = ctx.get("actual_length")
    if isinstance(loc[-1] if loc else None, str) and field_name in _LIMIT_NAMES:
        what, constant = _LIMIT_NAMES[field_name]
        if short:
            return f"expected at least {ctx.get('min_length')} {what}, got {actual}"
        return f"{actual} {what} exceed the limit of {ctx.get('max_length')} ({constant})"
    # A pair: an interval [lo, hi] or a vertex [y, ydot].
    return f"expected a pair of numbers, got {actual} items"


def issue_from_error(error: Any, yaml_source: YamlSource) -> PlanIssue:
    """Turn one pydantic error into a plan issue at its YAML position.

    Args:
        error: one item of ``ValidationError.errors()``.
        yaml_source: the loaded YAML, for positions and to tell tags from written keys.

    Returns:
        The issue: field path as written in the YAML, message, line and column.
    """
    loc, is_key = _normalize(tuple(error["loc"]), yaml_source)
    if error["type"] == "missing" and loc and isinstance(loc[-1], int):
        # A pair [lo, hi] with too few items: pydantic names each missing item; the
        # problem is the pair's (parse_plan drops the repeats).
        loc = loc[:-1]
        found = error.get("input")
        count = len(found) if isinstance(found, list) else 0
        message = f"expected a pair of numbers, got {count} item{'' if count == 1 else 's'}"
    else:
        message = _message(error, loc, is_key)
    line, column = yaml_source.position(loc) or (None, None)
    return PlanIssue(format_loc(loc), message, line, column)
