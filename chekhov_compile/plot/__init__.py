"""``qsp-compile plot``: draw the flow tubes of a compiled plan (the paper's Figs. 10, 11).

A flow tube is a sequence of cross sections in the (y, y') phase plane, one per remaining
time k·Δ. :func:`plot_tube` draws one tube, either as sections overlaid in the plane
(view ``"phase"``) or stacked along a remaining-time axis (view ``"3d"``);
:func:`plot_initial_sections` draws the sections an activity may start in, one per
successor duration (fan-out) or per allowed duration (one tube), next to the region the
activity starts from. Both write a file; :func:`draw_tube` and
:func:`draw_initial_sections` return the matplotlib ``Figure`` instead, to inspect.

The sections of a stable system grow exponentially with the remaining time (Φ(d)⁻¹ expands
like e^{|λ| d}), so no linear view shows a whole tube. The phase and 3-D views therefore
draw the remaining times from 0 up to where a section is ``_ZOOM`` times the goal/start
extent, and say so in the title. The initial-sections figure pairs an overview with a
zoom on the start region, where Theorem 1's containment is decided, and a chart of the
total durations whose start section contains the start region, per tube.

The package, by job: :mod:`.common` (names, sizes, regions, files), :mod:`.tube` (one
tube in the phase plane; ``compare=True`` overlays the other tube kind), :mod:`.view3d`
(the tube over its remaining time), :mod:`.initial` (the start sections) and
:mod:`.examples` (the figures of ``docs/img/``).
"""

from chekhov_compile.plot.common import SUFFIXES, VIEWS
from chekhov_compile.plot.examples import render_examples
from chekhov_compile.plot.initial import draw_initial_sections, plot_initial_sections
from chekhov_compile.plot.tube import draw_tube, plot_tube

__all__ = [
    "SUFFIXES",
    "VIEWS",
    "draw_initial_sections",
    "draw_tube",
    "plot_initial_sections",
    "plot_tube",
    "render_examples",
]
