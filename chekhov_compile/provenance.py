"""What an artifact records about how it was made: the normalised plan's hash and the options.

``qsp-compile`` writes both into the artifact's root attributes (``plan_model_sha256``,
``compile_options``: ``schemas/qcp-layout.md``); ``qsp-compile check --plan``
(:mod:`chekhov_compile.freshness`) recomputes them from the plan on disk and the options
it expects, and calls the artifact stale when they differ.

The plan's hash is of the *validated model*, not of the text: the :class:`Plan` dumped
with the names users write (``from``, ``min``, ``max``), defaults filled in, as JSON with
sorted keys, no spaces and every float written exactly (``repr``: it reads back to the
same double; ``Infinity`` for an unbounded ``max``). A comment, a reformatting, a
reordered mapping or a default written out leave it unchanged; a changed bound, region
or name changes it. ``plan_sha256`` (the text's hash) stays as it was: campaigns key on it.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from chekhov_compile.plan.models import Plan


def plan_data(plan: Plan) -> Any:
    """Return ``plan`` as plain data (dicts, lists, scalars) under the names users write.

    The foothold fields (``footholds``, ``activities[*].foothold``, ``systems.*.axis``)
    are left out where they are at their defaults, so that a plan without footholds
    hashes as it did before they existed.
    """
    data = plan.model_dump(mode="python", by_alias=True)
    if not data["footholds"]:
        del data["footholds"]
    for activity in data["activities"]:
        if activity["foothold"] is None:
            del activity["foothold"]
    for system in data["systems"].values():
        if system["axis"] is None:
            del system["axis"]
    return data


def canonical_plan_json(plan: Plan) -> str:
    """Return the normalised plan: sorted keys, no spaces, exact floats (see the module)."""
    return json.dumps(
        plan_data(plan), sort_keys=True, separators=(",", ":"), allow_nan=True, ensure_ascii=False
    )


def plan_model_sha256(plan: Plan) -> str:
    """Return the hex SHA-256 of :func:`canonical_plan_json` (UTF-8)."""
    return hashlib.sha256(canonical_plan_json(plan).encode("utf-8")).hexdigest()


def compile_options(method: str, tubes: str) -> dict[str, Any]:
    """Return every option that shapes an artifact, as recorded in ``compile_options``.

    Args:
        method: ``--method``: ``"exact"`` or ``"lp"``.
        tubes: ``--tubes``: ``"stepwise"`` or ``"constant"``.

    Returns:
        ``{"method": ..., "tubes": ..., "limits": {...}}``; the limits are the compiler's
        constants that change sections or refuse plans (read when called): the fan-out
        budget, the steps one tube may span, the network ↔ dynamics rounds, and the
        stepwise sections' simplification (tolerance and most vertices).
    """
    from chekhov_compile.flowtubes import controllability, stepwise
    from chekhov_compile.flowtubes import tubes as tube_module

    return {
        "method": method,
        "tubes": tubes,
        "limits": {
            "max_fanout_sections": controllability.MAX_FANOUT_SECTIONS,
            "max_steps_per_activity": tube_module.MAX_STEPS_PER_ACTIVITY,
            "max_controllability_rounds": tube_module.MAX_CONTROLLABILITY_ROUNDS,
            "stepwise_tolerance": stepwise.DEFAULT_TOLERANCE,
            "stepwise_max_vertices": stepwise.MAX_VERTICES,
        },
    }


def options_json(method: str, tubes: str) -> str:
    """Return :func:`compile_options` as canonical JSON (the attribute's text)."""
    return json.dumps(compile_options(method, tubes), sort_keys=True, separators=(",", ":"))
