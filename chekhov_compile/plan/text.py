"""How plan error messages write things: values as YAML spells them, names, "did you mean"."""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from typing import Any


def show(value: Any) -> str:
    """Render a value the way it is written in YAML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    if isinstance(value, str):
        return f"'{value}'"
    if value is None:
        return "null"
    return repr(value)


def describe(value: Any) -> str:
    """Say what kind of YAML value was found: ``a mapping``, ``text 'x'``, ``1.5``."""
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "null"
    if isinstance(value, str):
        return f"text '{value}'" if len(value) <= 40 else "text"
    return show(value)


def list_names(names: Iterable[str], limit: int = 20) -> str:
    """Return names joined by commas, the first ``limit`` of them, or ``(none)``."""
    names = list(names)
    if not names:
        return "(none)"
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """Return `` (did you mean 'x'?)`` for the closest candidate, or "" when none is close."""
    close = difflib.get_close_matches(name, list(candidates), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""
