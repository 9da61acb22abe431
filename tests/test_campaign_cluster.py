"""Campaigns into a folder: the HDF5 table, resuming, a Dask cluster, a SIGKILL midway."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from chekhov_campaign import OUTCOMES, RunResult, run_campaign, wilson_interval
from chekhov_campaign.backends import LocalBackend, batch_size, parse_address
from chekhov_campaign.campaign import campaign_hash
from chekhov_campaign.ideal import IDEAL, IdealCampaign, IdealSpec
from chekhov_campaign.store import RUNS_FILE, SUMMARY_FILE, StoredCampaign, run_stored_campaign
from chekhov_campaign.table import read_records
from chekhov_run.cli import app
from chekhov_run.exceptions import CampaignError
from chekhov_run.io.artifact import QualitativeControlPlan
from tests.conftest import CompiledPlans

ROOT = Path(__file__).resolve().parent.parent
BINS = "0.3,1.0"  # [m/s]
RUNS = 8
SEED = 11
runner = CliRunner()


def campaign_args(artifact: Path, out: Path, *extra: str) -> list[str]:
    return [
        "campaign",
        str(artifact),
        "--runs",
        str(RUNS),
        "--seed",
        str(SEED),
        "--bins",
        BINS,
        "-o",
        str(out),
        *extra,
    ]


def records(out: Path, campaign: str) -> list[dict[str, Any]]:
    """The campaign's rows, in a fixed order (the file's is the order batches finished)."""
    rows = read_records(out / RUNS_FILE, campaign, IDEAL)
    return sorted(rows, key=lambda r: (r["run"], r["magnitude"], r["executor"]))


def results(out: Path, campaign: str, qcp: QualitativeControlPlan) -> list[RunResult]:
    """The campaign's rows as runs, in :func:`records`' order."""
    reader = IdealCampaign(qcp, SMALL)
    return [reader.result(row) for row in records(out, campaign)]


def stored_run(
    qcp: QualitativeControlPlan, spec: IdealSpec, out: Path, **options: Any
) -> StoredCampaign[RunResult]:
    """The ideal-plant campaign into ``out`` (the store's one entry point)."""
    return run_stored_campaign(IdealCampaign(qcp, spec), out, **options)


def the_hash(out: Path) -> str:
    return str(json.loads((out / SUMMARY_FILE).read_text())["campaign"])


# --- fast: one executor, one bin, a few runs in this process --------------------------------


SMALL = IdealSpec(magnitudes=(1.0,), runs=3, seed=4, executors=("retiming",))


def test_a_second_call_skips_every_run_and_writes_the_same_summary(
    sway_qcp: QualitativeControlPlan, tmp_path: Path
) -> None:
    said: list[str] = []
    first = stored_run(sway_qcp, SMALL, tmp_path, batch=2)
    summary = (tmp_path / SUMMARY_FILE).read_text()
    again = stored_run(sway_qcp, SMALL, tmp_path, say=said.append)
    assert (first.skipped, first.ran, again.skipped, again.ran) == (0, 3, 3, 0)
    assert said == [
        f"resuming campaign {first.campaign[:12]}: 3 of 3 runs already in "
        f"{tmp_path / RUNS_FILE}, skipped"
    ]
    assert (tmp_path / SUMMARY_FILE).read_text() == summary
    assert again.results == first.results
    assert first.results == run_campaign(sway_qcp, (1.0,), 3, 4, executors=["retiming"]).results


def test_each_record_carries_its_seeds(sway_qcp: QualitativeControlPlan, tmp_path: Path) -> None:
    from chekhov_campaign import trials

    stored = stored_run(sway_qcp, SMALL, tmp_path, batch=1)
    rows = records(tmp_path, stored.campaign)
    drawn = trials(sway_qcp, SMALL.runs, SMALL.seed)
    assert [(r["run"], r["seed"], r["start_seed"]) for r in rows] == [
        (t.index, 4, t.start_seed) for t in drawn
    ]
    summary = json.loads(stored.summary_path.read_text())
    (cell,) = summary["cells"]
    # The summary is the rows on disk counted: their outcomes, the rate, its interval.
    outcomes = [r["outcome"] for r in rows]
    assert cell["n"] == 3
    assert cell["counts"] == {o: outcomes.count(o) for o in OUTCOMES}
    assert cell["success"] == outcomes.count("success") / 3
    assert cell["success_interval"] == list(wilson_interval(outcomes.count("success"), 3))
    assert summary == stored.summary
    assert summary["table"] == run_campaign(sway_qcp, (1.0,), 3, 4, executors=["retiming"]).table()
    assert summary["viable_share"][0]["bin"] == 1.0


def test_rows_past_the_committed_count_are_ignored_and_overwritten(
    sway_qcp: QualitativeControlPlan, tmp_path: Path
) -> None:
    spec = replace(SMALL, runs=2)
    stored = stored_run(sway_qcp, spec, tmp_path)
    path = tmp_path / RUNS_FILE
    with h5py.File(path, "r+") as f:  # what a kill in the middle of an append leaves
        n = int(f.attrs["rows"])
        for name in IDEAL.columns:
            f[name].resize((n + 5,))
        f["campaign"][n:] = np.array([stored.campaign.encode()] * 5, dtype="S64")
        f["run"][n:] = 0
        f["executor"][n:] = ["retiming"] * 5
        f["outcome"][n:] = ["junk"] * 5
    assert len(read_records(path, stored.campaign, IDEAL)) == n
    more = stored_run(sway_qcp, replace(spec, seed=5), tmp_path)  # another campaign
    assert more.skipped == 0 and more.campaign != stored.campaign
    with h5py.File(path, "r") as f:
        assert int(f.attrs["rows"]) == f["run"].shape[0] == 2 * n
        assert b"junk" not in [bytes(o) for o in f["outcome"][:]]
    assert stored_run(sway_qcp, spec, tmp_path).skipped == 2


def test_a_foreign_file_is_refused_with_its_path(
    sway_qcp: QualitativeControlPlan, tmp_path: Path
) -> None:
    (tmp_path / RUNS_FILE).write_bytes(b"not hdf5 at all")
    with pytest.raises(CampaignError, match="cannot open the campaign's results") as info:
        stored_run(sway_qcp, SMALL, tmp_path)
    assert str(tmp_path / RUNS_FILE) in str(info.value)
    assert "move it away to start the campaign over" in str(info.value)


def ideal_hash(qcp: QualitativeControlPlan, spec: IdealSpec) -> str:
    return campaign_hash(IdealCampaign(qcp, spec))


def test_the_hash_covers_the_plan_and_every_option_but_the_run_count(
    sway_qcp: QualitativeControlPlan,
) -> None:
    spec = IdealSpec(magnitudes=(0.3, 1.0), runs=8, seed=1)
    others = [
        replace(spec, magnitudes=(0.3,)),
        replace(spec, magnitudes=(0.3, 1.0000000001)),
        replace(spec, seed=2),
        replace(spec, kind="position"),
        replace(spec, executors=("retiming",)),
    ]
    hashes = {ideal_hash(sway_qcp, s) for s in [spec, *others]}
    assert len(hashes) == 1 + len(others)
    assert ideal_hash(sway_qcp, spec) == ideal_hash(sway_qcp, replace(spec))
    # Run i draws the same whatever the count: --runs names no other campaign.
    assert ideal_hash(sway_qcp, replace(spec, runs=9)) == ideal_hash(sway_qcp, spec)
    # Integer bins are the same bins.
    assert ideal_hash(sway_qcp, replace(spec, magnitudes=(0.3, 1))) == ideal_hash(sway_qcp, spec)
    constant = replace(sway_qcp, tube_kind="constant")
    assert ideal_hash(constant, spec) != ideal_hash(sway_qcp, spec)


def test_a_larger_runs_extends_the_campaign_and_a_smaller_one_summarizes_its_first_runs(
    sway_qcp: QualitativeControlPlan, tmp_path: Path
) -> None:
    two = stored_run(sway_qcp, replace(SMALL, runs=2), tmp_path)
    four = stored_run(sway_qcp, replace(SMALL, runs=4), tmp_path)
    assert (four.campaign, four.skipped, four.ran) == (two.campaign, 2, 2)
    assert four.results[:2] == two.results  # the first two runs, not run again
    assert four.results == run_campaign(sway_qcp, (1.0,), 4, 4, executors=["retiming"]).results
    one = stored_run(sway_qcp, replace(SMALL, runs=1), tmp_path)
    assert (one.skipped, one.ran) == (1, 0)
    assert one.results == four.results[:1]
    summary = json.loads(one.summary_path.read_text())
    assert summary["runs"] == 1 and summary["cells"][0]["n"] == 1
    assert len(records(tmp_path, one.campaign)) == 4  # the others stay on disk


def test_batches_last_a_tenth_of_a_second_unless_a_worker_would_idle() -> None:
    assert batch_size(0.2, 1000, 2) == 1
    assert batch_size(0.01, 1000, 2) == 10  # 10 trials of 10 ms: 100 ms
    assert batch_size(0.01, 16, 2) == 2  # 8 tasks, 4 per worker
    assert batch_size(0.0, 3, 4) == 1


def test_dask_addresses() -> None:
    assert parse_address("local:2") == ("", 2)
    assert parse_address("tcp://10.0.0.1:8786") == ("tcp://10.0.0.1:8786", 0)
    with pytest.raises(ValueError, match=r"expected local:N with N ≥ 1 workers"):
        parse_address("local:0")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--dask", "local:two"], "error: --dask 'local:two': expected local:N with N ≥ 1"),
        (["--dask", "local:2", "--workers", "2"], "error: --workers is for local processes"),
        (["--bins", "0.1,x"], "error: --bins: expected numbers, comma-separated; got '0.1,x'"),
        (["--bins", "0.1,-1"], "error: bins must be finite and positive; got [0.1, -1.0]"),
        (["--executors", "retiming,greedy"], "error: unknown executors ['greedy']; available:"),
        (["--workers", "0"], "error: --workers must be at least 1; got 0"),
        (["--seed", "-3"], "error: seed must be in [0, 2^63); got -3"),
    ],
)
def test_bad_options_exit_2_before_anything_runs(
    tmp_path: Path, extra: list[str], message: str
) -> None:
    out = tmp_path / "out"
    result = runner.invoke(app, campaign_args(tmp_path / "missing.qcp.h5", out, *extra))
    assert result.exit_code == 2, result.output
    assert result.output.startswith(message), result.output
    assert not out.exists()


def test_a_missing_artifact_exits_1(tmp_path: Path) -> None:
    result = runner.invoke(app, campaign_args(tmp_path / "missing.qcp.h5", tmp_path / "out"))
    assert result.exit_code == 1, result.output
    assert result.output.startswith("error: "), result.output


# --- slow: the whole small campaign, on a local pool, a LocalCluster, and killed ------------


@pytest.fixture(scope="module")
def uninterrupted(sway_artifact_path: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The campaign on a local pool of 2 processes, start to end."""
    out = tmp_path_factory.mktemp("pool")
    result = runner.invoke(app, campaign_args(sway_artifact_path, out, "--workers", "2"))
    assert result.exit_code == 0, result.output
    assert f"{RUNS} runs run, 0 skipped (already on disk)" in result.output
    return out


@pytest.mark.slow
def test_the_local_pool_gives_run_campaigns_results(
    uninterrupted: Path, sway_qcp: QualitativeControlPlan
) -> None:
    expected = run_campaign(sway_qcp, (0.3, 1.0), RUNS, SEED)
    runs = results(uninterrupted, the_hash(uninterrupted), sway_qcp)

    def key(r: RunResult) -> tuple[int, float, str]:
        return r.trial, r.magnitude, r.executor

    assert runs == sorted(expected.results, key=key)
    summary = json.loads((uninterrupted / SUMMARY_FILE).read_text())
    assert summary["table"] == expected.table()


@pytest.mark.slow
def test_a_local_cluster_gives_the_local_pools_summary_and_records(
    uninterrupted: Path, sway_artifact_path: Path, tmp_path: Path
) -> None:
    result = runner.invoke(app, campaign_args(sway_artifact_path, tmp_path, "--dask", "local:2"))
    assert result.exit_code == 0, result.output
    assert result.output.startswith("dask dashboard: http://127.0.0.1:"), result.output
    assert "on Dask (LocalCluster at tcp://127.0.0.1:" in result.output
    assert (tmp_path / SUMMARY_FILE).read_bytes() == (uninterrupted / SUMMARY_FILE).read_bytes()
    campaign = the_hash(tmp_path)
    assert records(tmp_path, campaign) == records(uninterrupted, campaign)
    assert len(records(tmp_path, campaign)) == RUNS * 2 * 4


def _complete_runs(out: Path) -> int:
    """Runs committed to the table (a batch holds whole runs: 2 bins × 4 executors each)."""
    with h5py.File(out / RUNS_FILE, "r") as f:  # OSError while the campaign holds it
        return int(f.attrs["rows"]) // (2 * 4)


@pytest.mark.slow
def test_a_campaign_killed_midway_resumes_to_the_uninterrupted_runs(
    uninterrupted: Path, sway_artifact_path: Path, tmp_path: Path
) -> None:
    args = campaign_args(sway_artifact_path, tmp_path)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen(
        [sys.executable, "-m", "chekhov_run", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
    )
    try:
        deadline = time.monotonic() + 120.0
        while process.poll() is None and time.monotonic() < deadline:
            if (tmp_path / RUNS_FILE).exists():
                try:
                    if _complete_runs(tmp_path) >= 1:
                        break
                except OSError:  # the campaign is writing: look again
                    pass
            time.sleep(0.02)
        assert process.poll() is None, "the campaign ended before it could be killed"
        process.send_signal(signal.SIGKILL)
    finally:
        process.kill()
        _, stderr = process.communicate()
    assert process.returncode == -signal.SIGKILL, stderr
    done = _complete_runs(tmp_path)
    assert 1 <= done < RUNS
    assert not (tmp_path / SUMMARY_FILE).exists()

    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    campaign = the_hash(uninterrupted)
    skipped = int(result.output.split(f"resuming campaign {campaign[:12]}: ")[1].split(" ")[0])
    assert skipped == done, result.output
    assert f"{RUNS - skipped} runs run, {skipped} skipped (already on disk)" in result.output
    assert records(tmp_path, campaign) == records(uninterrupted, campaign)
    assert (tmp_path / SUMMARY_FILE).read_bytes() == (uninterrupted / SUMMARY_FILE).read_bytes()
    with h5py.File(tmp_path / RUNS_FILE, "r") as f:  # nothing run twice
        assert int(f.attrs["rows"]) == RUNS * 2 * 4


def test_unused_local_backend_names_itself() -> None:
    assert LocalBackend(1).description == "this process"
    assert LocalBackend(3).description == "3 local processes"


@pytest.mark.slow
def test_a_scheduler_at_an_address_runs_the_campaign(
    sway_artifact_path: Path, sway_qcp: QualitativeControlPlan, tmp_path: Path
) -> None:
    import logging

    from distributed import LocalCluster

    # No client in this process: the command must bring its own (a remote scheduler's case).
    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        args = ["campaign", str(sway_artifact_path), "--runs", "3", "--seed", "4", "--bins"]
        args += ["1.0", "--executors", "retiming", "-o", str(tmp_path / "dask")]
        result = runner.invoke(app, [*args, "--dask", cluster.scheduler_address])
    assert result.exit_code == 0, result.output
    assert f"on Dask ({cluster.scheduler_address}, 1 workers)" in result.output
    local = stored_run(sway_qcp, SMALL, tmp_path / "local")
    assert records(tmp_path / "dask", local.campaign) == records(tmp_path / "local", local.campaign)


@pytest.mark.slow
def test_the_biped_campaign_runs_on_a_local_cluster_as_in_this_process(
    compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    # One backend switch for every campaign: the biped's trials as Dask tasks (the plans and
    # their reference runs scattered once) give this process's summary, byte for byte.
    walk = str(compiled_plans.artifact("walk-2-steps"))
    args = ["campaign", walk, "--plant", "biped", "--runs", "1", "--seed", "5"]
    args += ["--impulses", "4", "--executors", "retiming,fixed"]
    local = runner.invoke(app, [*args, "-o", str(tmp_path / "local")])
    assert local.exit_code == 0, local.output
    dask = runner.invoke(app, [*args, "-o", str(tmp_path / "dask"), "--dask", "local:1"])
    assert dask.exit_code == 0, dask.output
    assert "on Dask (LocalCluster at tcp://127.0.0.1:" in dask.output
    summary = (tmp_path / "local" / SUMMARY_FILE).read_bytes()
    assert (tmp_path / "dask" / SUMMARY_FILE).read_bytes() == summary
