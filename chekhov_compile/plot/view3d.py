"""The flow tube of one activity stacked along its remaining time (3-D view)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, cast

import numpy as np

from chekhov_compile.plot.common import (
    _CMAP,
    _GOAL_COLOUR,
    _START_COLOUR,
    Overlay,
    _extent,
    _padded,
)
from chekhov_run.io.artifact import ActivityPlan

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.figure import Figure


def _draw_3d(
    fig: Figure,
    a: ActivityPlan,
    tube: int,
    steps: Sequence[int],
    start: tuple[np.ndarray, str] | None,
    overlay: Overlay | None = None,
) -> None:
    """Draw the sections of ``tube`` at ``steps`` stacked over remaining time on ``fig``."""
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d import Axes3D
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ax = cast(Axes3D, fig.add_subplot(projection="3d"))
    cmap = plt.get_cmap(_CMAP)
    d_max = max(float(a.durations[steps[-1]]), a.control_period)
    norm = Normalize(0.0, d_max)
    # Remaining time on the horizontal axis, as the paper draws a tube along time.
    verts, faces, edges = [], [], []
    for k in steps:
        d = float(a.durations[k])
        section = a.section(tube, k)  # (m, 2)
        verts.append(np.column_stack([np.full(len(section), d), section]))
        colour = cmap(norm(d))
        faces.append((*colour[:3], 0.18))
        edges.append(colour)
    ax.add_collection3d(Poly3DCollection(verts, facecolors=faces, edgecolors=edges))
    goal = np.column_stack([np.zeros(len(a.goal)), a.goal])
    ax.add_collection3d(
        Poly3DCollection(
            [goal], facecolors=_GOAL_COLOUR, edgecolors=_GOAL_COLOUR, alpha=0.6, linewidths=1.5
        )
    )
    handles: list[Artist] = [Patch(facecolor=_GOAL_COLOUR, alpha=0.6, label="goal region (at 0 s)")]
    if start is not None and a.allowed.any():
        # The start region matters at the total durations the dynamics allow; draw it at
        # the shortest one when that lies in the drawn range.
        d_start = float(a.durations[np.flatnonzero(a.allowed)[0]])
        if d_start <= d_max:
            region = np.column_stack([np.full(len(start[0]), d_start), start[0]])
            ax.add_collection3d(
                Poly3DCollection([region], facecolors=_START_COLOUR, edgecolors="black")
            )
            handles.append(Patch(facecolor=_START_COLOUR, label=f"{start[1]} (at {d_start:g} s)"))
    drawn = [a.section(tube, k) for k in steps]
    if overlay is not None and overlay.polygons:
        from matplotlib.lines import Line2D

        outlines = Poly3DCollection(
            [
                np.column_stack([np.full(len(p), float(a.durations[k])), p])
                for k, p in overlay.polygons.items()
            ],
            facecolors="none",
            edgecolors=[cmap(norm(float(a.durations[k]))) for k in overlay.polygons],
            linestyles="--",
        )
        outlines.set_gid("compare")
        ax.add_collection3d(outlines)
        handles.append(Line2D([], [], color="black", linestyle="--", label=overlay.label))
        drawn += list(overlay.polygons.values())
    lo, hi = _padded(*_extent(drawn + [a.goal]))
    ax.set_xlim(d_max, 0.0)
    ax.set_ylim(lo[0], hi[0])
    ax.set_zlim(lo[1], hi[1])
    ax.set_xlabel("remaining time [s]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("y' [m/s]")
    ax.view_init(elev=20.0, azim=-60.0)
    ax.legend(handles=handles, loc="upper left", fontsize="small")
    fig.colorbar(
        ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="remaining time [s]", shrink=0.7
    )
