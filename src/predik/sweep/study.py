"""Study files (TOML): what a sweep runs, read and checked into a :class:`Study`.

A study names one or more base scenarios, the parameters to vary (any scenario key by its dotted
path, plus the run keys ``controller`` and ``order``), optional random tasks per base, the
metrics to keep, the success criteria and the summary's settings (docs/sweep.md for the format).
Every key and value is checked when the file is read: a bad one is a
:class:`~predik.exceptions.ScenarioError` whose message names the key (``"[vary] …"``), the
value and what to do. The values themselves are checked by the scenario loader when each run is
built, so that a value the loader refuses becomes that run's error row, not a crash of the study.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ScenarioError
from ..scenarios.loader import SECTIONS
from ..simulation.metrics import METRICS_SCHEMA
from ..validation import check_keys
from .table import METRIC_COLUMNS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

RUN_KEYS: tuple[str, ...] = ("controller", "order")
"""Parameters that are no scenario keys: the controller kind and the order k it runs at."""

SCENARIO_SECTIONS: tuple[str, ...] = SECTIONS
"""The first part of a scenario key's dotted path (docs/scenarios.md)."""

TASK_KINDS: tuple[str, ...] = ("line", "circle", "pose")
"""Random task kinds: a straight line, a circle through the target, a pose (line + rotation)."""

METRIC_NAMES: tuple[str, ...] = tuple(METRICS_SCHEMA["properties"])
"""The metrics a study may keep: the top-level keys of the metrics schema."""

_TOP_KEYS = (
    "name",
    "description",
    "base",
    "metrics",
    "vary",
    "cases",
    "tasks",
    "success",
    "summary",
)
_TASK_KEYS = (
    "count",
    "seed",
    "kinds",
    "min_distance",
    "max_distance",
    "joint_spread",
    "joint_margin",
    "duration",
    "timing",
    "check_points",
)
_SUCCESS_KEYS = ("task_error", "orientation_error", "bound_tolerance")
_SUMMARY_KEYS = ("percentiles", "metrics", "heatmap", "heatmap_metric")
_RANGE_KEYS = ("start", "stop", "num", "step", "scale")
MAX_VALUES = 10_000
"""Most values one parameter may take (a range with a tiny step would otherwise hang)."""

STUDIES_PACKAGE = "predik.sweep.studies"

DEFAULT_SUMMARY_METRICS: tuple[str, ...] = (
    "task_error_max",
    "task_error_rms",
    "orientation_error_max",
    "peak.acceleration",
    "peak.jerk",
    "control_rms",
    "range_usage.rms",
    "cycle_time_s.median",
    "cycle_time_s.p99",
)
"""The columns the summary gives medians and percentiles of, by default."""


@dataclass(frozen=True)
class TaskSampling:
    """The ``[tasks]`` table: N random tasks per base scenario, drawn with a seed.

    Each task moves the end effector from the base's start pose p0 = f(q0) to a target
    p* = f(q*), the forward kinematics of a configuration q* drawn within the joint bounds (so
    the target is reachable by construction) and away from the start.

    Attributes:
        count: Tasks per base scenario.
        seed: Seed of the draw (with the base's name: each base has its own tasks).
        kinds: Task kinds, taken in turn (:data:`TASK_KINDS`).
        min_distance: Smallest ‖p* − p0‖ [m].
        max_distance: Largest ‖p* − p0‖ [m].
        joint_spread: q* within ±joint_spread of q0 on every joint [rad or m].
        joint_margin: q* at least this fraction of each joint's range inside its bounds [-].
        duration: Duration of each task [s]; None: the base task's.
        timing: Timing law, ``"quintic"`` or ``"trapezoidal"``.
        check_points: Points of each path besides its ends checked reachable by inverse
            kinematics within the bounds; a path failing the check is drawn again.
    """

    count: int
    seed: int = 0
    kinds: tuple[str, ...] = ("line",)
    min_distance: float = 0.05
    max_distance: float = 0.5
    joint_spread: float = 0.6
    joint_margin: float = 0.05
    duration: float | None = None
    timing: str = "quintic"
    check_points: int = 8

    def identity(self) -> dict[str, Any]:
        """The settings that decide the tasks drawn (part of each run's id)."""
        return {
            "count": self.count,
            "seed": self.seed,
            "kinds": list(self.kinds),
            "min_distance": self.min_distance,
            "max_distance": self.max_distance,
            "joint_spread": self.joint_spread,
            "joint_margin": self.joint_margin,
            "duration": self.duration,
            "timing": self.timing,
            "check_points": self.check_points,
        }


@dataclass(frozen=True)
class Success:
    """The ``[success]`` table: when a run counts as a success.

    A run succeeds when it raised no error, every bound was kept (each ``violation`` at most
    ``bound_tolerance``), the task error stayed below its tolerance over the whole run (and the
    orientation error, on pose tasks) and the task was completed (its whole path, in time).

    Attributes:
        task_error: Largest accepted ``task_error_max`` [m].
        orientation_error: Largest accepted ``orientation_error_max`` [rad].
        bound_tolerance: Largest accepted excess beyond a bound [rad, rad/s, …].
    """

    task_error: float = 1e-3
    orientation_error: float = 1e-2
    bound_tolerance: float = 1e-6


@dataclass(frozen=True)
class SummarySettings:
    """The ``[summary]`` table.

    Attributes:
        percentiles: Percentiles given besides the median [%].
        metrics: Table columns summarised per setting (flattened metric names).
        heatmap: The two axes of the heat map (parameters, ``base`` or ``task_kind``); empty:
            the first two that vary.
        heatmap_metric: The heat map's value: ``"success"`` (the success rate) or a column of
            ``metrics``, its median.
    """

    percentiles: tuple[float, ...] = (10.0, 90.0)
    metrics: tuple[str, ...] = DEFAULT_SUMMARY_METRICS
    heatmap: tuple[str, ...] = ()
    heatmap_metric: str = "success"


@dataclass(frozen=True)
class Study:
    """A study: base scenarios × settings × tasks (docs/sweep.md).

    Attributes:
        name: The study's name.
        description: One line.
        bases: Base scenarios: built-in names or scenario files (a relative path is read from
            :attr:`folder`).
        vary: Parameter → its values; the settings are the Cartesian product, in file order.
        cases: Settings varied together (one dict each); each is combined with every setting
            of :attr:`vary`. Empty: :attr:`vary` alone.
        tasks: Random tasks per base; None: each base's own task.
        metrics: Top-level metrics kept in the table; empty: all.
        success: The success criteria.
        summary: The summary's settings.
        folder: Folder of the study file (None for a study built in Python).
    """

    name: str
    bases: tuple[str, ...]
    description: str = ""
    vary: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    cases: tuple[dict[str, Any], ...] = ()
    tasks: TaskSampling | None = None
    metrics: tuple[str, ...] = ()
    success: Success = Success()
    summary: SummarySettings = SummarySettings()
    folder: Path | None = None

    @property
    def parameters(self) -> tuple[str, ...]:
        """Every parameter the study sets, in order: those of :attr:`cases`, then :attr:`vary`."""
        keys: dict[str, None] = {}
        for case in self.cases:
            keys.update(dict.fromkeys(case))
        keys.update(dict.fromkeys(self.vary))
        return tuple(keys)


def builtin_studies() -> dict[str, str]:
    """``{name: description}`` of the studies shipped with predik (``predik sweep NAME``)."""
    found = {}
    for entry in sorted(resources.files(STUDIES_PACKAGE).iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text(encoding="utf-8"))
            found[entry.name[: -len(".toml")]] = str(data.get("description", ""))
    return found


def load_study(name_or_path: str | Path) -> Study:
    """A built-in study by name, or a study read from a TOML file.

    Raises:
        ScenarioError: Unknown name, missing or unreadable file, a bad key or value.
    """
    given = str(name_or_path)
    path = Path(given)
    if path.suffix != ".toml" and not path.exists():
        studies = builtin_studies()
        if given not in studies:
            raise ScenarioError(
                f"unknown study {given!r}; built-in studies: {', '.join(studies)} (or give the "
                "path of a study file, .toml)"
            )
        text = resources.files(STUDIES_PACKAGE).joinpath(f"{given}.toml").read_text("utf-8")
        return study_from_dict(tomllib.loads(text), default_name=given)
    if not path.is_file():
        raise ScenarioError(f"study file {given!r} does not exist; give a .toml study file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(f"cannot read study file {given!r}: {error}") from error
    return study_from_dict(data, default_name=path.stem, folder=path.parent)


def study_from_dict(
    data: Mapping[str, Any], default_name: str = "study", folder: Path | None = None
) -> Study:
    """Check the tables of a study file and build the :class:`Study`.

    Args:
        data: The parsed TOML.
        default_name: The name when the file gives none.
        folder: Where relative base paths are read from.

    Raises:
        ScenarioError: An unknown key, a missing ``base``, a parameter that is no scenario key,
            an empty list of values, a bad range or a bad setting of ``[tasks]``,
            ``[success]`` or ``[summary]``; the message names the key.
    """
    check_keys(data, _TOP_KEYS, "the study file")
    name = _text(data, "name", "the study file", default_name)
    description = _text(data, "description", "the study file", "")
    bases = _bases(data.get("base"))
    vary = _vary(_table(data, "vary"))
    cases = _cases(data.get("cases", []))
    for case in cases:
        both = [key for key in case if key in vary]
        if both:
            raise ScenarioError(
                f"{both[0]!r} is set in both [[cases]] and [vary]; set each parameter in one "
                "of them"
            )
    tasks = _tasks(_table(data, "tasks")) if "tasks" in data else None
    metrics = _metrics(data.get("metrics", []))
    success = _success(_table(data, "success"))
    study = Study(
        name=name,
        description=description,
        bases=bases,
        vary=vary,
        cases=cases,
        tasks=tasks,
        metrics=metrics,
        success=success,
        summary=SummarySettings(),
        folder=folder,
    )
    return replace(study, summary=_summary(_table(data, "summary"), study.parameters))


# --- checks of each table ------------------------------------------------------------------


def _table(data: Mapping[str, Any], key: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ScenarioError(f"[{key}] must be a table, got {value!r}")
    return value


def _text(table: Mapping[str, Any], key: str, where: str, default: str) -> str:
    value = table.get(key, default)
    if not isinstance(value, str):
        raise ScenarioError(f"{where} {key} must be a string, got {value!r}")
    return value


def _number(table: Mapping[str, Any], key: str, where: str, default: float) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ScenarioError(f"{where} {key} must be a finite number, got {value!r}")
    return float(value)


def _positive(table: Mapping[str, Any], key: str, where: str, default: float) -> float:
    value = _number(table, key, where, default)
    if value <= 0.0:
        raise ScenarioError(f"{where} {key} must be positive, got {value!r}")
    return value


def _integer(table: Mapping[str, Any], key: str, where: str, default: int, least: int) -> int:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"{where} {key} must be an integer, got {value!r}")
    if value < least:
        raise ScenarioError(f"{where} {key} must be at least {least}, got {value!r}")
    return value


def _bases(value: Any) -> tuple[str, ...]:
    if value is None:
        raise ScenarioError(
            "the study file needs the key 'base': a built-in scenario name (predik scenarios) "
            'or a scenario file, or a list of them, e.g. base = "panda-circle"'
        )
    bases = [value] if isinstance(value, str) else value
    if (
        not isinstance(bases, list)
        or not bases
        or not all(isinstance(b, str) and b.strip() for b in bases)
    ):
        raise ScenarioError(
            f"the study file's base must be a scenario name or file, or a non-empty list of "
            f"them, got {value!r}"
        )
    if len(set(bases)) != len(bases):
        raise ScenarioError(f"the study file's base lists a scenario twice: {bases!r}")
    return tuple(bases)


_SCALAR_KEYS = ("name", "description", "duration", "paper_claims")
"""The scenario file's top-level keys that hold a value, not a table."""


def check_parameter(key: str, where: str) -> None:
    """Refuse a parameter that is neither a run key nor a dotted path into a scenario section.

    Raises:
        ScenarioError: Naming the key and the allowed forms.
    """
    head, _, rest = key.partition(".")
    # A top-level key (``duration``: the simulated time) or a dotted path into a section.
    if key in RUN_KEYS or (head in SCENARIO_SECTIONS and (not rest or all(rest.split(".")))):
        if head in _SCALAR_KEYS and rest:
            raise ScenarioError(
                f"{where} {key!r}: the scenario key {head!r} is no table; write {head!r}"
            )
        return
    raise ScenarioError(
        f"{where} {key!r} is no parameter: give 'controller' (the controller kind), 'order' "
        f"(k) or a scenario key by its dotted path, e.g. 'controller.input_weight' or "
        f"'task.duration' (sections: {', '.join(SCENARIO_SECTIONS)}); quote a dotted key"
    )


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": [1, 2]}}`` → ``{"a.b": [1, 2]}``; a range table ends the descent."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and not ({"start", "stop"} & value.keys()):
            flat.update(_flatten(value, f"{path}."))
        else:
            flat[path] = value
    return flat


def _vary(table: Mapping[str, Any]) -> dict[str, tuple[Any, ...]]:
    vary = {}
    for key, value in _flatten(table).items():
        where = "[vary]"
        check_parameter(key, where)
        if isinstance(value, dict):
            values = parameter_range(value, f"{where} {key}")
        elif isinstance(value, list):
            values = tuple(value)
        else:
            raise ScenarioError(
                f"{where} {key} must be a list of values or a range table "
                f"{{ start, stop, num | step }}, got {value!r}; a single value: [{value!r}]"
            )
        if not values:
            raise ScenarioError(f"{where} {key} has no values; give at least one")
        vary[key] = values
    return vary


def parameter_range(table: Mapping[str, Any], where: str) -> tuple[Any, ...]:
    """The values of a range table, both ends included.

    ``{start, stop, num}`` (``scale = "log"``: geometric) or ``{start, stop, step}``.
    Integers when ``start``, ``stop`` (and ``step``) are integers and every value is whole.

    Raises:
        ScenarioError: A missing or unknown key, both or neither of ``num`` and ``step``, a
            step of the wrong sign, a log range through 0, more than :data:`MAX_VALUES`.
    """
    check_keys(table, _RANGE_KEYS, f"{where} (a range)")
    if ("num" in table) == ("step" in table):
        raise ScenarioError(f"{where} needs exactly one of 'num' and 'step', got {dict(table)}")
    start = _number(table, "start", where, math.nan)
    stop = _number(table, "stop", where, math.nan)
    scale = _text(table, "scale", where, "linear")
    if scale not in ("linear", "log"):
        raise ScenarioError(f"{where} scale must be 'linear' or 'log', got {scale!r}")
    if "num" in table:
        num = _integer(table, "num", where, 0, 1)
        if num > MAX_VALUES:
            raise ScenarioError(f"{where} num must be at most {MAX_VALUES}, got {num}")
        if scale == "log":
            if start <= 0.0 or stop <= 0.0:
                raise ScenarioError(
                    f"{where} a log range needs positive start and stop, got {start!r}, {stop!r}"
                )
            values = np.geomspace(start, stop, num)
        else:
            values = np.linspace(start, stop, num)
    else:
        if scale == "log":
            raise ScenarioError(f"{where} scale = 'log' takes 'num', not 'step'")
        step = _number(table, "step", where, math.nan)
        if step == 0.0 or (stop - start) * step < 0.0:
            raise ScenarioError(
                f"{where} step = {step!r} never goes from {start!r} to {stop!r}; give a step "
                "of the sign of stop − start"
            )
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > MAX_VALUES:
            raise ScenarioError(f"{where} gives {count} values, more than {MAX_VALUES}")
        values = start + step * np.arange(count)
    integral = all(isinstance(table.get(k, 0), int) for k in ("start", "stop", "step"))
    if integral and np.all(values == np.round(values)):
        return tuple(round(v) for v in values)
    return tuple(float(v) for v in values)


def _cases(value: Any) -> tuple[dict[str, Any], ...]:
    if not isinstance(value, list) or not all(isinstance(case, dict) for case in value):
        raise ScenarioError(
            f"cases must be an array of tables ([[cases]]), one setting each, got {value!r}"
        )
    cases = []
    for number, case in enumerate(value, start=1):
        flat = _flatten(case)
        if not flat:
            raise ScenarioError(f"[[cases]] number {number} is empty; give its parameters")
        for key in flat:
            check_parameter(key, f"[[cases]] number {number}:")
        cases.append(flat)
    return tuple(cases)


def _tasks(table: Mapping[str, Any]) -> TaskSampling:
    where = "[tasks]"
    check_keys(table, _TASK_KEYS, where)
    if "count" not in table:
        raise ScenarioError(f"{where} needs the key 'count': the number of tasks per base")
    kinds = table.get("kinds", ["line"])
    if not isinstance(kinds, list) or not kinds or any(k not in TASK_KINDS for k in kinds):
        raise ScenarioError(
            f"{where} kinds must be a non-empty list of {', '.join(TASK_KINDS)}, got {kinds!r}"
        )
    min_distance = _positive(table, "min_distance", where, 0.05)
    max_distance = _positive(table, "max_distance", where, 0.5)
    if max_distance < min_distance:
        raise ScenarioError(
            f"{where} max_distance = {max_distance!r} is below min_distance = "
            f"{min_distance!r}; give max_distance ≥ min_distance"
        )
    timing = _text(table, "timing", where, "quintic")
    if timing not in ("quintic", "trapezoidal"):
        raise ScenarioError(f"{where} timing must be 'quintic' or 'trapezoidal', got {timing!r}")
    margin = _number(table, "joint_margin", where, 0.05)
    if not 0.0 <= margin < 0.5:
        raise ScenarioError(f"{where} joint_margin must be in [0, 0.5), got {margin!r}")
    return TaskSampling(
        count=_integer(table, "count", where, 0, 1),
        seed=_integer(table, "seed", where, 0, 0),
        kinds=tuple(kinds),
        min_distance=min_distance,
        max_distance=max_distance,
        joint_spread=_positive(table, "joint_spread", where, 0.6),
        joint_margin=margin,
        duration=_positive(table, "duration", where, 1.0) if "duration" in table else None,
        timing=timing,
        check_points=_integer(table, "check_points", where, 8, 0),
    )


def _metrics(value: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(name, str) for name in value):
        raise ScenarioError(f"metrics must be a list of metric names, got {value!r}")
    for name in value:
        if name not in METRIC_NAMES:
            raise ScenarioError(
                f"metrics: unknown metric {name!r}; the metrics: {', '.join(METRIC_NAMES)}"
            )
    return tuple(value)


def _success(table: Mapping[str, Any]) -> Success:
    where = "[success]"
    check_keys(table, _SUCCESS_KEYS, where)
    default = Success()
    return Success(
        task_error=_positive(table, "task_error", where, default.task_error),
        orientation_error=_positive(table, "orientation_error", where, default.orientation_error),
        bound_tolerance=_positive(table, "bound_tolerance", where, default.bound_tolerance),
    )


def _summary(table: Mapping[str, Any], parameters: tuple[str, ...]) -> SummarySettings:
    where = "[summary]"
    check_keys(table, _SUMMARY_KEYS, where)
    default = SummarySettings()
    percentiles = table.get("percentiles", list(default.percentiles))
    if (
        not isinstance(percentiles, list)
        or any(isinstance(p, bool) or not isinstance(p, int | float) for p in percentiles)
        or any(not 0.0 <= p <= 100.0 for p in percentiles)
    ):
        raise ScenarioError(
            f"{where} percentiles must be a list of numbers in [0, 100], got {percentiles!r}"
        )
    metrics = table.get("metrics", list(default.metrics))
    if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
        raise ScenarioError(f"{where} metrics must be a list of column names, got {metrics!r}")
    for name in metrics:
        if name not in METRIC_COLUMNS:
            raise ScenarioError(
                f"{where} metrics: unknown column {name!r}; the metric columns: "
                f"{', '.join(METRIC_COLUMNS)}"
            )
    heatmap = table.get("heatmap", [])
    if not isinstance(heatmap, list) or len(heatmap) not in (0, 2):
        raise ScenarioError(
            f"{where} heatmap must name two parameters of the study, got {heatmap!r}"
        )
    for key in heatmap:
        if key not in (*parameters, "base", "task_kind"):
            raise ScenarioError(
                f"{where} heatmap: {key!r} is neither a parameter of the study "
                f"({', '.join(parameters) or 'none'}) nor 'base' or 'task_kind'"
            )
    heatmap_metric = _text(table, "heatmap_metric", where, "success")
    if heatmap_metric != "success" and heatmap_metric not in metrics:
        raise ScenarioError(
            f"{where} heatmap_metric must be 'success' or one of [summary] metrics, got "
            f"{heatmap_metric!r}"
        )
    return SummarySettings(
        percentiles=tuple(float(p) for p in percentiles),
        metrics=tuple(metrics),
        heatmap=tuple(heatmap),
        heatmap_metric=heatmap_metric,
    )
