"""Campaign tasks on a ``dask.distributed`` cluster: the only module that imports dask.

The shared arguments (the plans, their reference runs) are scattered to every worker
once; each task is one Dask task, and results come back as tasks finish. Workers of a
remote cluster need ``chekhov`` installed (the same version as the client, with MuJoCo
for the biped's campaigns): a task names the function by its module, it does not ship
its code.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import distributed

from chekhov_run.exceptions import CampaignError

__all__ = ["DaskBackend", "connect"]

T = TypeVar("T")

CONNECT_TIMEOUT = 10.0  # [s] to reach a scheduler


@dataclass(frozen=True)
class DaskBackend:
    """Tasks of a Dask cluster (a :class:`~.backends.Backend`).

    Attributes:
        client: the connected client.
        where: the scheduler's address, and "LocalCluster" when we started it.
    """

    client: distributed.Client
    where: str

    @property
    def workers(self) -> int:
        """Workers the scheduler knows now."""
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    @property
    def dashboard(self) -> str:
        """The dashboard's address ("" when the scheduler serves none)."""
        return str(self.client.dashboard_link or "")

    @property
    def description(self) -> str:
        """Say where the tasks run."""
        return f"Dask ({self.where}, {self.workers} workers)"

    def map(
        self,
        function: Callable[..., T],
        shared: tuple[Any, ...],
        tasks: Sequence[tuple[Any, ...]],
    ) -> Iterator[T]:
        """Run ``function(*shared, *task)`` as Dask tasks; yield each result as it finishes."""
        if not tasks:
            return
        # One future per shared argument (a list of one: a tuple of plans stays one value).
        remote = [self.client.scatter([value], broadcast=True)[0] for value in shared]
        futures = [self.client.submit(function, *remote, *task, pure=False) for task in tasks]
        try:
            for future in distributed.as_completed(futures, loop=self.client.loop):
                yield future.result()
        finally:  # stopped early (an error, Ctrl-C): free the cluster
            self.client.cancel(futures)


@contextlib.contextmanager
def connect(where: str, local_workers: int = 0) -> Iterator[DaskBackend]:
    """Yield a backend on the scheduler at ``where``, or on a new ``LocalCluster``.

    ``local_workers`` > 0 starts that many worker processes of one thread each, on
    loopback only, and closes them on exit; their logs are kept to errors.

    Args:
        where: ``tcp://host:port`` (ignored with ``local_workers``).
        local_workers: workers of a new LocalCluster, 0 for none
            (:func:`~.backends.parse_address` splits ``--dask`` into both).

    Yields:
        The backend.

    Raises:
        CampaignError: no scheduler answered within :data:`CONNECT_TIMEOUT`.
    """
    with contextlib.ExitStack() as stack:
        if local_workers:
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=local_workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address="127.0.0.1:0",
                    silence_logs=logging.ERROR,
                )
            )
            client = stack.enter_context(distributed.Client(cluster))
            where = f"LocalCluster at {cluster.scheduler_address}"
        else:
            try:
                client = stack.enter_context(
                    distributed.Client(where, timeout=CONNECT_TIMEOUT, set_as_default=False)
                )
            except (OSError, TimeoutError) as exc:
                raise CampaignError(
                    f"--dask {where}: no Dask scheduler answered within "
                    f"{CONNECT_TIMEOUT:g} s ({exc}); start one (dask scheduler) or use local:N"
                ) from exc
        yield DaskBackend(client, where)
