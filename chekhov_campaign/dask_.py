"""Campaign batches on a ``dask.distributed`` cluster: the only module that imports dask.

The plan is scattered to every worker once; each batch is one task
(:func:`~chekhov_campaign.runner.run_batch`), and results come back as tasks finish.
Workers of a remote cluster need ``chekhov`` installed (the same version as the client):
a task names the function by its module, it does not ship its code.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import distributed

from chekhov_campaign.driver import CampaignSpec, parse_address
from chekhov_campaign.runner import RunResult, run_batch
from chekhov_campaign.trials import Trial
from chekhov_run.exceptions import CampaignError
from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = ["DaskBackend", "connect"]

CONNECT_TIMEOUT = 10.0  # [s] to reach a scheduler


@dataclass(frozen=True)
class DaskBackend:
    """Batches as tasks of a Dask cluster.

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
        """Say where the batches run."""
        return f"Dask ({self.where}, {self.workers} workers)"

    def map(
        self, qcp: QualitativeControlPlan, batches: Sequence[Sequence[Trial]], spec: CampaignSpec
    ) -> Iterator[list[RunResult]]:
        """Run the batches as tasks; yield each one's results as it finishes."""
        if not batches:
            return
        plan = self.client.scatter(qcp, broadcast=True)
        bins, executors = tuple(spec.magnitudes), tuple(spec.executors)
        futures = [
            self.client.submit(run_batch, plan, list(b), bins, spec.kind, executors, pure=False)
            for b in batches
        ]
        try:
            for future in distributed.as_completed(futures, loop=self.client.loop):
                yield future.result()
        finally:  # stopped early (an error, Ctrl-C): free the cluster
            self.client.cancel(futures)


@contextlib.contextmanager
def connect(address: str) -> Iterator[DaskBackend]:
    """Yield a backend on the scheduler at ``address``, or on a new ``LocalCluster``.

    ``local:N`` starts N worker processes of one thread each, on loopback only, and closes
    them on exit; their logs are kept to errors.

    Args:
        address: ``tcp://host:port`` or ``local:N``.

    Yields:
        The backend.

    Raises:
        ValueError: a malformed address (:func:`~.driver.parse_address`).
        CampaignError: no scheduler answered within :data:`CONNECT_TIMEOUT`.
    """
    where, n = parse_address(address)
    with contextlib.ExitStack() as stack:
        if n:
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=n,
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
