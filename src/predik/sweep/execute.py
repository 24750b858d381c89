"""Making the runs: one in any process (:func:`execute_run`), all here or on Dask.

:func:`execute_run` never raises for a run that fails: the error becomes the row's ``error``.
The executors yield each finished row as soon as it is done (in the order they finish), so that
the caller can store it at once.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..exceptions import PredikError
from ..scenarios.loader import scenario_from_dict
from ..simulation.loop import simulate
from ..simulation.physics import make_plant
from .runs import Run
from .table import flatten_metrics

SWEEP_EXTRA = 'pip install "predik[sweep]"'

Row = dict[str, Any]


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run: the run is not stored (it is made again when the study resumes)."""


def execute_run(run: Run) -> Row:
    """Build the run's scenario and controller, simulate it, and return its row.

    Returns:
        The run's identity and parameters (:meth:`Run.identity`), its flattened metrics
        (:func:`~predik.sweep.table.flatten_metrics`), ``error`` (None, or the type and message
        of what the run raised: a value the scenario loader refused, a controller that cannot
        start, …) and ``wall_time_s`` [s].

    Raises:
        SweepInterrupted: Ctrl-C during the run.
    """
    start = time.perf_counter()
    row = run.identity()
    try:
        folder = None if run.base_dir is None else Path(run.base_dir)
        scenario = scenario_from_dict(run.data, run.default_name, base_dir=folder)
        controller = scenario.make_controller(run.controller, run.order)
        xi0 = scenario.initial_state(controller.order)
        robot = make_plant(
            scenario.plant, scenario.robot, xi0, controller.order, controller.sample_time
        )
        result = simulate(
            controller,
            xi0,
            scenario.run_duration,  # the file's top-level duration, else the task's
            robot=robot,
            scenario=scenario.name,
            range_reference=scenario.range_reference,
            assumed_bounds=scenario.assumed_bounds,
            collision=scenario.collision,  # clearance_* of a scenario with obstacles
        )
    except PredikError as error:
        row["error"] = f"{type(error).__name__}: {error}"
    except Exception as error:  # a bug in a controller or a backend: the study goes on
        row["error"] = f"unexpected {type(error).__name__}: {error}"
    else:
        if result.interrupted:
            raise SweepInterrupted(f"run {run.run_id} interrupted")
        row.update(flatten_metrics(result.metrics, run.keep))
        row["error"] = None
    row["wall_time_s"] = time.perf_counter() - start
    return row


@dataclass(frozen=True)
class Finished:
    """A run that ended.

    Attributes:
        run: The run.
        row: Its row.
        stored: Whether the row is the run's result, to store so that a resumed study skips
            it; False when the executor lost the run (a worker died), so that it is made again.
    """

    run: Run
    row: Row
    stored: bool = True


def sequential(runs: Sequence[Run]) -> Iterator[Finished]:
    """Make the runs one after the other in this process."""
    for run in runs:
        yield Finished(run, execute_run(run))


def default_workers() -> int:
    """Workers of a local cluster by default: the machine's processors."""
    return os.cpu_count() or 1


def _distributed() -> Any:
    """The ``distributed`` module, or an error naming the ``[sweep]`` extra."""
    try:
        import distributed
    except ModuleNotFoundError as error:
        raise PredikError(
            f"running a study on Dask needs dask.distributed, the [sweep] extra: {SWEEP_EXTRA} "
            "(or run it in this process: --sequential)"
        ) from error
    return distributed


def on_dask(
    runs: Sequence[Run], scheduler: str | None = None, workers: int | None = None
) -> Iterator[Finished]:
    """Make the runs on Dask: a cluster at ``scheduler``, or a local one of ``workers`` processes.

    The local cluster has one thread per worker process and no dashboard (it listens on the
    loopback only), and is closed when the iteration ends, by exhaustion, an error or Ctrl-C.
    A run whose worker was lost becomes a row with the error, not stored
    (:attr:`Finished.stored`).

    Args:
        runs: The runs.
        scheduler: Address of a running scheduler (``tcp://host:8786``); its workers need predik
            installed. None: a local cluster.
        workers: Worker processes of the local cluster; None: :func:`default_workers`.

    Raises:
        PredikError: dask.distributed is not installed (the message names the extra), or the
            scheduler cannot be reached.
    """
    distributed = _distributed()
    cluster = None
    if scheduler is None:
        cluster = distributed.LocalCluster(
            n_workers=workers or default_workers(),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
        )
        client = distributed.Client(cluster)
    else:
        try:
            client = distributed.Client(scheduler, timeout="10s")
        except (OSError, ValueError) as error:  # unreachable, or no address (no port, …)
            raise PredikError(
                f"cannot reach the Dask scheduler at {scheduler!r}: {error}; start it "
                "(dask scheduler) or leave out --scheduler for a local cluster"
            ) from error
    try:
        futures = {
            client.submit(execute_run, run, key=f"predik-run-{run.run_id}", pure=False): run
            for run in runs
        }
        for future in distributed.as_completed(list(futures)):
            run = futures.pop(future)  # the result is released once handled
            if future.status == "error":
                lost = future.exception()
                row = {**run.identity(), "error": f"lost {type(lost).__name__}: {lost}"}
                row["wall_time_s"] = None
                yield Finished(run, row, stored=False)
            else:
                yield Finished(run, future.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
