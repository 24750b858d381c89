"""The run list of a study: bases × settings × tasks, each run with a stable id.

A run's id is a hash of what decides its result: the base (as the study names it, and its
tables: an edited base file gives new ids), the parameters and, for a random task, the
``[tasks]`` settings and the task's number. The same run
has the same id in every study that contains it, so a folder of results can be resumed by a
study that was extended.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..exceptions import ScenarioError
from .bases import BaseScenario, load_base, scenario_data
from .study import Study
from .tasks import draw_tasks

SUCCESS_METRICS: tuple[str, ...] = (
    "violation",
    "task_error_max",
    "orientation_error_max",
    "task_progress",
    "interrupted",
)
"""The metrics the success flags read: always kept, whatever the study's ``metrics``."""

ID_LENGTH = 16
"""Hexadecimal digits of a run id (64 bits of SHA-256)."""


@dataclass(frozen=True)
class Run:
    """One closed-loop run of a study: everything a worker needs to make it.

    Attributes:
        run_id: The hash of its base, parameters and task (:func:`run_id`).
        base: The base as the study names it.
        parameters: Parameter → value (the run keys ``controller`` and ``order`` included).
        data: The scenario tables of the run (the base's, task replaced, parameters set).
        base_dir: Folder of the base's file (its relative paths); None for a built-in.
        default_name: The scenario's name when its tables give none.
        task: The random task's number, or None for the base's own task.
        task_kind: The random task's kind, or None.
        task_target: Its target p* [m], or None.
        keep: The top-level metrics kept (empty: all).
    """

    run_id: str
    base: str
    parameters: dict[str, Any]
    data: dict[str, Any]
    base_dir: str | None = None
    default_name: str = "scenario"
    task: int | None = None
    task_kind: str | None = None
    task_target: list[float] | None = None
    keep: tuple[str, ...] = field(default=())

    @property
    def controller(self) -> str:
        """The controller kind (parameter ``controller``; default ``"predictive"``)."""
        return str(self.parameters.get("controller", "predictive"))

    @property
    def order(self) -> int | None:
        """The order k (parameter ``order``); None: the kind's default (the scenario's, or 1)."""
        value: int | None = self.parameters.get("order")
        return value

    def identity(self) -> dict[str, Any]:
        """The columns that say which run this is (and its parameters, ``param.<key>``)."""
        row: dict[str, Any] = {
            "run_id": self.run_id,
            "base": self.base,
            "task": self.task,
            "task_kind": self.task_kind,
            "task_target": self.task_target,
        }
        row.update({f"param.{key}": value for key, value in self.parameters.items()})
        return row


def run_id(
    base: str,
    parameters: Mapping[str, Any],
    task: Mapping[str, Any] | None,
    tables: Mapping[str, Any] | None = None,
) -> str:
    """The hash of a run: SHA-256 of its canonical JSON, :data:`ID_LENGTH` hex digits.

    Args:
        base: The base as the study names it.
        parameters: The run's parameters.
        task: The random task's settings and number (None: the base's own task).
        tables: The base scenario's tables: a base file edited since (another obstacle,
            another bound) gives other ids, so that resuming does not keep its old results.
    """
    identity: dict[str, Any] = {"base": base, "parameters": dict(parameters), "task": task}
    if tables is not None:
        identity["tables"] = tables
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:ID_LENGTH]


def settings(study: Study) -> list[dict[str, Any]]:
    """The study's settings: each case (or none) with each combination of ``[vary]``, in order."""
    cases = study.cases or ({},)
    combos = list(itertools.product(*study.vary.values()))
    return [
        {**case, **dict(zip(study.vary, combo, strict=True))} for case in cases for combo in combos
    ]


def _keep(study: Study) -> tuple[str, ...]:
    if not study.metrics:
        return ()
    return tuple(dict.fromkeys((*study.metrics, *SUCCESS_METRICS)))


def expand_runs(study: Study) -> list[Run]:
    """Every run of the study, bases outermost, then settings, then tasks.

    Each base is built once here (a base that cannot be built stops the study before any run),
    and its random tasks are drawn (:func:`~predik.sweep.tasks.draw_tasks`).

    Raises:
        ScenarioError: A base that cannot be read or built, tasks that cannot be drawn, a run
            listed twice (a value repeated in ``[vary]``, or two equal cases).
    """
    runs: list[Run] = []
    keep = _keep(study)
    chosen = settings(study)
    for label in study.bases:
        base = load_base(label, study.folder)
        scenario = base.scenario()  # the base itself must build
        if study.tasks is None:
            runs += [_run(base, parameters, None, keep) for parameters in chosen]
            continue
        tasks = draw_tasks(label, scenario, study.tasks)
        for parameters in chosen:
            for task in tasks:
                identity = {**study.tasks.identity(), "index": task.index}
                runs.append(
                    Run(
                        run_id=run_id(label, parameters, identity, base.data),
                        base=label,
                        parameters=parameters,
                        data=scenario_data(base.data, parameters, task.tables),
                        base_dir=base.base_dir,
                        default_name=base.default_name,
                        task=task.index,
                        task_kind=task.kind,
                        task_target=task.target.tolist(),
                        keep=keep,
                    )
                )
    seen: dict[str, Run] = {}
    for run in runs:
        if run.run_id in seen:
            raise ScenarioError(
                f"the study lists the run {run.parameters!r} on base {run.base!r} twice (a "
                "value repeated in [vary], or two equal [[cases]]); list each once"
            )
        seen[run.run_id] = run
    return runs


def _run(base: BaseScenario, parameters: dict[str, Any], task: None, keep: tuple[str, ...]) -> Run:
    return Run(
        run_id=run_id(base.label, parameters, task, base.data),
        base=base.label,
        parameters=parameters,
        data=scenario_data(base.data, parameters, None),
        base_dir=base.base_dir,
        default_name=base.default_name,
        keep=keep,
    )
