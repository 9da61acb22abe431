"""Chekhov runtime: the artifact reader, SISO math, dispatcher and plants."""

from chekhov_run.artifact import QualitativeControlPlan, load
from chekhov_run.exceptions import ArtifactError, ChekhovRunError

__all__ = ["ArtifactError", "ChekhovRunError", "QualitativeControlPlan", "load"]
