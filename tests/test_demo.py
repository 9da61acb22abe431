"""Tests of ``make demo``'s plan finding: it works from an installed package too."""

from __future__ import annotations

from pathlib import Path

import pytest

from chekhov_compile.demo import find_plans, main

HOW = "pass --plans DIR (a folder of *.yaml plans, such as a clone's plans/)"


def test_plans_default_to_the_current_folders_plans(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "plans").mkdir()
    (tmp_path / "plans" / "a.yaml").write_text("name: a\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert find_plans() == Path("plans")
    assert find_plans(tmp_path / "plans") == tmp_path / "plans"


def test_missing_plans_folder_says_how_to_pass_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FileNotFoundError) as raised:
        find_plans()
    assert str(raised.value) == (
        f"no plans folder: plans/ in {tmp_path} does not exist; run from the top of the "
        f"repository or {HOW}"
    )
    assert main([str(tmp_path / "build")]) == 1
    assert capsys.readouterr().err == f"demo: {raised.value}\n"
    assert not (tmp_path / "build").exists()


def test_plans_folder_without_plans_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError) as raised:
        find_plans(tmp_path)
    assert str(raised.value) == f"no plans: {tmp_path} holds no *.yaml file; {HOW}"
