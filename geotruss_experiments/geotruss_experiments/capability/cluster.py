"""Running the cells on Dask distributed: a local cluster by default, or a named scheduler.

Each cell is one task (``evaluate_cell``); results are handed back as they complete so that the
result file grows during the run.  A local cluster runs ``jobs`` single-threaded worker
processes (the solvers are single-threaded; OMP/OpenBLAS threads are 1).  With a scheduler
address (``tcp://host:8786``), the cells run on whatever workers that scheduler has; every
worker needs this repository's set-up (the same venv).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

from dask.distributed import Client, LocalCluster, as_completed

from .cells import Cell, CellResult
from .evaluate_cell import CellSettings, evaluate_cell


@contextmanager
def dask_client(scheduler: str | None, jobs: int) -> Iterator[Client]:
    """A client of ``scheduler``, or of a local cluster of ``jobs`` worker processes."""
    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    with (
        LocalCluster(
            n_workers=jobs,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def run_cells(
    client: Client,
    cells: Sequence[Cell],
    settings: CellSettings,
    on_result: Callable[[CellResult], None],
) -> int:
    """Evaluate ``cells`` on the client's workers, calling ``on_result`` as each completes.

    The highest cells go first (they take longest).  Returns the number of cells done."""
    order = sorted(cells, key=lambda c: (-c.height, c.force_limit))
    futures = [
        client.submit(evaluate_cell, c, settings, key=f"capability-{c.key}", pure=False)
        for c in order
    ]
    done = 0
    for fut in as_completed(futures):
        on_result(fut.result())
        done += 1
    return done
