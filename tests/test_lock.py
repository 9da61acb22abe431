"""``requirements.lock``: every dependency CI installs is pinned to one exact version."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)$")


def canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def locked() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "requirements.lock").read_text(encoding="utf-8").splitlines():
        if not line or line.startswith("#"):
            continue
        match = PIN.match(line)
        assert match, f"requirements.lock: {line!r} is not NAME==VERSION; run `make lock`"
        pins[canonical(match[1])] = match[2]
    return pins


def test_every_dependency_of_every_extra_is_pinned() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    requirements = project["dependencies"] + [
        r for extra in project["optional-dependencies"].values() for r in extra
    ]
    names = {canonical(re.split(r"[\[<>=!~; ]", r, maxsplit=1)[0]) for r in requirements}
    names.discard("chekhov")  # the extras name the project itself
    missing = sorted(names - set(locked()))
    assert not missing, f"requirements.lock lacks {missing}; run `make lock`"


def test_pydantic_and_the_typing_internals_it_walks_are_pinned() -> None:
    pins = locked()
    for name in ("pydantic", "pydantic-core", "typing-extensions", "typing-inspection"):
        assert name in pins, f"requirements.lock does not pin {name}; run `make lock`"
    assert pins["pydantic"].startswith("2."), pins["pydantic"]


def test_the_lock_does_not_pin_the_project_itself() -> None:
    assert "chekhov" not in locked()
