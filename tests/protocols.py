"""Protocol conformance beyond ``isinstance``, which checks only that the names exist."""

from __future__ import annotations

import inspect
from typing import Any


def protocol_members(protocol: type) -> dict[str, Any]:
    """Return the methods and properties ``protocol`` declares, by name."""
    return {
        name: member
        for name, member in vars(protocol).items()
        if not name.startswith("_") and (inspect.isfunction(member) or isinstance(member, property))
    }


def _signature(function: Any) -> inspect.Signature:
    return inspect.signature(function, eval_str=True)


def assert_implements(cls: type, protocol: type) -> None:
    """Assert that ``cls`` offers every member of ``protocol`` with the same signature.

    Methods must take the same parameters (names, kinds, defaults and annotations) and
    return the same type; properties must be properties of the same type.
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
