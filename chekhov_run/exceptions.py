"""Exceptions of the Chekhov runtime: one base class, one line of docstring each."""

from __future__ import annotations


class ChekhovRunError(Exception):
    """Base class of every error raised by ``chekhov_run``."""


class ArtifactError(ChekhovRunError):
    """A qualitative control plan file is missing, truncated, foreign or of another version."""


class PlantError(ChekhovRunError):
    """A plant (ideal or MuJoCo) was driven outside what it supports."""


class ScheduleError(ChekhovRunError):
    """An event was executed twice, outside its window, or before an event it must follow."""


class DispatchError(ChekhovRunError):
    """A plan cannot be dispatched on a plant (missing channels, bad options)."""


class CampaignError(ChekhovRunError):
    """A campaign's options, its results file or its cluster are unusable."""


class SolverError(ChekhovRunError):
    """A setpoint QP's solver raised, or returned a non-finite point, instead of an answer."""

    def __init__(self, message: str, solver: str) -> None:
        super().__init__(message)
        self.solver = solver


class RobotDescriptionError(PlantError):
    """A robot description file is unreadable, invalid, or names what its model lacks."""

    def __init__(self, source: str, issues: list[tuple[str, int | None, str]]) -> None:
        self.source = source
        self.issues = issues  # (key, line, message) per problem
        super().__init__(
            "\n".join(
                f"{source}{'' if line is None else f':{line}'}: {key + ': ' if key else ''}{text}"
                for key, line, text in issues
            )
        )
