"""A scripted world for a plant: contingent events that happen, and are predicted, on cue.

The dispatcher never schedules a contingent event; the plant reports it (an
:class:`~chekhov_run.plants.base.ObservedEvent` of kind ``contingent``) and, when the plan
says it is observed early, predicts it (kind ``prediction``). A plant without a physical
cause for them (the ideal plant; a biped without a ball) plays a script instead:
:class:`ContingentScript` per event, run by :class:`ScriptedWorld`, which the plant calls
from ``event_fired`` and ``advance``.

Times of a script are relative to the time its ``after`` event fired (the contingent
link's activation: "the ball arrives 1.7 s after its launch"), or absolute plant times
when ``after`` is None. :func:`chekhov_run.dispatch.contingency.scripts_for` fills ``after`` from a
compiled plan's links; :func:`parse_arrival` reads ``qcp-run run --arrive EVENT:SECONDS``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from chekhov_run.exceptions import DispatchError, PlantError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.base import ObservedEvent

__all__ = ["ContingentScript", "ScriptedWorld", "arrivals_of", "parse_arrival", "scripts_for"]

EPS = 1e-9  # [s] a cue within this of the end of an advance belongs to it (float clock)


@dataclass(frozen=True)
class ContingentScript:
    """When the world makes one contingent event happen, and what the plant predicts of it.

    Attributes:
        arrival: when the event happens [s]: after ``after`` fired, or absolute.
        after: the event the times count from (the link's activation), or None: absolute.
        predict_from: from this time on [s] (same reference as ``arrival``) the plant
            reports a prediction at the end of every advance until the event happens;
            None: never predicted.
        accuracy: the accuracy the predictions claim [s] (their worst error).
        error: how wrong the predictions are: predicted − actual arrival [s].
    """

    arrival: float  # [s]
    after: str | None = None
    predict_from: float | None = None  # [s]
    accuracy: float = 0.0  # [s]
    error: float = 0.0  # [s]

    def __post_init__(self) -> None:
        values = [self.arrival, self.accuracy, self.error]
        if self.predict_from is not None:
            values.append(self.predict_from)
        if not all(math.isfinite(v) for v in values) or self.accuracy < 0.0:
            raise PlantError(
                f"a contingent script needs finite times [s] and an accuracy >= 0; got "
                f"arrival {self.arrival}, predict_from {self.predict_from}, accuracy "
                f"{self.accuracy}, error {self.error}"
            )


class ScriptedWorld:
    """Plays :class:`ContingentScript` s: reports each event and its predictions on cue.

    Args:
        scripts: the script of each contingent event, by the plan's event name.
    """

    def __init__(self, scripts: Mapping[str, ContingentScript]) -> None:
        self.scripts = dict(scripts)
        self._fired: dict[str, float] = {}  # plan event -> when it fired [s]
        self._done: set[str] = set()

    def event_fired(self, event: str, time: float) -> None:
        """Record that the dispatcher fired ``event`` at ``time`` [s]."""
        self._fired.setdefault(event, float(time))

    def _reference(self, script: ContingentScript) -> float | None:
        """The time the script's times count from [s], None while ``after`` has not fired."""
        if script.after is None:
            return 0.0
        return self._fired.get(script.after)

    def observe(self, start: float, end: float) -> list[ObservedEvent]:
        """Return what happens in ``(start, end]`` [s]: arrivals, then predictions at ``end``.

        An event due in the interval is reported at its own time; a prediction is
        reported, made at ``end``, while the event is still to come and ``end`` has
        reached the script's ``predict_from``.
        """
        out: list[ObservedEvent] = []
        for name, s in self.scripts.items():
            ref = self._reference(s)
            if ref is None or name in self._done:
                continue
            at = ref + s.arrival
            if at <= end + EPS:
                self._done.add(name)
                self._fired.setdefault(name, at)  # a chain: the next link counts from it
                out.append(ObservedEvent("contingent", at, name, f"{name} at {at:.6g} s"))
            elif s.predict_from is not None and end + EPS >= ref + s.predict_from:
                predicted = at + s.error
                out.append(
                    ObservedEvent(
                        "prediction",
                        end,
                        name,
                        f"{name} predicted at {predicted:.6g} s ± {s.accuracy:.3g} s",
                        predicted=predicted,
                        accuracy=s.accuracy,
                    )
                )
        return out


def scripts_for(
    qcp: QualitativeControlPlan,
    arrivals: Mapping[str, float],
    *,
    predict_from: float | None = None,
    accuracy: float | None = None,
    error: float = 0.0,
) -> dict[str, ContingentScript]:
    """Return scripts for a plan's contingent events, timed from their links' activations.

    Args:
        qcp: the compiled plan.
        arrivals: per contingent event, its duration after its link's ``from_event`` [s];
            an event left out arrives in the middle of its link's window.
        predict_from: when predictions start after the activation [s]; default: from the
            activation on for a link the plan observes early, never for the others.
        accuracy: the predictions' claimed accuracy [s]; default: the plan's.
        error: predicted − actual arrival [s].

    Returns:
        ``{event: ContingentScript}`` for :class:`~chekhov_run.plants.ideal.IdealPlant`.

    Raises:
        DispatchError: an event of ``arrivals`` is not a contingent event of the plan.
    """
    links = {link.to_event: link for link in qcp.contingent}
    unknown = [e for e in arrivals if e not in links]
    if unknown:
        available = ", ".join(links) or "none"
        raise DispatchError(
            f"{', '.join(unknown)}: not a contingent event of plan {qcp.plan_name!r}; its "
            f"contingent events: {available}"
        )
    scripts = {}
    for event, link in links.items():
        observed = link.prediction is not None
        start = predict_from if predict_from is not None else (0.0 if observed else None)
        scripts[event] = ContingentScript(
            arrival=float(arrivals.get(event, (link.lo + link.hi) / 2)),
            after=link.from_event,
            predict_from=start,
            accuracy=float(
                accuracy if accuracy is not None else (link.accuracy if observed else 0.0)
            ),
            error=float(error),
        )
    return scripts


def parse_arrival(spec: str) -> tuple[str, float]:
    """Parse ``EVENT:SECONDS`` (``ball_arrives:1.7``: 1.7 s after its link's activation).

    Raises:
        DispatchError: not of that form, or the time is not a finite number.
    """
    event, sep, value = spec.rpartition(":")
    try:
        seconds = float(value)
    except ValueError:
        seconds = math.nan
    if not sep or not event or not math.isfinite(seconds):
        raise DispatchError(
            f"--arrive {spec!r}: expected EVENT:SECONDS, e.g. ball_arrives:1.7 (seconds after "
            "the event that starts its contingent link)"
        )
    return event, seconds


def arrivals_of(specs: Sequence[str]) -> dict[str, float]:
    """Return the arrivals of several ``EVENT:SECONDS`` specs (:func:`parse_arrival`)."""
    return dict(parse_arrival(s) for s in specs)
