"""Chekhov runtime: the artifact reader, SISO math, dispatcher and plants."""

from chekhov_run.exceptions import ArtifactError, ChekhovRunError
from chekhov_run.io.artifact import QualitativeControlPlan, load

__all__ = ["ArtifactError", "ChekhovRunError", "QualitativeControlPlan", "load"]
