"""Where a campaign's tasks run: this process, forked local processes, or a Dask cluster.

A task is one call ``function(*shared, *task)`` of a module-level run function (a batch
of trials: :func:`~.runner.run_batch`, :func:`~.biped.run_biped_batch`,
:func:`~.kick.run_kick_batch`); ``shared`` holds the leading arguments every task takes
(the plans and their reference runs), sent to each worker once. A :class:`Backend` yields
the tasks' results as they finish, in any order: each trial draws from its own seed, so
the results depend neither on the backend nor on the order.

:func:`open_backend` is the switch of ``qcp-run campaign``: ``--workers K`` local
processes (:class:`LocalBackend`) or ``--dask ADDRESS`` (:mod:`.dask_`, the only module
that imports dask, ``pip install 'chekhov[campaign]'``).
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

from chekhov_run.exceptions import CampaignError

__all__ = [
    "LOCAL_CLUSTER",
    "TASK_SECONDS",
    "Backend",
    "LocalBackend",
    "batch_size",
    "map_tasks",
    "open_backend",
    "parse_address",
]

T = TypeVar("T")

#: The shortest task [s]: Dask spends ~1 ms per task, and huge graphs stall its scheduler.
TASK_SECONDS = 0.1
#: ``--dask local:N``: a LocalCluster of N workers.
LOCAL_CLUSTER = "local:"
#: Batches per worker at least, when the campaign is too small for TASK_SECONDS batches.
_BATCHES_PER_WORKER = 4


class Backend(Protocol):
    """Where a campaign's tasks run."""

    @property
    def workers(self) -> int:
        """Processes that run tasks at once."""
        ...

    @property
    def description(self) -> str:
        """One line saying where, for the log."""
        ...

    def map(
        self,
        function: Callable[..., T],
        shared: tuple[Any, ...],
        tasks: Sequence[tuple[Any, ...]],
    ) -> Iterator[T]:
        """Run ``function(*shared, *task)`` for each task; yield each result as it finishes."""
        ...


_WORKER: dict[str, tuple[Any, ...]] = {}


def _init_shared(shared: tuple[Any, ...]) -> None:
    _WORKER["shared"] = shared


def _worker_task(args: tuple[Callable[..., Any], tuple[Any, ...]]) -> Any:
    function, task = args
    return function(*_WORKER["shared"], *task)


def map_tasks(
    function: Callable[..., T],
    shared: tuple[Any, ...],
    tasks: Sequence[tuple[Any, ...]],
    workers: int = 1,
) -> Iterator[T]:
    """Run ``function(*shared, *task)`` for each task in local processes, as they finish.

    Args:
        function: a module-level function (it is named, not shipped, to the workers).
        shared: the leading arguments of every call (the plans): the forked workers
            inherit them instead of reading or unpickling them again.
        tasks: each call's remaining arguments.
        workers: local processes (1, or a single task: in this process, in order).

    Yields:
        Each call's result, in the order the calls finish.
    """
    if workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            yield function(*shared, *task)
        return
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_init_shared, initargs=(shared,)
    ) as pool:
        futures = [pool.submit(_worker_task, (function, task)) for task in tasks]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:  # stopped early (an error, Ctrl-C): drop what has not started
            for future in futures:
                future.cancel()


@dataclass(frozen=True)
class LocalBackend:
    """Tasks in this process (1 worker) or in forked local processes.

    Attributes:
        workers: local processes.
    """

    workers: int = 1

    @property
    def description(self) -> str:
        """Say where the tasks run."""
        if self.workers <= 1:
            return "this process"
        return f"{self.workers} local processes"

    def map(
        self,
        function: Callable[..., T],
        shared: tuple[Any, ...],
        tasks: Sequence[tuple[Any, ...]],
    ) -> Iterator[T]:
        """Run the tasks (:func:`map_tasks`); yield each one's result as it finishes."""
        return map_tasks(function, shared, tasks, self.workers)


@contextlib.contextmanager
def open_backend(workers: int = 1, dask: str | None = None) -> Iterator[Backend]:
    """Yield the backend of ``qcp-run campaign``: local processes, or a Dask cluster.

    Args:
        workers: local processes (without ``dask``).
        dask: a scheduler's address (``tcp://host:8786``), or ``local:N`` for a
            ``LocalCluster`` of N single-threaded worker processes on loopback, closed
            on exit. Imports dask only then.

    Yields:
        The backend.

    Raises:
        ValueError: a malformed address (:func:`parse_address`).
        CampaignError: dask is not installed, or no scheduler answers at the address.
    """
    if dask is None:
        yield LocalBackend(workers)
        return
    where, count = parse_address(dask)
    try:
        from chekhov_campaign import dask_
    except ImportError as exc:
        raise CampaignError(
            f"--dask needs dask.distributed ({exc}); "
            "install it with: pip install 'chekhov[campaign]'"
        ) from exc
    with dask_.connect(where, count) as backend:
        yield backend


def parse_address(text: str) -> tuple[str, int]:
    """Split ``--dask``: ``("", N)`` for ``local:N``, else ``(address, 0)``.

    Raises:
        ValueError: ``local:`` without a positive worker count, or an empty address.
    """
    text = text.strip()
    if text.startswith(LOCAL_CLUSTER):
        count = text[len(LOCAL_CLUSTER) :]
        if not count.isdigit() or int(count) < 1:
            raise ValueError(f"--dask {text!r}: expected local:N with N ≥ 1 workers, e.g. local:2")
        return "", int(count)
    if not text:
        raise ValueError("--dask: expected a scheduler address (tcp://host:8786) or local:N")
    return text, 0


def batch_size(trial_seconds: float, remaining: int, workers: int) -> int:
    """Return the trials per task: ≥ :data:`TASK_SECONDS` each, unless that idles a worker.

    ``min(⌈TASK_SECONDS / trial_seconds⌉, ⌈remaining / (4 workers)⌉)``, at least 1.

    Args:
        trial_seconds: one trial's measured time [s].
        remaining: trials to run.
        workers: processes running tasks at once.

    Returns:
        A batch size ≥ 1.
    """
    by_time = math.ceil(TASK_SECONDS / max(trial_seconds, 1e-6))
    by_balance = math.ceil(remaining / (_BATCHES_PER_WORKER * max(workers, 1)))
    return max(1, min(by_time, by_balance))
