"""Studies over many closed-loop runs: scenarios × settings × random tasks, on Dask.

A study file names base scenarios, the parameters to vary and optionally N random reachable
tasks per base (docs/sweep.md); :func:`run_study` makes every run (on a Dask cluster, or in this
process), stores each as it finishes so that an interrupted study resumes, and writes one table
(``results.parquet``), a summary per setting (success rate, medians, percentiles) and figures.
``predik sweep`` is a thin layer over this package. Dask and pyarrow are the ``[sweep]`` extra.

The modules, one job each: :mod:`~predik.sweep.study` (the study file),
:mod:`~predik.sweep.bases` (base scenarios as tables, parameters set by dotted key),
:mod:`~predik.sweep.tasks` (random tasks), :mod:`~predik.sweep.runs` (the run list and run ids),
:mod:`~predik.sweep.execute` (making runs), :mod:`~predik.sweep.store` (the runs done),
:mod:`~predik.sweep.table`, :mod:`~predik.sweep.summary`, :mod:`~predik.sweep.figures` and
:mod:`~predik.sweep.runner` (the whole study).
"""

from __future__ import annotations

from .bases import BUILTIN_FILES, BaseScenario, load_base, set_key
from .execute import execute_run, on_dask, sequential
from .figures import heatmap_figure, tradeoff_figure
from .runner import StudyResult, run_study
from .runs import Run, expand_runs, run_id
from .store import RunStore
from .study import (
    Study,
    Success,
    SummarySettings,
    TaskSampling,
    builtin_studies,
    load_study,
    study_from_dict,
)
from .summary import SettingSummary, success_flags, summarize
from .table import METRIC_COLUMNS, TIMING_COLUMNS, read_parquet, results_table
from .tasks import RandomTask, draw_tasks

__all__ = [
    "BUILTIN_FILES",
    "METRIC_COLUMNS",
    "TIMING_COLUMNS",
    "BaseScenario",
    "RandomTask",
    "Run",
    "RunStore",
    "SettingSummary",
    "Study",
    "StudyResult",
    "Success",
    "SummarySettings",
    "TaskSampling",
    "builtin_studies",
    "draw_tasks",
    "execute_run",
    "expand_runs",
    "heatmap_figure",
    "load_base",
    "load_study",
    "on_dask",
    "read_parquet",
    "results_table",
    "run_id",
    "run_study",
    "sequential",
    "set_key",
    "study_from_dict",
    "success_flags",
    "summarize",
    "tradeoff_figure",
]
