"""Writing a plan as YAML: one writer, from the model, with the comments a file carries.

:func:`plan_yaml` writes a :class:`~chekhov_compile.plan.models.Plan` the way the
committed plans are written: the top-level fields as a block mapping, ``events`` as one
flow list (cut into lines as :attr:`Comments.event_lines` says), ``systems`` one flow
mapping a line, ``activities`` as block mappings whose values are flow collections, and
``constraints`` one flow mapping a line. It writes the fields the model was given
and are not None (``exclude_unset``, ``exclude_none``: None is every optional field's
default), in the models' field order, floats as ``repr`` writes them (the
shortest text that reads back to the same float), and strings plain unless that would read
back as something else. :func:`chekhov_compile.plan.loading.parse_plan` reads the text
back to an equal model.

Comments are not part of a plan: :class:`Comments` holds them by field path, and
:func:`commented_plan` assembles a plan and its comments from :class:`Noted` items.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Generic, TypeVar

from chekhov_compile.exceptions import YamlLoadError
from chekhov_compile.plan.models import Activity, Constraint, Foothold, Plan, System
from chekhov_compile.plan.text import show
from chekhov_compile.plan.yaml_source import Loc, load_yaml

__all__ = ["Comments", "CommentedPlan", "Noted", "commented_plan", "plan_yaml"]

T_co = TypeVar("T_co", covariant=True)

_INDENT = "  "


@dataclass(frozen=True)
class Comments:
    """The comments written around a plan's fields; they are not part of the plan.

    Attributes:
        header: whole comment lines at the top of the file, without the leading ``# ``.
        after: a comment at the end of a line, by field path: ``("control_period",)``
            after a top-level field (``("systems",)``: after its key), ``("systems",
            "cm_x")`` after a system, ``("events", i)`` after the line that ends with
            event ``i``, ``("constraints", i)`` after constraint ``i``. Default none.
        above: whole comment lines above an item of a list, by its path:
            ``("activities", i)`` or ``("constraints", i)``. Default none.
        event_lines: how many events each line of the events list holds (the rest, if
            any, go on one more line). Default ``()``: all on the ``events:`` line.
    """

    header: tuple[str, ...] = ()
    after: Mapping[Loc, str] = field(default_factory=dict)
    above: Mapping[Loc, tuple[str, ...]] = field(default_factory=dict)
    event_lines: tuple[int, ...] = ()


@dataclass(frozen=True)
class Noted(Generic[T_co]):
    """An item of a plan (an event line, a system, an activity, a constraint) and its comments.

    Attributes:
        item: the item.
        after: the comment at the end of its (last) line; default none.
        above: whole comment lines before it; default none.
    """

    item: T_co
    after: str | None = None
    above: tuple[str, ...] = ()


@dataclass(frozen=True)
class CommentedPlan:
    """A plan and the comments its YAML file carries.

    Attributes:
        plan: the validated plan.
        comments: what the file says beside the plan.
    """

    plan: Plan
    comments: Comments = Comments()

    def yaml(self) -> str:
        """Return the plan's YAML text with its comments (see :func:`plan_yaml`)."""
        return plan_yaml(self.plan, self.comments)


def commented_plan(
    *,
    header: Sequence[str],
    name: str,
    description: str,
    control_period: Noted[float],
    events: Sequence[Noted[Sequence[str]]],
    systems: Noted[Mapping[str, Noted[System]]],
    activities: Sequence[Noted[Activity]],
    constraints: Sequence[Noted[Constraint]],
    footholds: Sequence[Noted[Foothold]] = (),
) -> CommentedPlan:
    """Assemble a plan and its comments from noted parts.

    Args:
        header: the file's first comment lines, without ``# ``.
        name: the plan's name.
        description: what the plan does.
        control_period: the dispatcher tick [s].
        events: the events, one noted line each (in order; the first is the start).
        systems: the systems by name; the note of the whole goes after ``systems:``.
        activities: the activities, in order.
        constraints: the temporal constraints, in order.
        footholds: the foothold regions, in landing order (default none: the plan has
            no ``footholds`` field).

    Returns:
        The validated plan with the comments the parts carry.

    Raises:
        pydantic.ValidationError: the parts do not make a valid plan.
    """
    after: dict[Loc, str] = {}
    above: dict[Loc, tuple[str, ...]] = {}
    if control_period.after is not None:
        after[("control_period",)] = control_period.after
    if systems.after is not None:
        after[("systems",)] = systems.after
    for system_name, system in systems.item.items():
        if system.after is not None:
            after[("systems", system_name)] = system.after
    names: list[str] = []
    for line in events:
        names += line.item
        if line.after is not None:
            after[("events", len(names) - 1)] = line.after
    lists: tuple[tuple[str, Sequence[Noted[object]]], ...] = (
        ("footholds", footholds),
        ("activities", activities),
        ("constraints", constraints),
    )
    for key, items in lists:
        for index, noted in enumerate(items):
            if noted.above:
                above[(key, index)] = noted.above
            if noted.after is not None:
                after[(key, index)] = noted.after
    optional: dict[str, object] = {}
    if footholds:
        optional["footholds"] = [noted.item for noted in footholds]
    plan = Plan(
        name=name,
        description=description,
        control_period=control_period.item,
        events=names,
        systems={key: system.item for key, system in systems.item.items()},
        activities=[noted.item for noted in activities],
        constraints=[noted.item for noted in constraints],
        **optional,  # type: ignore[arg-type]
    )
    comments = Comments(
        header=tuple(header),
        after=after,
        above=above,
        event_lines=tuple(len(line.item) for line in events),
    )
    return CommentedPlan(plan, comments)


# ---------------------------------------------------------------------------------------
# The writer


def plan_yaml(plan: Plan, comments: Comments = Comments()) -> str:
    """Return the YAML text of ``plan``, with ``comments`` around its fields.

    Args:
        plan: a validated plan.
        comments: the comments to write (default none).

    Returns:
        The text, ending with a newline; :func:`~chekhov_compile.plan.loading.parse_plan`
        reads it back to a plan equal to ``plan``.
    """
    data = plan.model_dump(by_alias=True, exclude_unset=True, exclude_none=True)
    lines = [f"# {line}" for line in comments.header]
    for key, value in data.items():
        note = comments.after.get((key,))
        if key == "events" and value:
            lines += _event_lines(value, comments)
        elif key == "systems" and value:
            lines.append(_noted(f"{key}:", note))
            lines += [
                _noted(
                    f"{_INDENT}{_scalar(name)}: {_flow(system)}", comments.after.get((key, name))
                )
                for name, system in value.items()
            ]
        elif key in ("footholds", "activities", "constraints") and value:
            lines.append(_noted(f"{key}:", note))
            for index, item in enumerate(value):
                lines += [f"{_INDENT}# {line}" for line in comments.above.get((key, index), ())]
                block = _item_lines(item, block=key != "constraints")
                block[-1] = _noted(block[-1], comments.after.get((key, index)))
                lines += block
        else:
            lines.append(_noted(f"{key}: {_block_value(value)}", note))
    return "\n".join(lines) + "\n"


def _noted(line: str, note: str | None) -> str:
    """Return ``line`` with ``note`` as its end-of-line comment (two spaces before ``#``)."""
    return line if note is None else f"{line}  # {note}"


def _event_lines(events: list[str], comments: Comments) -> list[str]:
    """Return the events as one flow list over the lines :attr:`Comments.event_lines` says."""
    rows: list[list[str]] = []
    rest = list(events)
    for count in comments.event_lines:
        if rest:
            rows.append(rest[:count])
            rest = rest[count:]
    if rest:
        rows.append(rest)
    lines = []
    last = -1
    for number, row in enumerate(rows):
        last += len(row)
        start = "events: [" if number == 0 else _INDENT
        end = "]" if number == len(rows) - 1 else ","
        text = start + ", ".join(_scalar(name, flow=True) for name in row) + end
        lines.append(_noted(text, comments.after.get(("events", last))))
    return lines


def _item_lines(item: dict[str, Any], block: bool) -> list[str]:
    """Return one item of a top-level list: a block mapping (``block``) or a flow mapping."""
    if not block:
        return [f"{_INDENT}- {_flow(item)}"]
    lines = []
    for number, (key, value) in enumerate(item.items()):
        lead = f"{_INDENT}- " if number == 0 else _INDENT * 2
        lines.append(f"{lead}{_scalar(key)}: {_block_value(value)}")
    return lines


def _block_value(value: Any) -> str:
    """Return the value of a block mapping's entry: a string as a block scalar, else flow."""
    return _scalar(value) if isinstance(value, str) else _flow(value)


def _flow(value: Any) -> str:
    """Return ``value`` (a dumped model's dict, list, tuple or scalar) in YAML flow style."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_scalar(k, True)}: {_flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, str):
        return _scalar(value, flow=True)
    return _number(value)


def _number(value: Any) -> str:
    """Return a boolean, None, an int or a float as YAML reads it back (:func:`.text.show`)."""
    if value is None or isinstance(value, bool | int | float):
        return show(value)
    raise TypeError(f"a plan holds no {type(value).__name__}: {value!r}")


@lru_cache(maxsize=4096)
def _scalar(text: str, flow: bool = False) -> str:
    """Return ``text`` plain if YAML reads it back as this string there, else double-quoted.

    Args:
        text: the string.
        flow: it stands inside a flow collection (where ``,``, ``[``, ``]``, ``{``,
            ``}`` end a plain scalar).
    """
    if _reads_back(text, text, flow):
        return text
    quoted = json.dumps(text, ensure_ascii=False)  # a JSON string is a YAML double-quoted one
    return quoted if _reads_back(quoted, text, flow) else json.dumps(text)


def _reads_back(written: str, text: str, flow: bool) -> bool:
    """Whether ``written`` reads back as the string ``text`` (as a flow item or a value)."""
    document = f"[{written}]" if flow else f"key: {written}"
    try:
        data = load_yaml(document).data
    except YamlLoadError:
        return False
    value = data[0] if flow and isinstance(data, list) and len(data) == 1 else None
    if not flow and isinstance(data, dict):
        value = data.get("key")
    return value == text and isinstance(value, str)
