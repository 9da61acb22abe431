"""Protocol conformance beyond ``isinstance``, which checks only that the names exist."""

from __future__ import annotations

import inspect
from typing import Any, Protocol


def _protocols(protocol: type) -> list[type]:
    """``protocol`` and the protocols it extends, most derived first."""
    return [
        c
        for c in protocol.__mro__
        if getattr(c, "_is_protocol", False) and c is not Protocol and c is not object
    ]


def protocol_members(protocol: type) -> dict[str, Any]:
    """Return the methods and properties ``protocol`` declares or inherits, by name."""
    members: dict[str, Any] = {}
    for p in reversed(_protocols(protocol)):
        members |= {
            name: member
            for name, member in vars(p).items()
            if not name.startswith("_")
            and (inspect.isfunction(member) or isinstance(member, property))
        }
    return members


def protocol_attributes(protocol: type) -> tuple[str, ...]:
    """Return the data attributes ``protocol`` declares or inherits (annotated, no value)."""
    names: list[str] = []
    for p in reversed(_protocols(protocol)):
        names += [n for n in vars(p).get("__annotations__", {}) if n not in names]
    return tuple(names)


def _signature(function: Any) -> inspect.Signature:
    return inspect.signature(function, eval_str=True)


def lacks(cls: type, protocol: type) -> list[str]:
    """Return the sorted names of the members and attributes of ``protocol`` that ``cls`` lacks.

    Attributes count as present when the class defines them (an instance's own attributes
    are not seen: :func:`assert_implements` checks those on an instance).
    """
    names = [*protocol_members(protocol), *protocol_attributes(protocol)]
    return sorted(n for n in names if inspect.getattr_static(cls, n, None) is None)


def assert_implements(cls: type, protocol: type, instance: object | None = None) -> None:
    """Assert that ``cls`` offers every member of ``protocol`` with the same signature.

    Methods must take the same parameters (names, kinds, defaults and annotations) and
    return the same type; properties must be properties of the same type. Inherited
    members count (``Legged`` extends ``Plant``). The protocol's data attributes must be
    present on ``instance`` (required when the protocol declares any).
    """
    members = protocol_members(protocol)
    assert members, f"{protocol.__name__} declares no members"
    for name, expected in members.items():
        actual = inspect.getattr_static(cls, name, None)
        where = f"{cls.__name__}.{name}"
        assert actual is not None, f"{where} is missing ({protocol.__name__} declares it)"
        if isinstance(expected, property):
            assert isinstance(actual, property), f"{where} must be a property"
            assert expected.fget is not None and actual.fget is not None, where
            assert (
                _signature(actual.fget).return_annotation
                == _signature(expected.fget).return_annotation
            ), f"{where}: the property's type differs from {protocol.__name__}'s"
            continue
        assert inspect.isfunction(actual), f"{where} must be a method, got {type(actual)}"
        want, got = _signature(expected), _signature(actual)
        assert list(got.parameters.values()) == list(want.parameters.values()), (
            f"{where}{got} does not take the parameters of {protocol.__name__}.{name}{want}"
        )
        assert got.return_annotation == want.return_annotation, (
            f"{where} returns {got.return_annotation}, "
            f"{protocol.__name__}.{name} returns {want.return_annotation}"
        )
    attributes = protocol_attributes(protocol)
    if attributes:
        assert instance is not None, f"{protocol.__name__} declares attributes: pass an instance"
        assert isinstance(instance, cls), f"the instance is a {type(instance).__name__}"
        for name in attributes:
            assert hasattr(instance, name), f"{cls.__name__} instance lacks {name}"
