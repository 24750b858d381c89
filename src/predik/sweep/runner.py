"""A whole study: expand the runs, make those not done yet, write the table, summary, figures.

Into the output folder ``DIR``:

- ``runs/<run_id>.json``: each finished run's row, written as soon as it finishes (a study
  started again skips these runs);
- ``results.parquet``: one row per run of the study (:mod:`predik.sweep.table`);
- ``summary.md`` and ``summary.json``: the summary per setting (:mod:`predik.sweep.summary`);
- ``tradeoff.png``: tracking vs smoothness vs cycle time; ``heatmap.png``: the success rate
  (or a metric) over two parameters, when two vary (:mod:`predik.sweep.figures`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..exceptions import InvalidInputError
from ..plots.files import save_figures
from .execute import Finished, on_dask, sequential
from .runs import Run, expand_runs
from .store import RunStore
from .study import Study
from .summary import SettingSummary, summarize, summary_markdown, with_flags
from .table import results_table, write_parquet

RESULTS = "results.parquet"
SUMMARY_MD = "summary.md"
SUMMARY_JSON = "summary.json"
TRADEOFF_FIGURE = "tradeoff.png"
HEATMAP_FIGURE = "heatmap.png"

SweepProgress = Callable[[int, int, dict[str, Any]], None]
"""``progress(runs finished, runs to make, the row just finished)``; first called with 0 runs
finished and an empty row, before the first run."""


@dataclass
class StudyResult:
    """What a study run made and wrote.

    Attributes:
        study: The study.
        rows: One row per run of the study, in run order, success flags included.
        summaries: One per setting.
        made: Runs made now.
        skipped: Runs found done in the folder and not made again.
        lost: Runs whose worker was lost (rows with the error, not stored: made again when the
            study is started again).
        files: The files written (table, summaries, figures).
        unreadable: Run files that could not be read (their runs were made again).
        wall_time_s: Wall time of the runs made now [s].
    """

    study: Study
    rows: list[dict[str, Any]]
    summaries: list[SettingSummary]
    made: int
    skipped: int
    lost: int = 0
    files: list[Path] = field(default_factory=list)
    unreadable: list[Path] = field(default_factory=list)
    wall_time_s: float = 0.0

    @property
    def failed(self) -> list[dict[str, Any]]:
        """The rows of the runs that raised."""
        return [row for row in self.rows if row.get("error") is not None]


def pending_runs(
    runs: Sequence[Run], done: dict[str, dict[str, Any]], retry_failed: bool = False
) -> list[Run]:
    """The runs without a stored row (with ``retry_failed``, those whose row is an error too)."""
    return [
        run
        for run in runs
        if run.run_id not in done or (retry_failed and done[run.run_id].get("error") is not None)
    ]


def run_study(
    study: Study,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    use_dask: bool = True,
    retry_failed: bool = False,
    progress: SweepProgress | None = None,
    figures: bool = True,
) -> StudyResult:
    """Make every run of ``study`` not yet in ``out`` and write the results there.

    Args:
        study: The study (:func:`~predik.sweep.study.load_study`).
        out: The output folder (created); its ``runs`` folder holds the runs made so far.
        scheduler: Address of a Dask scheduler; None: a local cluster.
        workers: Processes of the local cluster; None: one per processor.
        use_dask: False: make the runs in this process, one after the other.
        retry_failed: Make the runs stored with an error again.
        progress: Called after each run (:data:`SweepProgress`).
        figures: Draw ``tradeoff.png`` and ``heatmap.png``.

    Raises:
        ScenarioError: A base or random tasks that cannot be built (before any run).
        InvalidInputError: ``out`` is no folder; ``workers`` below 1.
        PredikError: Dask is needed and not installed (the message names the ``[sweep]``
            extra), or the scheduler cannot be reached.
        KeyboardInterrupt: Ctrl-C; the runs finished so far are stored.
    """
    if workers is not None and workers < 1:
        raise InvalidInputError(f"workers must be at least 1, got {workers}")
    runs = expand_runs(study)
    store = RunStore.at(out)
    done = store.done()
    todo = pending_runs(runs, done, retry_failed)
    finished: dict[str, dict[str, Any]] = {}
    lost = 0
    if progress is not None and todo:
        progress(0, len(todo), {})
    start = time.perf_counter()
    executor: Iterator[Finished] = (
        iter(())
        if not todo
        else on_dask(todo, scheduler, workers)
        if use_dask
        else sequential(todo)
    )
    for count, item in enumerate(executor, start=1):
        if item.stored:
            store.save(item.row)
        else:
            lost += 1
        finished[item.run.run_id] = item.row
        if progress is not None:
            progress(count, len(todo), item.row)
    wall = time.perf_counter() - start
    rows = with_flags([finished.get(run.run_id) or done[run.run_id] for run in runs], study.success)
    summaries = summarize(rows, study)
    result = StudyResult(
        study=study,
        rows=rows,
        summaries=summaries,
        made=len(todo),
        skipped=len(runs) - len(todo),
        lost=lost,
        unreadable=list(store.unreadable),
        wall_time_s=wall,
    )
    result.files = write_outputs(result, Path(out), figures=figures)
    return result


def write_outputs(result: StudyResult, out: Path, figures: bool = True) -> list[Path]:
    """Write the table, the summaries and (with ``figures``) the figures; return the paths."""
    study = result.study
    paths = [write_parquet(results_table(result.rows, study.parameters), out / RESULTS)]
    markdown = f"# {study.name}\n\n{study.description}\n\n" if study.description else ""
    markdown += summary_markdown(result.summaries, study) + "\n"
    (out / SUMMARY_MD).write_text(markdown, encoding="utf-8")
    (out / SUMMARY_JSON).write_text(
        json.dumps([s.as_dict() for s in result.summaries], indent=2) + "\n", encoding="utf-8"
    )
    paths += [out / SUMMARY_MD, out / SUMMARY_JSON]
    if figures:
        from .figures import heatmap_figure, heatmap_parameters, tradeoff_figure

        drawn = [(TRADEOFF_FIGURE, tradeoff_figure(result.rows, study)[0])]
        pair = heatmap_parameters(result.rows, study)
        if pair is not None:
            drawn.append((HEATMAP_FIGURE, heatmap_figure(result.rows, study, pair)[0]))
        paths += save_figures(drawn, out)
    return paths
