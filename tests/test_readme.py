"""The README's examples run as written: its Python block and its console commands."""

from __future__ import annotations

import ast
import math
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```$", re.MULTILINE | re.DOTALL)
#: Where the README's ``.venv/bin/...`` commands are installed in the venv running the tests.
BIN = Path(sys.executable).parent


def blocks(language: str) -> list[str]:
    return [body for lang, body in BLOCK.findall(README) if lang == language]


def commands(block: str) -> list[list[str]]:
    """Return the ``$ ...`` lines of a console block, split as the shell would."""
    return [shlex.split(line[2:], comments=True) for line in block.splitlines() if line[:2] == "$ "]


def on_the_biped(command: list[str]) -> bool:
    return "--plant" in command and command[command.index("--plant") + 1] == "biped"


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """A folder laid out as the README assumes after ``make demo``: ``plans/`` and ``build/``."""
    shutil.copytree(ROOT / "plans", tmp_path / "plans")
    (tmp_path / "build").mkdir()
    return tmp_path


def run(command: list[str], cwd: Path, env: dict[str, str] | None = None) -> None:
    program = command[0].removeprefix(".venv/bin/")
    assert (BIN / program).is_file(), f"README command {program} is not installed in {BIN}"
    done = subprocess.run(
        [str(BIN / program), *command[1:]],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, f"$ {shlex.join(command)}\n{done.stdout}{done.stderr}"


def test_the_readme_has_the_examples_this_test_runs() -> None:
    assert len(blocks("python")) == 1
    assert len(blocks("console")) == 2
    assert any(on_the_biped(c) for c in console_commands())
    assert any(is_compile(c) for c in console_commands())


def console_commands() -> list[list[str]]:
    """Return the console blocks' commands in README order (a later one uses earlier files)."""
    return [command for block in blocks("console") for command in commands(block)]


def is_compile(command: list[str]) -> bool:
    return command[0].endswith("qsp-compile") and command[1].endswith(".yaml")


@pytest.mark.slow  # ten processes, ~8 s
def test_console_commands_exit_0(workdir: Path) -> None:
    # The commands on the biped are left to the test below.
    for command in console_commands():
        if not on_the_biped(command):
            run(command, workdir)


@pytest.mark.slow
@pytest.mark.render
def test_console_commands_on_the_biped_exit_0(workdir: Path) -> None:
    from chekhov_run.plants.biped.render import find_backend

    backend = find_backend()
    if backend is None:
        pytest.skip("no OpenGL backend (EGL or OSMesa) renders here; run `make gl`")
    env = dict(os.environ, MUJOCO_GL=backend)  # MuJoCo reads it when it is imported
    ran = 0
    for command in console_commands():
        if is_compile(command) or on_the_biped(command):  # the artifacts first, in order
            run(command, workdir, env)
            ran += on_the_biped(command)
    assert ran > 0


def _claimed(comment: str) -> object:
    """Return the longest Python literal the comment starts with (``...`` allowed), or None."""
    for end in range(len(comment), 0, -1):
        try:
            return ast.literal_eval(comment[:end].strip())
        except (ValueError, SyntaxError):
            continue
    return None


def _same(value: object, claimed: object) -> bool:
    """Whether ``value`` is what the README claims, numbers to 1e-9."""
    if isinstance(claimed, list | tuple):
        return (
            isinstance(value, list | tuple)
            and len(value) == len(claimed)
            and all(_same(v, c) for v, c in zip(value, claimed, strict=True))
        )
    if isinstance(claimed, int | float) and not isinstance(claimed, bool):
        return isinstance(value, int | float) and math.isclose(value, claimed, abs_tol=1e-9)
    return value == claimed


def test_python_example_runs_and_prints_what_its_comments_say(
    sway_artifact_path: Path, workdir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shutil.copy(sway_artifact_path, workdir / "build" / "sway.qcp.h5")
    monkeypatch.chdir(workdir)
    namespace: dict[str, object] = {}
    checked = 0
    for line in blocks("python")[0].splitlines():
        code, _, comment = line.partition("  #")
        tree = ast.parse(code)
        if len(tree.body) == 1 and isinstance(tree.body[0], ast.Expr):
            value = eval(code, namespace)
            claimed = _claimed(comment)
            # Only the comments that give the value itself (a list or a tuple), not a shape.
            if isinstance(claimed, list | tuple) and isinstance(value, list | tuple):
                if claimed and claimed[-1] is Ellipsis:
                    claimed, value = claimed[:-1], value[: len(claimed) - 1]
                assert _same(list(value), list(claimed)), f"{line}\n  but it is {value!r}"
                checked += 1
        else:
            exec(compile(tree, "README.md", "exec"), namespace)
    assert checked >= 4
