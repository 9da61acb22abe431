from __future__ import annotations

import hashlib
import os
import shutil
import stat
import sys
from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import CompiledPlans
from typer.testing import CliRunner

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file
from chekhov_compile.exceptions import ArtifactWriteError
from chekhov_run import ArtifactError, load
from chekhov_run.cli import app as run_app
from chekhov_run.io import layout

PLANS = Path(__file__).resolve().parent.parent / "plans"


@pytest.fixture
def sway_artifact(sway_artifact_path: Path, tmp_path: Path) -> Path:
    """A copy of the session's sway artifact that the test may change."""
    return Path(shutil.copy(sway_artifact_path, tmp_path / "sway.qcp.h5"))


@pytest.fixture
def constant_sway(constant_plans: CompiledPlans, tmp_path: Path) -> Path:
    """A copy of the sway artifact with the paper's constant sections."""
    return Path(shutil.copy(constant_plans.artifact("sway"), tmp_path / "constant.qcp.h5"))


def test_sway_round_trip_matches_hand_computed_windows(constant_sway: Path) -> None:
    qcp = load(constant_sway)
    assert qcp.tube_kind == "constant"
    assert qcp.events == ["start", "shifted", "finish"]
    assert qcp.plan_name == "sway"
    assert qcp.control_period == pytest.approx(0.01)
    # The plan allows start -> shifted in [0.5, 1.2] s; from its init region the CM cannot
    # reach the goal in under 0.7 s. shift_back alone needs 0.88 s, but after a fast
    # shift_left it needs more: the compiler keeps shift_back >= 0.9 s and the sum of
    # both >= 1.69 s, so that every pair of durations left is controllable together.
    assert qcp.window("start", "shifted") == pytest.approx((0.7, 1.2))
    assert qcp.window("shifted", "finish") == pytest.approx((0.9, 2.3))
    assert qcp.window("start", "finish") == pytest.approx((1.69, 3.0))
    # Only the plan start's row of the network is stored; every event is 0 s from itself.
    assert qcp.from_start.shape == (3, 2)
    assert tuple(qcp.from_start[2]) == pytest.approx((1.69, 3.0))
    assert all(qcp.window(e, e) == (0.0, 0.0) for e in qcp.events)
    assert qcp.window("finish", "start") == pytest.approx((-3.0, -1.69))
    text = (PLANS / "sway.yaml").read_text()
    assert qcp.plan_text == text
    assert qcp.plan_sha256 == hashlib.sha256(text.encode()).hexdigest()
    assert all(isinstance(w, float) for _, _, w in qcp.dispatchable_edges)

    left, back = qcp.activities["shift_left"], qcp.activities["shift_back"]
    assert left.plan_window == pytest.approx((0.5, 1.2))
    assert back.plan_window == pytest.approx((0.3, 2.5))
    assert left.controllable_window == pytest.approx((0.7, 1.2))
    assert back.controllable_window == pytest.approx((0.9, 2.3))
    assert left.successor == "shift_back" and back.predecessor == "shift_left"
    assert left.n_steps == 120 and back.n_steps == 230
    # The goal of shift_back, 0 s before its finish, is its own goal.
    np.testing.assert_allclose(back.cross_section(0.0), back.goal)
    # shift_left fans out over shift_back's durations; each tube's goal lies in the goal box.
    assert left.n_tubes > 1
    section = left.cross_section(0.5, successor_duration=1.0)
    assert section.shape[1] == 2 and len(section) >= 3
    with pytest.raises(ValueError, match="give successor_duration"):
        left.cross_section(0.5)
    with pytest.raises(ValueError, match="not a multiple of the control period"):
        back.cross_section(0.005)


def test_compiling_twice_gives_identical_datasets(sway_artifact_path: Path, tmp_path: Path) -> None:
    again = write_artifact(tmp_path / "again.qcp.h5", compile_file(PLANS / "sway.yaml"))
    assert again.read_bytes() == sway_artifact_path.read_bytes()


def test_reader_does_not_import_the_compiler_or_pydantic(sway_artifact: Path) -> None:
    import subprocess

    code = (
        "import sys, chekhov_run; chekhov_run.load(sys.argv[1]); "
        "bad = [m for m in sys.modules if m.startswith(('pydantic', 'chekhov_compile'))]; "
        "assert not bad, bad"
    )
    result = subprocess.run(
        [sys.executable, "-c", code, str(sway_artifact)], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr


def test_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ArtifactError, match=r"nope\.qcp\.h5: no such file"):
        load(tmp_path / "nope.qcp.h5")


def test_truncated_file_is_a_clear_error(sway_artifact: Path, tmp_path: Path) -> None:
    data = sway_artifact.read_bytes()
    cut = tmp_path / "cut.qcp.h5"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ArtifactError) as info:
        load(cut)
    message = str(info.value)
    assert "cut.qcp.h5" in message
    assert "truncated or foreign" in message or "damaged" in message


def test_foreign_hdf5_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "foreign.h5"
    with h5py.File(path, "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(ArtifactError) as info:
        load(path)
    assert str(info.value) == (
        f"{path}: not a Chekhov qualitative control plan "
        "(attribute 'format' is None, expected 'chekhov-qcp')"
    )


def test_text_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "plan.yaml"
    path.write_text("name: not hdf5\n")
    with pytest.raises(ArtifactError, match="not a readable HDF5 file"):
        load(path)


@pytest.mark.parametrize(
    ("delta", "expected"),
    [(1, "is newer than this reader supports"), (-1, "is older than this reader supports")],
)
def test_other_format_versions_are_refused(sway_artifact: Path, delta: int, expected: str) -> None:
    with h5py.File(sway_artifact, "a") as f:
        f.attrs[layout.ATTR_FORMAT_VERSION] = layout.FORMAT_VERSION + delta
    with pytest.raises(ArtifactError, match=expected):
        load(sway_artifact)


def test_tampered_source_fails_the_hash(sway_artifact: Path) -> None:
    with h5py.File(sway_artifact, "a") as f:
        del f[layout.PLAN_SOURCE]
        f.create_dataset(layout.PLAN_SOURCE, data="name: other\n", dtype=h5py.string_dtype())
    with pytest.raises(ArtifactError, match="does not match its sha256"):
        load(sway_artifact)


def test_failed_write_leaves_the_existing_file_untouched(
    sway_artifact: Path, compiled_plans: CompiledPlans, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = sway_artifact.read_bytes()
    compiled = compiled_plans.compiled("sway")

    def explode(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    import chekhov_compile.artifact_writer as writer

    monkeypatch.setattr(writer, "_fill", explode)
    with pytest.raises(KeyboardInterrupt):
        write_artifact(sway_artifact, compiled)
    assert sway_artifact.read_bytes() == before
    assert sorted(p.name for p in sway_artifact.parent.iterdir()) == [sway_artifact.name]


def test_missing_output_folder_is_a_clear_error(
    compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    compiled = compiled_plans.compiled("sway")
    with pytest.raises(ArtifactWriteError, match="does not exist"):
        write_artifact(tmp_path / "no" / "such" / "out.qcp.h5", compiled)


def test_section_indices_out_of_range_are_refused(constant_sway: Path) -> None:
    left = load(constant_sway).activities["shift_left"]
    with pytest.raises(IndexError, match=r"no section for tube 0, step 150; it has 14 tube"):
        left.section(0, 150)
    with pytest.raises(IndexError, match="no section for tube 14, step 0"):
        left.section(14, 0)


def test_the_artifact_records_the_tube_kind_and_the_area_loss(
    sway_artifact: Path, constant_sway: Path
) -> None:
    stepwise, constant = load(sway_artifact), load(constant_sway)
    assert stepwise.format_version == layout.FORMAT_VERSION == 6
    assert (stepwise.tube_kind, constant.tube_kind) == ("stepwise", "constant")
    for name, a in stepwise.activities.items():
        c = constant.activities[name]
        assert a.tube_kind == "stepwise" and c.tube_kind == "constant"
        assert a.area_loss.shape == (a.n_tubes,) and np.all(a.area_loss >= 0.0)
        assert np.all(a.area_loss < 0.01)
        np.testing.assert_array_equal(c.area_loss, np.zeros(c.n_tubes))
        # Viable sections hold the constant ones: the windows only grow.
        assert a.controllable_window[0] <= c.controllable_window[0] + 1e-9
        assert a.controllable_window[1] >= c.controllable_window[1] - 1e-9
    # The stepwise sway: from its init region shift_left may take its whole plan window.
    assert stepwise.window("start", "shifted") == pytest.approx((0.5, 1.2))


def test_a_version_2_file_asks_to_recompile(sway_artifact: Path) -> None:
    with h5py.File(sway_artifact, "r+") as f:
        f.attrs[layout.ATTR_FORMAT_VERSION] = 2
        del f.attrs[layout.ATTR_TUBE_KIND]
    with pytest.raises(ArtifactError, match=r"format version 2 is older .* recompile the plan"):
        load(sway_artifact)


@pytest.fixture(params=[0o022, 0o027], ids=["umask 022", "umask 027"])
def umask(request: pytest.FixtureRequest) -> Iterator[int]:
    old = os.umask(request.param)
    yield request.param
    os.umask(old)


def test_written_files_get_the_mode_the_umask_gives(
    umask: int, sway_artifact_path: Path, tmp_path: Path
) -> None:
    # As open() would: 0644 under umask 022, 0640 under 027 (mkstemp alone gives 0600).
    expected = 0o666 & ~umask
    artifact = write_artifact(tmp_path / "sway.qcp.h5", compile_file(PLANS / "sway.yaml"))
    assert stat.S_IMODE(artifact.stat().st_mode) == expected
    log, report = tmp_path / "run.h5", tmp_path / "run.json"
    args = ["run", str(sway_artifact_path), "--plant", "ideal"]
    result = CliRunner().invoke(run_app, [*args, "--log", str(log), "--report", str(report)])
    assert result.exit_code == 0, result.output
    assert stat.S_IMODE(log.stat().st_mode) == stat.S_IMODE(report.stat().st_mode) == expected
    # A file being replaced keeps its own mode, as editors and cp do.
    artifact.chmod(0o600)
    write_artifact(artifact, compile_file(PLANS / "sway.yaml"))
    assert stat.S_IMODE(artifact.stat().st_mode) == 0o600
    assert not list(tmp_path.glob(".*.tmp"))


def test_activities_of_one_shape_get_its_sections_moved_by_their_shift(
    compiled_plans: CompiledPlans,
) -> None:
    # The ten-step walk repeats its steps: the compiler stores each distinct tube chain
    # once, and an activity's sections are its shape's moved by (shift, 0).
    path = compiled_plans.artifact("walk-10-steps")
    qcp = compiled_plans.load("walk-10-steps")
    activities = list(qcp.activities.values())
    with h5py.File(path, "r") as f:
        stored = {
            int(name): {key: f[layout.SHAPES][name][key][()] for key in f[layout.SHAPES][name]}
            for name in f[layout.SHAPES]
        }
    users: dict[int, list[str]] = {}
    for a in activities:
        users.setdefault(a.shape, []).append(a.name)
    assert sorted(users) == list(range(len(stored))) and len(stored) < len(activities)
    assert any(a.shift != 0.0 for a in activities)  # some shapes are used moved
    assert max(len(names) for names in users.values()) > 2
    moved_wrong = []
    for a in activities:
        shape = stored[a.shape]
        move = np.array([a.shift, 0.0])
        vertices, offsets = shape[layout.TUBE_SECTION_VERTICES], shape[layout.TUBE_SECTION_OFFSETS]
        goals, goal_offsets = shape[layout.TUBE_GOAL_VERTICES], shape[layout.TUBE_GOAL_OFFSETS]
        assert a.n_tubes == len(goal_offsets) - 1 == len(shape[layout.SHAPE_AREA_LOSS])
        assert len(offsets) == a.n_tubes * (a.n_steps + 1) + 1
        np.testing.assert_array_equal(a.area_loss, shape[layout.SHAPE_AREA_LOSS])
        np.testing.assert_array_equal(a.serves, shape[layout.TUBE_SERVES].reshape(-1, 3))
        for t in range(a.n_tubes):
            goal = goals[goal_offsets[t] : goal_offsets[t + 1]] + move
            np.testing.assert_array_equal(a.tube_goals[t], goal, err_msg=a.name)
            for k in range(a.n_steps + 1):
                i = t * (a.n_steps + 1) + k
                section = vertices[offsets[i] : offsets[i + 1]] + move
                if not np.array_equal(a.section(t, k), section):
                    moved_wrong.append((a.name, t, k))
    assert moved_wrong == []


@pytest.mark.parametrize(
    "plan", ["sway", "walk-2-steps", "walk-10-steps", "contingent-wait", "timing-only"]
)
def test_every_window_equals_the_compilers(plan: str, compiled_plans: CompiledPlans) -> None:
    # The file keeps only the start's row of the network; any other pair is two shortest
    # paths of the dispatchable graph, exactly the compiler's APSP entries.
    network = compiled_plans.compiled(plan).network
    qcp = compiled_plans.load(plan)
    assert qcp.events == list(network.event_names)
    for i, a in enumerate(qcp.events):
        for j, b in enumerate(qcp.events):
            assert qcp.window(a, b) == network.window_seconds(i, j), (a, b)
