"""Shared fixtures: the plans in ``plans/``, each compiled once per test session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import CompiledPlan, compile_file
from chekhov_run import load
from chekhov_run.io.artifact import QualitativeControlPlan

PLANS = Path(__file__).resolve().parent.parent / "plans"

# Menagerie robots come from the shared checkout beside the project (no network at test
# time), as `make test` and CI set it; mujoco-menagerie reads MENAGERIE_ROOT.
os.environ.setdefault(
    "MENAGERIE_ROOT", str(Path(__file__).resolve().parent.parent.parent / "shared" / "menagerie")
)


def require_menagerie(name: str) -> Path:
    """Return the Menagerie folder of robot ``name``; skip without it, but fail under CI.

    A test that needs a Menagerie robot must not pass silently on CI because the checkout
    is missing: under ``CI=true`` its absence is a failure.
    """
    folder = Path(os.environ["MENAGERIE_ROOT"]) / name
    if not folder.is_dir():
        message = f"Menagerie robot {name!r} not found under MENAGERIE_ROOT={folder.parent}"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(message + " (CI=true: a robot test never skips there)")
        pytest.skip(message)
    return folder


class CompiledPlans:
    """The shipped plans, compiled, written and loaded at most once each, on first use.

    Everything here is shared by the whole session: a test that changes an artifact copies
    it first (``shutil.copy(compiled_plans.artifact(name), tmp_path)``).
    """

    def __init__(self, out: Path, tubes: str = "stepwise") -> None:
        self._out = out
        self.tubes = tubes
        self._compiled: dict[str, CompiledPlan] = {}
        self._loaded: dict[str, QualitativeControlPlan] = {}

    def compiled(self, name: str) -> CompiledPlan:
        """Return ``plans/<name>.yaml`` compiled (the compiler's result, before writing)."""
        if name not in self._compiled:
            self._compiled[name] = compile_file(PLANS / f"{name}.yaml", tubes=self.tubes)
        return self._compiled[name]

    def artifact(self, name: str) -> Path:
        """Return the path of the artifact of ``plans/<name>.yaml`` (do not change it)."""
        path = self._out / f"{name}.qcp.h5"
        if not path.exists():
            write_artifact(path, self.compiled(name))
        return path

    def load(self, name: str) -> QualitativeControlPlan:
        """Return the artifact of ``plans/<name>.yaml`` as the runtime loads it."""
        if name not in self._loaded:
            self._loaded[name] = load(self.artifact(name))
        return self._loaded[name]


@pytest.fixture(scope="session")
def compiled_plans(tmp_path_factory: pytest.TempPathFactory) -> CompiledPlans:
    return CompiledPlans(tmp_path_factory.mktemp("plans"))


@pytest.fixture(scope="session")
def constant_plans(tmp_path_factory: pytest.TempPathFactory) -> CompiledPlans:
    """The shipped plans compiled with the paper's constant sections (``tubes="constant"``)."""
    return CompiledPlans(tmp_path_factory.mktemp("constant-plans"), tubes="constant")


@pytest.fixture(scope="session")
def sway_artifact_path(compiled_plans: CompiledPlans) -> Path:
    """The sway plan's artifact, shared by the session: copy it before changing it."""
    return compiled_plans.artifact("sway")


@pytest.fixture(scope="session")
def sway_qcp(compiled_plans: CompiledPlans) -> QualitativeControlPlan:
    return compiled_plans.load("sway")


@pytest.fixture(scope="session")
def menagerie_t1() -> Path:
    """The Booster T1's Menagerie folder (a failure under ``CI=true`` when it is missing)."""
    return require_menagerie("booster_t1")
