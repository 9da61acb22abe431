"""The footholds of a plan file: where each step may land, as a region around its point.

A step's landing ``k`` is ``p_k = p_k^nom + Δ_k`` with ``Δ_k = δ_1 + … + δ_k`` and each
offset ``δ_k`` in its region ``R_k`` (a box of offsets [m] containing 0), relative to where
the landing before it actually was (``docs/walking.md``, "Foothold regions"). The table
``footholds/`` holds one row per landing; the activity table says which activities run in
which landing's frame (``ActivityPlan.foothold``) and whose goal a region widened
(``ActivityPlan.region_of``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from chekhov_run.exceptions import ArtifactError
from chekhov_run.io import layout
from chekhov_run.io.activities import ActivityPlan

if TYPE_CHECKING:
    import h5py

__all__ = ["AXES", "Foothold", "read_footholds"]

#: The position axes an activity may move along with a landing, by index.
AXES = ("x", "y")


@dataclass(frozen=True)
class Foothold:
    """One landing whose place the dispatcher chooses inside a region.

    Attributes:
        name: its name (``foothold_3``).
        landing: the event at which the swing foot is down (``touchdown_3``).
        region: ``((x_lo, x_hi), (y_lo, y_hi))`` [m]: the offsets δ the landing may take
            from its nominal point (moved by the landings before it), as compiled.
        region_asked: the same, as the plan asked (wider when the compiler shrank it).
        nominal: ``(x, y)`` [m] the nominal landing point of the sole centre (NaN on an
            axis no swing of it moves along).
        swing: the swing activities whose goal is the landing.
        note: what the compiler shrank and why ("" for nothing).
    """

    name: str
    landing: str
    region: tuple[tuple[float, float], tuple[float, float]]
    region_asked: tuple[tuple[float, float], tuple[float, float]]
    nominal: tuple[float, float]
    swing: tuple[str, ...]
    note: str = ""

    def bounds(self, axis: int) -> tuple[float, float]:
        """Return ``(lo, hi)`` [m] of the region along ``axis`` (0: x, 1: y)."""
        return self.region[axis]


def _box(array: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
    return (float(array[0, 0]), float(array[0, 1])), (float(array[1, 0]), float(array[1, 1]))


def read_footholds(
    path: Path,
    f: h5py.File,
    verified: Mapping[str, np.ndarray],
    events: list[str],
    activities: Mapping[str, ActivityPlan],
) -> tuple[Foothold, ...]:
    """Read and check ``footholds/`` against the events and the activity table.

    A file without the group (written before foothold regions) has no footholds.

    Raises:
        ArtifactError: a column missing or of the wrong shape, a region not containing 0
            or not finite, an unknown landing event or swing activity, an activity whose
            frame or widened goal names a foothold the table does not have (named).
    """

    def damaged(what: str) -> ArtifactError:
        return ArtifactError(f"{path}: damaged plan file: {layout.FOOTHOLDS}: {what}")

    def texts(name: str) -> list[str]:
        found = verified.get(name)
        if found is None:
            return [str(v) for v in f[name].asstr()[:]]
        return [bytes(v).decode() for v in found.tolist()]

    def floats(name: str) -> np.ndarray:
        found = verified.get(name)
        return np.asarray(f[name] if found is None else found, dtype=np.float64)

    footholds: tuple[Foothold, ...] = ()
    if layout.FOOTHOLDS in f:
        try:
            names, landings = texts(layout.FOOTHOLD_NAME), texts(layout.FOOTHOLD_LANDING)
            swings, notes = texts(layout.FOOTHOLD_SWING), texts(layout.FOOTHOLD_NOTE)
            region, asked = floats(layout.FOOTHOLD_REGION), floats(layout.FOOTHOLD_REGION_ASKED)
            nominal = floats(layout.FOOTHOLD_NOMINAL)
        except (KeyError, OSError, ValueError, TypeError) as exc:
            raise damaged(f"incomplete: {exc}") from exc
        n = len(names)
        if (
            {len(landings), len(swings), len(notes)} != {n}
            or region.shape != (n, 2, 2)
            or asked.shape != (n, 2, 2)
            or nominal.shape != (n, 2)
        ):
            raise damaged(f"columns of unequal length or shape for {n} footholds")
        rows = []
        for k in range(n):
            where = f"{names[k]!r} (row {k})"
            # The nominal point may be NaN on an axis no swing moves along (a plan of
            # one forward swing): the runtime measures landings from the swings' goals.
            if not np.isfinite(region[k]).all() or np.isinf(nominal[k]).any():
                raise damaged(f"{where}: its region or nominal point is not finite")
            if np.any(region[k, :, 0] > 0.0) or np.any(region[k, :, 1] < 0.0):
                raise damaged(f"{where}: its region {region[k].tolist()} does not contain 0")
            if landings[k] not in events:
                raise damaged(f"{where}: its landing event {landings[k]!r} is not an event")
            swing = tuple(s for s in swings[k].split(",") if s)
            unknown = [s for s in swing if s not in activities]
            if unknown:
                raise damaged(f"{where}: its swing names unknown activities {unknown}")
            late = [s for s in swing if activities[s].finish != landings[k]]
            if late:
                raise damaged(f"{where}: its swing activities {late} do not finish at its landing")
            rows.append(
                Foothold(
                    name=names[k],
                    landing=landings[k],
                    region=_box(region[k]),
                    region_asked=_box(asked[k]),
                    nominal=(float(nominal[k, 0]), float(nominal[k, 1])),
                    swing=swing,
                    note=notes[k],
                )
            )
        footholds = tuple(rows)
    for a in activities.values():
        for column, value in (
            (layout.ACT_FOOTHOLD, a.foothold),
            (layout.ACT_REGION_OF, a.region_of),
        ):
            if value >= len(footholds):
                raise damaged(
                    f"activity {a.name!r}: {column} is {value}, but the plan has "
                    f"{len(footholds)} footholds"
                )
        if a.region_of >= 0 and a.finish != footholds[a.region_of].landing:
            raise damaged(
                f"activity {a.name!r}: its goal is widened by {footholds[a.region_of].name}'s "
                f"region but it finishes at {a.finish}, not at the landing "
                f"{footholds[a.region_of].landing}"
            )
    return footholds
