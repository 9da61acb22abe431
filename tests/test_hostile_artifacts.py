"""Hostile artifacts: every damaged, foreign or malicious file is refused in one line.

Each bad file is built with h5py from a good compiled artifact; ``qsp-compile check``,
``qsp-compile inspect``, ``qcp-run info`` and ``qcp-run run`` must each exit 1 with one
line, and the reader must refuse links and storage outside the file, and declared sizes
over its limits, before it reads any data.
"""

from __future__ import annotations

import shutil
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import CompiledPlans
from typer.testing import CliRunner

import chekhov_compile.cli as compile_cli
import chekhov_run.cli as run_cli
import chekhov_run.io.artifact
from chekhov_run import load
from chekhov_run.exceptions import ArtifactError
from chekhov_run.io import layout
from chekhov_run.io.vetting import MAX_DATASET_BYTES

runner = CliRunner()
SHAPE = f"{layout.SHAPES}/0000"  # the one activity's tube shape
SECTIONS = f"{SHAPE}/{layout.TUBE_SECTION_VERTICES}"
SECTION_OFFSETS = f"{SHAPE}/{layout.TUBE_SECTION_OFFSETS}"


@pytest.fixture(scope="module")
def good(compiled_plans: CompiledPlans) -> Path:
    return compiled_plans.artifact("one-activity")


def copy_of(good: Path, tmp_path: Path) -> Path:
    out = tmp_path / "bad.qcp.h5"
    shutil.copy(good, out)
    return out


def replace(f: h5py.File, name: str, data: object, **kwargs: object) -> None:
    """Replace dataset ``name``, with the fletcher32 checksum the writer gives it if it can."""
    del f[name]
    array = np.asarray(data)
    if array.ndim and array.size and array.dtype.kind in "fiu":
        kwargs = {"fletcher32": True, **kwargs}
    f.create_dataset(name, data=data, **kwargs)


def refuse_everywhere(path: Path, message: str | tuple[str, ...]) -> None:
    """The reader and all four commands refuse ``path`` with one line containing ``message``.

    A tuple: the line contains each of its parts.
    """
    parts = (message,) if isinstance(message, str) else message
    with pytest.raises(ArtifactError) as info:
        load(path)
    assert all(p in str(info.value) for p in parts) and "\n" not in str(info.value), str(info.value)
    for app, args in [
        (compile_cli.app, ["check", str(path), "--samples", "5"]),
        (compile_cli.app, ["inspect", str(path)]),
        (run_cli.app, ["info", str(path)]),
        (run_cli.app, ["run", str(path)]),
    ]:
        result = runner.invoke(app, args)
        assert result.exit_code == 1, (args, result.output, result.exception)
        assert isinstance(result.exception, SystemExit), (args, result.exception)
        assert result.stdout == "", (args, result.stdout)
        assert len(result.stderr.splitlines()) == 1, (args, result.stderr)
        assert all(p in result.stderr for p in parts), (
            args,
            result.stderr,
        )


Edit = Callable[[h5py.File, Path], None]


def _link_outside(f: h5py.File, tmp: Path) -> None:
    other = tmp.parent / f"{tmp.name}-elsewhere.h5"
    with h5py.File(other, "w") as g:
        g["from_start"] = np.zeros((2, 2))
    del f[layout.FROM_START]
    f[layout.FROM_START] = h5py.ExternalLink(str(other), "/from_start")


def _soft_link(f: h5py.File, name: str, target: str) -> None:
    del f[name]
    f[name] = h5py.SoftLink(target)


def _external_storage(f: h5py.File, tmp: Path) -> None:
    raw = tmp.parent / f"{tmp.name}-raw.bin"
    raw.write_bytes(np.zeros(4).tobytes())
    del f[layout.FROM_START]
    f.create_dataset(layout.FROM_START, shape=(2, 2), dtype="f8", external=[(str(raw), 0, 32)])


def _virtual(f: h5py.File, tmp: Path) -> None:
    other = tmp.parent / f"{tmp.name}-source.h5"
    with h5py.File(other, "w") as g:
        g["d"] = np.zeros((2, 2))
    vds = h5py.VirtualLayout(shape=(2, 2), dtype="f8")
    vds[:] = h5py.VirtualSource(str(other), "d", shape=(2, 2))
    del f[layout.FROM_START]
    f.create_virtual_dataset(layout.FROM_START, vds)


def _enormous(f: h5py.File, tmp: Path) -> None:
    # Declared, never written: a few hundred bytes on disk, 16 GB when read.
    del f[SECTIONS]
    f.create_dataset(SECTIONS, shape=(10**9, 2), dtype="f8", chunks=(1024, 2))


def _tamper_source(f: h5py.File, tmp: Path) -> None:
    text = f[layout.PLAN_SOURCE].asstr()[()]
    replace(f, layout.PLAN_SOURCE, text.replace("max: 2.0", "max: 9.0"), dtype=h5py.string_dtype())


def _shape_for_fewer_steps(f: h5py.File, tmp: Path) -> None:
    # The shape's tube, one step short: consistent in itself, but not with the activity's
    # 201 steps (activities/step_offsets).
    offsets = f[SECTION_OFFSETS][:-1]
    vertices = f[SECTIONS][: offsets[-1]]
    replace(f, SECTION_OFFSETS, offsets)
    replace(f, SECTIONS, vertices)


def _second_shape(f: h5py.File, tmp: Path) -> None:
    # A copy of the one shape that no activity uses.
    f.copy(f[SHAPE], f"{layout.SHAPES}/0001")


CASES: dict[str, tuple[Edit, str | tuple[str, ...]]] = {
    "external link": (_link_outside, "/temporal/from_start is an external link to "),
    "soft link": (
        lambda f, t: _soft_link(f, layout.LEADERS, "/etc/passwd"),
        "refused: /temporal/leaders is a soft link, not data",
    ),
    "soft link inside": (
        lambda f, t: _soft_link(f, layout.LEADERS, "/" + layout.OFFSETS),
        "refused: /temporal/leaders is a soft link, not data",
    ),
    "external storage": (
        _external_storage, "/temporal/from_start stores its data in external files"
    ),
    "virtual dataset": (_virtual, "/temporal/from_start is a virtual dataset"),
    "enormous declared size": (_enormous, "declares shape (1000000000, 2), 15259 MiB"),
    "plan hash": (_tamper_source, "plan source does not match its sha256"),
    "from_start shape": (
        lambda f, t: replace(f, layout.FROM_START, np.zeros((2, 3))),
        "2 events but from_start (2, 3)",
    ),
    "goal shape": (
        lambda f, t: replace(f, layout.ACT_GOAL_VERTICES, np.zeros(8)),
        "activities/goal_vertices has shape (8,)",
    ),
    "init shape": (
        lambda f, t: replace(f, layout.ACT_INIT_VERTICES, np.zeros(8)),
        "activities/init_vertices has shape (8,)",
    ),
    "serves shape": (
        lambda f, t: replace(f, f"{SHAPE}/{layout.TUBE_SERVES}", np.zeros(6, dtype=np.int64)),
        ("shapes/0000", "serves has shape (6,)"),
    ),
    "section columns": (
        lambda f, t: replace(f, SECTIONS, np.zeros((7554, 3))),
        "shape shapes/0000: section_vertices has shape (7554, 3), not (k, 2) vertices",
    ),
    "NaN vertex": (
        lambda f, t: f[SECTIONS].__setitem__((5, 0), np.nan),
        "shape shapes/0000: section_vertices is a vertex array with NaN or infinite",
    ),
    "infinite init": (
        lambda f, t: f[layout.ACT_INIT_VERTICES].__setitem__((0, 1), np.inf),
        "activity 'reach': activities/init_vertices is a vertex array with NaN or infinite "
        "values, not finite",
    ),
    "infinite goal": (
        lambda f, t: f[layout.ACT_GOAL_VERTICES].__setitem__((2, 0), -np.inf),
        "activity 'reach': activities/goal_vertices is a vertex array with NaN or infinite "
        "values, not finite",
    ),
    "NaN tube goal": (
        lambda f, t: f[f"{SHAPE}/{layout.TUBE_GOAL_VERTICES}"].__setitem__((1, 1), np.nan),
        "shape shapes/0000: goal_vertices is a vertex array with NaN",
    ),
    "NaN from_start": (
        lambda f, t: f[layout.FROM_START].__setitem__((1, 0), np.nan),
        "NaN or infinite times in the network",
    ),
    "-inf latest time": (
        lambda f, t: f[layout.FROM_START].__setitem__((1, 1), -np.inf),
        "NaN or infinite times in the network",
    ),
    "NaN offset": (
        lambda f, t: f[layout.OFFSETS].__setitem__(1, np.nan),
        "NaN or infinite times in the network",
    ),
    "infinite edge weight": (
        lambda f, t: f[layout.EDGES_WEIGHT].__setitem__(0, np.inf),
        "NaN or infinite times in the network",
    ),
    "NaN control period": (
        lambda f, t: f.attrs.__setitem__(layout.ATTR_CONTROL_PERIOD, np.nan),
        "control period nan [s]",
    ),
    "infinite control period": (
        lambda f, t: f.attrs.__setitem__(layout.ATTR_CONTROL_PERIOD, np.inf),
        "control period inf [s]",
    ),
    "durations 2-D": (
        lambda f, t: replace(f, layout.ACT_DURATIONS, np.zeros((201, 2))),
        "activities/durations has shape (201, 2)",
    ),
    "a column one row long": (
        lambda f, t: replace(f, layout.ACT_KP, [1.0, 2.0]),
        "activities/kp has shape (2,), expected (1,)",
    ),
    "offsets past the end": (
        lambda f, t: f[SECTION_OFFSETS].__setitem__(0, 5),
        ("shapes/0000", "section_offsets"),
    ),
    "NaN shift": (
        lambda f, t: f[layout.ACT_SHIFT].__setitem__(0, np.nan),
        ("activities/shift is nan, not finite", "activity '"),
    ),
    "shape out of range": (
        lambda f, t: f[layout.ACT_SHAPE].__setitem__(0, 1),
        "activities/shape names a shape the file does not have",
    ),
    "negative shape": (
        lambda f, t: f[layout.ACT_SHAPE].__setitem__(0, -1),
        "activities/shape names a shape the file does not have",
    ),
    "sections for other steps": (_shape_for_fewer_steps, ("shapes/0000", "section_offsets")),
    "a shape no activity uses": (_second_shape, "shape 1 serves no activity"),
    "text as from_start": (
        lambda f, t: replace(f, layout.FROM_START, ["a", "b"], dtype=h5py.string_dtype()),
        "damaged",
    ),
    "compound goal": (
        lambda f, t: replace(f, layout.ACT_GOAL_VERTICES, np.zeros(4, dtype="f8,f8")),
        "/activities/goal_vertices has an unexpected type",
    ),
    "references": (
        lambda f, t: replace(f, layout.EVENTS, [f.ref, f.ref], dtype=h5py.ref_dtype),
        "/temporal/events has an unexpected type",
    ),
    "events as numbers": (lambda f, t: replace(f, layout.EVENTS, [1.0, 2.0]), "damaged"),
    "control period": (
        lambda f, t: f.attrs.__setitem__(layout.ATTR_CONTROL_PERIOD, -1.0),
        "control period -1.0 [s]",
    ),
    "format attribute": (
        lambda f, t: f.attrs.__setitem__(layout.ATTR_FORMAT, "netcdf"),
        "not a Chekhov qualitative control plan",
    ),
}  # fmt: skip


def _set(name: str, value: object) -> Edit:
    """Set the one activity's row of column ``name`` (the shape's, for a shape dataset)."""
    return lambda f, t: f[name].__setitem__(0, value)


# One activity number made non-finite: refused at load, naming the activity and field.
NON_FINITE: dict[str, tuple[Edit, str]] = {
    "NaN kp": (_set(layout.ACT_KP, np.nan), "activity 'reach': kp is nan, not finite"),
    "infinite kp": (_set(layout.ACT_KP, np.inf), "activity 'reach': kp is inf, not finite"),
    "NaN kd": (_set(layout.ACT_KD, np.nan), "activity 'reach': kd is nan, not finite"),
    "-inf kd": (_set(layout.ACT_KD, -np.inf), "activity 'reach': kd is -inf, not finite"),
    "y_set limit": (
        _set(layout.ACT_Y_SET_LIMITS, [-np.inf, 0.1]),
        "activity 'reach': activities/y_set_limits is [-inf, 0.1]",
    ),
    "yd_set limit": (
        _set(layout.ACT_YD_SET_LIMITS, [0.0, np.nan]),
        "activity 'reach': activities/yd_set_limits is [0.0, nan]",
    ),
    "v limit": (
        _set(layout.ACT_V_LIMITS, [-2.5, np.inf]),
        "activity 'reach': activities/v_limits is [-2.5, inf]",
    ),
    "kept window": (
        _set(layout.ACT_KEPT_WINDOW, [0.5, np.inf]),
        "activity 'reach': activities/kept_window is [0.5, inf]",
    ),
    "controllable window": (
        _set(layout.ACT_CONTROLLABLE_WINDOW, [np.nan, 2.0]),
        "activity 'reach': activities/controllable_window is [nan, 2.0]",
    ),
    "plan window upper": (
        _set(layout.ACT_PLAN_WINDOW, [0.5, np.inf]),
        "activity 'reach': activities/plan_window is [0.5, inf]",
    ),
    "plan window NaN": (
        _set(layout.ACT_PLAN_WINDOW, [np.nan, 2.0]),
        "activity 'reach': activities/plan_window is [nan, 2.0]",
    ),
    "dynamics window half NaN": (
        _set(layout.ACT_DYNAMICS_WINDOW, [0.5, np.nan]),
        "activity 'reach': activities/dynamics_window is [0.5, nan] (finite, or NaN for none)",
    ),
    "joint window inf": (
        _set(layout.ACT_JOINT_WINDOW, [1.0, np.inf]),
        "activity 'reach': activities/joint_window is [1.0, inf] (finite, or NaN for none)",
    ),
    "area loss": (
        _set(f"{SHAPE}/{layout.SHAPE_AREA_LOSS}", np.nan),
        "shape shapes/0000: area_loss is [nan], not finite",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(NON_FINITE))
def test_a_non_finite_gain_limit_or_bound_is_refused_at_load(
    case: str, good: Path, tmp_path: Path
) -> None:
    edit, field = NON_FINITE[case]
    path = copy_of(good, tmp_path)
    with h5py.File(path, "r+") as f:
        edit(f, path)
    refuse_everywhere(path, f"{path}: damaged plan file: {field}")


def test_an_activity_given_a_shape_of_other_steps_is_refused(
    compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    # The ten-step walk's activities share shapes; point one at a shape whose activities
    # have another number of steps: the shape's sections cannot be its.
    path = copy_of(compiled_plans.artifact("walk-10-steps"), tmp_path)
    qcp = compiled_plans.load("walk-10-steps")
    activities = list(qcp.activities.values())
    row, a = next((i, a) for i, a in enumerate(activities) if a.shift != 0.0)
    other = next(b for b in activities[:row] if b.n_steps != a.n_steps)  # read first
    with h5py.File(path, "r+") as f:
        f[layout.ACT_SHAPE][row] = other.shape
    refuse_everywhere(path, f"activity {a.name!r} has {a.n_steps + 1} steps, unlike the other")


def test_an_unbounded_plan_minimum_is_kept(good: Path, tmp_path: Path) -> None:
    # A plan constraint may say `min: -.inf`: the plan window's lower bound may be -inf.
    path = copy_of(good, tmp_path)
    with h5py.File(path, "r+") as f:
        f[layout.ACT_PLAN_WINDOW][0] = [-np.inf, 2.0]
    assert load(path).activities["reach"].plan_window == (-np.inf, 2.0)


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_damaged_or_malicious_artifact_is_refused_in_one_line(
    case: str, good: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    edit, message = CASES[case]
    path = copy_of(good, tmp_path)
    with h5py.File(path, "r+") as f:
        edit(f, path)
    if case in (
        "external link",
        "soft link",
        "external storage",
        "virtual dataset",
        "enormous declared size",
    ):
        # Refused from the metadata alone: the reader never gets to read the data.
        def no_read(*args: object) -> None:
            raise AssertionError("read a file that should have been refused before")

        with monkeypatch.context() as m:
            m.setattr(chekhov_run.io.artifact, "_read", no_read)
            with pytest.raises(ArtifactError, match="refused|declares"):
                load(path)
    refuse_everywhere(path, message)


def test_an_enormous_declared_size_allocates_nothing(good: Path, tmp_path: Path) -> None:
    path = copy_of(good, tmp_path)
    with h5py.File(path, "r+") as f:
        _enormous(f, path)
    tracemalloc.start()
    try:
        with pytest.raises(ArtifactError):
            load(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < MAX_DATASET_BYTES // 16, peak


def test_a_valid_hdf5_file_of_another_format_is_named_as_such(tmp_path: Path) -> None:
    path = tmp_path / "weights.h5"
    with h5py.File(path, "w") as f:
        f["layer0/kernel"] = np.zeros((3, 3))
        f.attrs["keras_version"] = "3.0"
    refuse_everywhere(
        path,
        "not a Chekhov qualitative control plan (attribute 'format' is None, expected "
        "'chekhov-qcp')",
    )


@pytest.mark.parametrize("fraction", [0.0, 0.001, 0.25, 0.5, 0.9, 0.999])
def test_a_truncated_artifact_is_refused(fraction: float, good: Path, tmp_path: Path) -> None:
    data = good.read_bytes()
    path = tmp_path / "cut.qcp.h5"
    path.write_bytes(data[: int(len(data) * fraction)])
    refuse_everywhere(path, str(path))


# Flipped bytes: tests/test_integrity.py (every one refused or provably harmless).
