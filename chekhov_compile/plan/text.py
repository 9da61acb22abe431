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
        return f"'{one_line(value)}'"
    if value is None:
        return "null"
    return repr(value)


def one_line(text: str) -> str:
    """Return ``text`` with its line breaks and other control characters escaped."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def describe(value: Any) -> str:
    """Say what kind of YAML value was found: ``a mapping``, ``text 'x'``, ``1.5``."""
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "null"
    if isinstance(value, str):
        return f"text {show(value)}" if len(value) <= 40 else "text"
    return show(value)


def list_names(names: Iterable[Any], limit: int = 20) -> str:
    """Return names joined by commas, the first ``limit`` of them, or ``(none)``."""
    names = [n if isinstance(n, str) else show(n) for n in names]  # YAML keys may be any scalar
    if not names:
        return "(none)"
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown


def did_you_mean(name: str, candidates: Iterable[Any]) -> str:
    """Return `` (did you mean 'x'?)`` for the closest candidate, or "" when none is close."""
    texts = [c for c in candidates if isinstance(c, str)]  # YAML keys may be any scalar
    close = difflib.get_close_matches(name, texts, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""
