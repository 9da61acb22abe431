"""Hostile plans for the fuzz tests: the shipped plans, mutated one node at a time.

A plan is read into a tree whose mappings keep their entries as a list of pairs (so that a
key can be duplicated), mutated by hypothesis-drawn operations, and written back as block
YAML, one node per line where it can be, so that error positions are meaningful.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

from chekhov_compile.plan.yaml_source import load_yaml

PLANS = sorted((Path(__file__).resolve().parent.parent / "plans").glob("*.yaml"))

#: The sway plan with every optional field of the format given (no shipped plan has them all).
EVERY_FIELD = """\
# The sway plan with every field of the format.
name: every-field
description: The sway plan, every optional field given.
control_period: 0.01
events: [start, shifted, finish, ball]
systems:
  cm_y: {description: Lateral centre of mass., kp: 20.0, kd: 9.0, axis: y}
footholds:
  - name: foothold_1
    landing: shifted
    swing: [shift_left]
    region: {x: [0.0, 0.0], y: [-0.005, 0.005]}
activities:
  - name: shift_left
    description: To the left.
    system: cm_y
    start: start
    finish: shifted
    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}
    init: {y: [-0.005, 0.005], ydot: [-0.01, 0.01]}
    goal: {vertices: [[0.06, -0.05], [0.09, -0.05], [0.09, 0.05], [0.06, 0.05]]}
    next: shift_back
    path_constraints:
      - {y: 1.0, ydot: 0.0, y_set: 0.0, yd_set: 0.0, min: -0.2, max: 0.2}
  - name: shift_back
    system: cm_y
    start: shifted
    finish: finish
    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}
    goal: {y: [-0.01, 0.01], ydot: [-0.02, 0.02]}
    foothold: foothold_1
constraints:
  - {from: start, to: shifted, min: 0.5, max: 1.2}
  - {from: start, to: finish, min: 1.5, max: 3.0}
  - {from: start, to: ball, min: 0.5, max: 1.0, contingent: true,
     observation: {lead: 0.2, accuracy: 0.01}}
"""

#: The plans mutated, by name: the shipped ones and EVERY_FIELD.
SOURCES = {p.name: p.read_text(encoding="utf-8") for p in PLANS} | {"every-field": EVERY_FIELD}

#: Every field name of the format, so that junk mappings hit real fields too.
FIELD_NAMES = [
    "name", "description", "control_period", "events", "systems", "activities",
    "constraints", "kp", "kd", "system", "start", "finish", "setpoint_limits", "init",
    "goal", "next", "path_constraints", "y", "ydot", "y_set", "yd_set", "vertices",
    "from", "to", "min", "max", "contingent", "observation", "lead", "accuracy",
]  # fmt: skip


class Map(list):  # type: ignore[type-arg]
    """A YAML mapping as a list of (key, value) pairs; keys may repeat."""


Path_ = tuple[int, ...]  # indices from the root: a pair's index in a Map, an item's in a list


def to_tree(data: Any) -> Any:
    """Return plain YAML data as a tree of ``Map``s, lists and scalars."""
    if isinstance(data, dict):
        return Map((key, to_tree(value)) for key, value in data.items())
    if isinstance(data, list):
        return [to_tree(item) for item in data]
    return data


def read_plan(text: str) -> Any:
    """Return plan text as a tree (read with the compiler's own YAML loader)."""
    return to_tree(load_yaml(text).data)


def paths(tree: Any, prefix: Path_ = ()) -> list[Path_]:
    """Return the path of every node below the root (values of pairs, list items)."""
    found: list[Path_] = []
    if isinstance(tree, Map):
        for index, (_, value) in enumerate(tree):
            found.append((*prefix, index))
            found += paths(value, (*prefix, index))
    elif isinstance(tree, list):
        for index, item in enumerate(tree):
            found.append((*prefix, index))
            found += paths(item, (*prefix, index))
    return found


def signature(tree: Any, path: Path_) -> str:
    """Return the field a node is, as a path of keys with every list index as ``[]``."""
    text = ""
    for index in path:
        if isinstance(tree, Map):
            key, tree = tree[index]
            text += f".{key}" if text else str(key)
        else:
            tree = tree[index]
            text += "[]"
    return text


#: One value of each YAML kind, and of wrong shapes, for the exhaustive sweep of fields.
KIND_EXAMPLES: dict[str, Any] = {
    "null": None,
    "bool": True,
    "number": 1.5,
    "text": "x",
    "list": [],
    "mapping": Map(),
}


def wrong_examples(original: Any) -> list[Any]:
    """Return one value of every other kind than ``original``'s, and wrong shapes of it."""
    values = [v for k, v in KIND_EXAMPLES.items() if k != kind(original)]
    values += [[original], Map([("value", original)]), [[1.5], "x"], Map([("x", None)])]
    if (
        kind(original) == "list"
        and len(original) == 2
        and all(kind(v) == "number" for v in original)
    ):
        values += [original[:1], [*original, original[-1]]]  # a pair of 1 or 3 numbers
    return values


def get(tree: Any, path: Path_) -> Any:
    """Return the node at ``path``."""
    for index in path:
        tree = tree[index][1] if isinstance(tree, Map) else tree[index]
    return tree


def replaced(tree: Any, path: Path_, value: Any) -> Any:
    """Return a copy of ``tree`` with the node at ``path`` replaced by ``value``."""
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(tree, Map):
        out = Map(tree)
        key, child = out[head]
        out[head] = (key, replaced(child, rest, value))
        return out
    items = list(tree)
    items[head] = replaced(items[head], rest, value)
    return items


def edited_parent(tree: Any, path: Path_, edit: Any) -> Any:
    """Return a copy of ``tree`` whose parent of ``path`` is ``edit(parent, index)``."""
    parent = get(tree, path[:-1])
    copy = Map(parent) if isinstance(parent, Map) else list(parent)
    edit(copy, path[-1])
    return replaced(tree, path[:-1], copy)


def kind(value: Any) -> str:
    """The YAML kind of a value: null, bool, number, text, list or mapping."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "text"
    return "list" if isinstance(value, list) and not isinstance(value, Map) else "mapping"


# ---------------------------------------------------------------------------------------
# Writing YAML


_PLAIN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_RESERVED = {"true", "false", "null", "yes", "no", "on", "off"}


def scalar(value: Any) -> str:
    """Return a scalar as YAML writes it (strings double-quoted, JSON-escaped)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    text = str(value)
    if _PLAIN.match(text) and text.lower() not in _RESERVED:
        return text
    return json.dumps(text)


def _is_leaf(value: Any) -> bool:
    return not isinstance(value, list) or len(value) == 0


def _leaf(value: Any) -> str:
    if isinstance(value, Map):
        return "{}"
    if isinstance(value, list):
        return "[]"
    return scalar(value)


def _lines(tree: Any, indent: int) -> list[str]:
    pad = " " * indent
    lines: list[str] = []
    if isinstance(tree, Map):
        for key, value in tree:
            if _is_leaf(value):
                lines.append(f"{pad}{scalar(key)}: {_leaf(value)}")
            else:
                lines.append(f"{pad}{scalar(key)}:")
                lines += _lines(value, indent + 2)
    else:
        for item in tree:
            if _is_leaf(item):
                lines.append(f"{pad}- {_leaf(item)}")
            else:
                child = _lines(item, indent + 2)
                child[0] = f"{pad}- {child[0][indent + 2 :]}"
                lines += child
    return lines


def dump(tree: Any) -> str:
    """Return the tree as block YAML text."""
    if _is_leaf(tree):
        return _leaf(tree) + "\n"
    return "\n".join(_lines(tree, 0)) + "\n"


# ---------------------------------------------------------------------------------------
# Hypothesis strategies

_text = st.text(max_size=12) | st.sampled_from(["", " ", "a b", "x:y", "é", "\n", "\x00"])
_scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(10**20), 10**20)
    | st.floats(allow_nan=True, allow_infinity=True)
    | _text
)
_keys = st.sampled_from(FIELD_NAMES) | _text | st.integers(-3, 3) | st.booleans() | st.none()
junk = st.recursive(
    _scalars,
    lambda children: (
        st.lists(children, max_size=4) | st.lists(st.tuples(_keys, children), max_size=4).map(Map)
    ),
    max_leaves=8,
)


_BY_KIND: dict[str, st.SearchStrategy[Any]] = {
    "null": st.none(),
    "bool": st.booleans(),
    "number": st.integers(-(10**20), 10**20) | st.floats(allow_nan=True, allow_infinity=True),
    "text": _text,
    "list": st.lists(junk, max_size=4),
    "mapping": st.lists(st.tuples(_keys, junk), max_size=4).map(Map),
}


def wrong_for(original: Any) -> st.SearchStrategy[Any]:
    """Return values of another YAML kind than ``original``, or of a wrong shape."""
    kinds = [k for k in _BY_KIND if k != kind(original)]
    other_kind = st.sampled_from(kinds).flatmap(lambda k: _BY_KIND[k])
    shapes: list[st.SearchStrategy[Any]] = [
        st.just([original]),  # wrapped in a list
        st.just(Map([("value", original)])),  # wrapped in a mapping
    ]
    if isinstance(original, list) and not isinstance(original, Map) and original:
        shapes.append(st.just(original[:1]))  # too short
        shapes.append(st.just([*original, original[-1]]))  # one too many
        shapes.append(st.lists(junk, min_size=1, max_size=3))
    if isinstance(original, Map):
        shapes.append(st.just(list(original)))  # the pairs as a list
        shapes.append(st.just([v for _, v in original]))  # the values as a list
    return st.one_of(other_kind, *shapes)


@dataclass(frozen=True)
class Mutant:
    """A mutated plan: its text and the operations that made it."""

    source: str
    text: str
    operations: tuple[str, ...]


def _typo(word: str, draw: st.DrawFn) -> str:
    if not word:
        return "x"
    i = draw(st.integers(0, len(word) - 1))
    how = draw(st.sampled_from(["drop", "double", "swap", "case"]))
    if how == "drop":
        return word[:i] + word[i + 1 :] or "x"
    if how == "double":
        return word[: i + 1] + word[i:]
    if how == "swap" and i + 1 < len(word):
        return word[:i] + word[i + 1] + word[i] + word[i + 2 :]
    return word[:i] + word[i].swapcase() + word[i + 1 :]


def _merge_sections(tree: Any, draw: st.DrawFn) -> tuple[Any, str] | None:
    """Delete a top-level ``key:`` line so its list items join the list above it."""
    if not isinstance(tree, Map):
        return None
    candidates = [
        i
        for i in range(1, len(tree))
        if kind(tree[i][1]) == "list" and kind(tree[i - 1][1]) == "list" and tree[i][1]
    ]
    if not candidates:
        return None
    i = draw(st.sampled_from(candidates))
    out = Map(tree)
    above_key, above = out[i - 1]
    out[i - 1] = (above_key, [*above, *tree[i][1]])
    del out[i]
    return out, f"deleted the line '{tree[i][0]}:' (its items join '{above_key}')"


OPERATIONS = ["wrong type", "drop key", "duplicate key", "rename key", "drop item",
              "duplicate item", "merge sections", "truncate"]  # fmt: skip


def mutate(tree: Any, draw: st.DrawFn) -> tuple[Any, str, int | None]:
    """Apply one drawn operation; return the tree, what was done, and a truncation offset."""
    operation = draw(st.sampled_from(OPERATIONS))
    nodes = paths(tree)
    if operation == "merge sections":
        merged = _merge_sections(tree, draw)
        if merged is not None:
            return merged[0], merged[1], None
        operation = "wrong type"
    if operation == "truncate":
        return tree, "truncate", draw(st.integers(0, 10**9))
    if operation in ("drop item", "duplicate item"):
        items = [p for p in nodes if kind(get(tree, p[:-1])) == "list"]
        if items:
            path = draw(st.sampled_from(items))
            if operation == "drop item":
                return edited_parent(tree, path, lambda c, i: c.pop(i)), f"{operation} {path}", None
            return (
                edited_parent(tree, path, lambda c, i: c.insert(i, c[i])),
                f"{operation} {path}",
                None,
            )
        operation = "wrong type"
    if operation in ("drop key", "duplicate key", "rename key"):
        keyed = [p for p in nodes if isinstance(get(tree, p[:-1]), Map)]
        path = draw(st.sampled_from(keyed))
        key, value = get(tree, path[:-1])[path[-1]]
        if operation == "drop key":
            return edited_parent(tree, path, lambda c, i: c.pop(i)), f"drop key {key!r}", None
        if operation == "duplicate key":
            again = draw(st.just(value) | wrong_for(value))
            return (
                edited_parent(tree, path, lambda c, i: c.insert(i + 1, (key, again))),
                f"duplicate key {key!r}",
                None,
            )
        if draw(st.booleans()):
            new_key: Any = _typo(str(key), draw)
        else:
            new_key = draw(_keys.filter(lambda k: k != key))
        return (
            edited_parent(tree, path, lambda c, i: c.__setitem__(i, (new_key, c[i][1]))),
            f"rename key {key!r} -> {new_key!r}",
            None,
        )
    path = draw(st.sampled_from(nodes))
    value = draw(wrong_for(get(tree, path)))
    return replaced(tree, path, value), f"wrong type at {path}: {value!r}", None


def mutants(max_operations: int = 3) -> st.SearchStrategy[Mutant]:
    """Return a strategy of mutated shipped plans (1 to ``max_operations`` operations)."""

    @st.composite
    def build(draw: st.DrawFn) -> Mutant:
        source = draw(st.sampled_from(sorted(SOURCES)))
        tree = read_plan(SOURCES[source])
        done: list[str] = []
        cut: int | None = None
        for _ in range(draw(st.integers(1, max_operations))):
            tree, what, offset = mutate(tree, draw)
            done.append(what)
            cut = offset if offset is not None else cut
        text = dump(tree)
        if cut is not None:
            text = text[: cut % (len(text) + 1)]
        return Mutant(source, text, tuple(done))

    return build()
