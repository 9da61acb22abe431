"""Exceptions of the Chekhov compiler: one base class, one line of docstring each."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from chekhov_compile.stn import ContingentLink, TemporalConstraint


class CompileError(Exception):
    """Base class of every error raised by ``chekhov_compile``."""


@dataclass(frozen=True)
class PlanIssue:
    """One problem found in a plan file, with where it is.

    Attributes:
        path: dotted field path, e.g. ``activities[0].goal``.
        message: what was expected and what was found.
        line: 1-based line of the offending YAML node (None when unknown).
        column: 1-based column of the offending YAML node (None when unknown).
    """

    path: str
    message: str
    line: int | None = None
    column: int | None = None

    def format(self, source: str) -> str:
        """Return ``source:line:col: path: message`` (position parts omitted when unknown)."""
        where = source
        if self.line is not None:
            where += f":{self.line}"
            if self.column is not None:
                where += f":{self.column}"
        return f"{where}: {self.path}: {self.message}" if self.path else f"{where}: {self.message}"


@dataclass
class PlanError(CompileError):
    """A plan file could not be read or is not a valid qualitative state plan."""

    source: str
    issues: list[PlanIssue] = field(default_factory=list)

    def __str__(self) -> str:
        return "\n".join(issue.format(self.source) for issue in self.issues)


class YamlLoadError(CompileError):
    """The text is not a YAML document we can read; carries the issue to report."""

    def __init__(self, issue: PlanIssue) -> None:
        super().__init__(issue.message)
        self.issue = issue


class InconsistentPlanError(CompileError):
    """The plan's temporal constraints contradict each other (a negative cycle)."""


class DynamicsError(CompileError):
    """The plant's dynamics cannot meet the plan (no feasible duration or flow tube)."""


class NegativeCycleError(InconsistentPlanError):
    """The plan's temporal constraints form a negative cycle, kept in ``cycle``.

    Attributes:
        cycle: the constraints forming the cycle, in cycle order, each with the bound it
            contributes (``"upper"``: its ``hi``, ``"lower"``: its ``lo``).
        excess_ticks: by how much the bounds contradict each other [ticks].
        excess_seconds: the same [s].
    """

    def __init__(
        self,
        message: str,
        cycle: list[tuple[TemporalConstraint, str]],
        excess_ticks: int,
        excess_seconds: float,
    ) -> None:
        super().__init__(message)
        self.cycle = cycle
        self.excess_ticks = excess_ticks
        self.excess_seconds = excess_seconds


class NotControllableError(CompileError):
    """The plan is not dynamically controllable: a semi-reducible negative cycle, kept in ``cycle``.

    Attributes:
        cycle: the plan's own constraints and contingent links along the cycle, in cycle
            order (one may occur more than once), each with the bound it contributes: a
            requirement's ``"upper"`` (its ``hi``) or ``"lower"`` (its ``lo``), a contingent
            link's ``"lower"`` (its shortest duration) or ``"upper"`` (its longest).
        excess_ticks: by how much the cycle is negative [ticks].
        excess_seconds: the same [s].
    """

    def __init__(
        self,
        message: str,
        cycle: list[tuple[TemporalConstraint | ContingentLink, str]],
        excess_ticks: int,
        excess_seconds: float,
    ) -> None:
        super().__init__(message)
        self.cycle = cycle
        self.excess_ticks = excess_ticks
        self.excess_seconds = excess_seconds


class UncontrollableActivityError(DynamicsError):
    """No duration in an activity's window brings its start region into its goal.

    Attributes:
        activity: the activity's name.
        requested: the duration window the plan allows, ``(lo, hi)`` [s].
        allowed: the durations the dynamics allow, ``(first, last)`` [s], or None.
    """

    def __init__(
        self,
        message: str,
        activity: str,
        requested: tuple[float, float],
        allowed: tuple[float, float] | None,
    ) -> None:
        super().__init__(message)
        self.activity = activity
        self.requested = requested
        self.allowed = allowed


class FanOutError(DynamicsError):
    """A chain of activities needs more flow-tube cross sections than the fan-out budget.

    Attributes:
        activity: the activity whose tubes would exceed the budget.
        needed: cross sections the chain would need up to that activity.
        budget: the budget (``controllability.MAX_FANOUT_SECTIONS`` by default).
    """

    def __init__(self, message: str, activity: str, needed: int, budget: int) -> None:
        super().__init__(message)
        self.activity = activity
        self.needed = needed
        self.budget = budget


class UnboundedActivityError(DynamicsError):
    """An activity has no finite latest finish, so its flow tube has no horizon."""


class ArtifactWriteError(CompileError):
    """The output file could not be written (the previous file, if any, is untouched)."""


class ArtifactCheckError(CompileError):
    """A compiled plan failed one of the artifact checks."""
