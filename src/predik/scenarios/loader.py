"""Scenario files (TOML): the format of README.md "Scenario files", read into a Scenario.

Sections: ``[robot]`` and ``[task]`` are required; ``[bounds]``, ``[initial]``,
``[controller]`` and ``[options]`` are optional, every key having a default. Unknown keys are
an error that names the key. The robot and task types are the tables :data:`_ROBOT_TYPES` and
:data:`_TASK_TYPES` at the end of this module (``"urdf"`` and ``"pose"`` with the [robots]
extra); users add their own with :func:`register_robot_type` / :func:`register_task_type`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..controllers.predictive import PredictiveConfig
from ..controllers.tuning import Tuning
from ..costs.base import Cost
from ..costs.terms import MinimumEffort
from ..exceptions import InvalidInputError, PredikError, ScenarioError
from ..limits.bounds import DERIVATIVE_NAMES, JointBounds
from ..robots.base import Robot
from ..robots.initial import closest_configuration
from ..robots.planar import PlanarArm
from ..tasks.paths import Circle, Line, Path, Waypoints
from ..tasks.reference import CartesianReference
from ..tasks.task import PositionTask, Task
from ..tasks.timing import Quintic, TimingLaw, Trapezoidal
from ..timegrid import TimeGrid
from ..validation import as_float_array
from .builtin import builtin_scenarios, get_builtin
from .lazy import names, resolve
from .scenario import Scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

Table = dict[str, Any]
RobotBuilder = Callable[[Table], tuple[Robot, JointBounds | None]]
TaskBuilder = Callable[[Table, Robot], Task]

# Users' own types (register_*); predik's are the tables at the end of this module.
_REGISTERED_ROBOT_TYPES: dict[str, RobotBuilder] = {}
_REGISTERED_TASK_TYPES: dict[str, TaskBuilder] = {}

_SECTIONS = ("name", "description", "robot", "task", "bounds", "initial", "controller", "options")


def register_robot_type(name: str, builder: RobotBuilder) -> None:
    """Add a ``[robot] type``: ``builder(table) -> (robot, default bounds or None)``.

    Args:
        name: The value of ``type``; one of predik's (``"planar"``, ``"urdf"``) is replaced.
        builder: Called with the ``[robot]`` table without its ``type`` key.
    """
    _REGISTERED_ROBOT_TYPES[name] = builder


def register_task_type(name: str, builder: TaskBuilder) -> None:
    """Add a ``[task] type``: ``builder(table, robot) -> task``.

    Args:
        name: The value of ``type``; one of predik's (``"position"``, ``"pose"``) is replaced.
        builder: Called with the ``[task]`` table without its ``type`` key, and the robot.
    """
    _REGISTERED_TASK_TYPES[name] = builder


def check_keys(table: Mapping[str, Any], allowed: tuple[str, ...], where: str) -> None:
    """Raise :class:`ScenarioError` naming the first key of ``table`` not in ``allowed``."""
    for key in table:
        if key not in allowed:
            raise ScenarioError(
                f"unknown key {key!r} in {where}; allowed keys: {', '.join(allowed)}"
            )


def require(table: Mapping[str, Any], key: str, where: str) -> Any:
    """``table[key]`` or a :class:`ScenarioError` saying it is missing."""
    if key not in table:
        raise ScenarioError(f"{where} needs the key {key!r}")
    return table[key]


def number(table: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
    """``table[key]`` as a float; a bool, a string or a missing required key is an error."""
    value = table.get(key, default)
    if value is None:
        raise ScenarioError(f"{where} needs the key {key!r}")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{key} in {where} must be a number, got {value!r}")
    return float(value)


def integer(table: Mapping[str, Any], key: str, where: str, default: int | None = None) -> int:
    """``table[key]`` as an int; a float (2.9), a bool or a string is an error."""
    value = table.get(key, default)
    if value is None:
        raise ScenarioError(f"{where} needs the key {key!r}")
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"{key} in {where} must be an integer, got {value!r}")
    return value


def flag(table: Mapping[str, Any], key: str, where: str, default: bool) -> bool:
    """``table[key]`` as a bool (true / false only)."""
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise ScenarioError(f"{key} in {where} must be true or false, got {value!r}")
    return value


def text(table: Mapping[str, Any], key: str, where: str, default: str) -> str:
    """``table[key]`` as a string."""
    value = table.get(key, default)
    if not isinstance(value, str):
        raise ScenarioError(f"{key} in {where} must be a string, got {value!r}")
    return value


def per_joint(value: Any, n: int, name: str) -> np.ndarray:
    """A scalar (for every joint) or a list of n numbers; ±inf allowed."""
    if isinstance(value, bool | str):
        raise ScenarioError(f"{name} must be a number or a list of {n} numbers, got {value!r}")
    if isinstance(value, int | float):
        return np.full(n, float(value))
    try:
        return as_float_array(name, value, (n,), allow_inf=True)
    except InvalidInputError as error:
        raise ScenarioError(f"{error} (one value per joint, or a single number)") from error


def load_scenario(name_or_path: str | FilePath) -> Scenario:
    """A built-in scenario by name, or a scenario read from a TOML file.

    Args:
        name_or_path: A built-in name (:func:`builtin_scenarios`) or the path of a TOML file.

    Raises:
        ScenarioError: Unknown name, missing or unreadable file, malformed content.
    """
    text = str(name_or_path)
    if text in builtin_scenarios():
        return get_builtin(text)
    path = FilePath(text)
    if path.suffix != ".toml" and not path.exists():
        return get_builtin(text)  # raises with the list of built-ins
    if not path.is_file():
        raise ScenarioError(f"scenario file {text!r} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(f"cannot read scenario file {text!r}: {error}") from error
    return scenario_from_dict(data, default_name=path.stem, base_dir=path.parent)


def scenario_from_dict(
    data: Mapping[str, Any], default_name: str = "scenario", base_dir: FilePath | None = None
) -> Scenario:
    """Build a scenario from the parsed TOML tables (see README.md for the format)."""
    check_keys(data, _SECTIONS, "the scenario file")
    try:
        robot_table = dict(_table(data, "robot", required=True))
        if base_dir is not None:
            robot_table.setdefault("base_dir", str(base_dir))
        robot, default_bounds = _build_robot(robot_table)
        bounds = _build_bounds(_table(data, "bounds"), robot.n_joints, default_bounds)
        task = _build_task(_table(data, "task", required=True), robot)
        task.check_workspace()
        tuning, predictive = _build_controller(_table(data, "controller"), robot.n_joints)
        q0 = _initial_configuration(_table(data, "initial"), robot, task, bounds)
        return Scenario(
            name=str(data.get("name", default_name)),
            description=str(data.get("description", "")),
            robot=robot,
            task=task,
            bounds=bounds,
            q0=q0,
            tuning=tuning,
            predictive=predictive,
            options=dict(_table(data, "options")),
        )
    except ScenarioError:
        raise
    except PredikError as error:
        raise ScenarioError(f"invalid scenario: {error}") from error


def _table(data: Mapping[str, Any], key: str, required: bool = False) -> Table:
    value = data.get(key)
    if value is None:
        if required:
            raise ScenarioError(f"the scenario file needs a [{key}] table")
        return {}
    if not isinstance(value, dict):
        raise ScenarioError(f"[{key}] must be a table, got {type(value).__name__}")
    return value


def _build_robot(table: Table) -> tuple[Robot, JointBounds | None]:
    kind = str(table.get("type", "planar"))
    entry = _REGISTERED_ROBOT_TYPES.get(kind) or _ROBOT_TYPES.get(kind)
    if entry is None:
        available = sorted(names(_ROBOT_TYPES, _REGISTERED_ROBOT_TYPES))
        raise ScenarioError(f"unknown robot type {kind!r}; available: {', '.join(available)}")
    builder = resolve(entry, f"robot type {kind!r}")
    return builder({k: v for k, v in table.items() if k != "type"})


def _planar(table: Table) -> tuple[Robot, JointBounds | None]:
    check_keys(table, ("link_lengths", "base_dir"), "[robot] (type 'planar')")
    return PlanarArm(require(table, "link_lengths", "[robot] (type 'planar')")), None


def _bound_keys() -> tuple[str, ...]:
    keys: list[str] = []
    for name in DERIVATIVE_NAMES:
        keys += [f"{name}_min", f"{name}_max"]
        if name != "position":
            keys.append(name)
    return tuple(keys)


def _build_bounds(table: Table, n: int, defaults: JointBounds | None) -> JointBounds:
    check_keys(table, _bound_keys(), "[bounds]")
    values: dict[str, Any] = {}
    for d, name in enumerate(DERIVATIVE_NAMES):
        if defaults is not None:
            lo, hi = defaults.of(d)
        else:
            lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
        if name in table:
            if f"{name}_min" in table or f"{name}_max" in table:
                raise ScenarioError(f"[bounds] gives {name!r} together with {name}_min/_max")
            limit = per_joint(table[name], n, f"[bounds] {name}")
            lo, hi = -limit, limit
        if f"{name}_min" in table:
            lo = per_joint(table[f"{name}_min"], n, f"[bounds] {name}_min")
        if f"{name}_max" in table:
            hi = per_joint(table[f"{name}_max"], n, f"[bounds] {name}_max")
        values[f"{name}_min"], values[f"{name}_max"] = lo, hi
    return JointBounds(**values)


_PATH_KEYS = {
    "circle": ("center", "radius", "start_angle", "turns", "basis"),
    "line": ("start", "end"),
    "waypoints": ("points",),
}
_TIMING_KEYS = ("timing", "duration", "acceleration_time")


def build_path(table: Table, where: str = "[task]") -> Path:
    """The path of a task table: ``path = "circle" | "line" | "waypoints"`` and its keys."""
    kind = str(table.get("path", "circle"))
    if kind not in _PATH_KEYS:
        raise ScenarioError(f"unknown path {kind!r} in {where}; available: {', '.join(_PATH_KEYS)}")
    args = {key: table[key] for key in _PATH_KEYS[kind] if key in table}
    if kind == "circle":
        return Circle(
            require(table, "center", where),
            require(table, "radius", where),
            **{k: v for k, v in args.items() if k not in ("center", "radius")},
        )
    if kind == "line":
        return Line(require(table, "start", where), require(table, "end", where))
    return Waypoints(require(table, "points", where))


def build_timing(table: Table, where: str = "[task]") -> TimingLaw:
    """The timing law of a task table: ``timing = "trapezoidal" | "quintic"``."""
    kind = text(table, "timing", where, "trapezoidal")
    duration = number(table, "duration", where)
    if kind == "trapezoidal":
        return Trapezoidal(duration, number(table, "acceleration_time", where, duration / 6.0))
    if kind == "quintic":
        if "acceleration_time" in table:
            raise ScenarioError(f"acceleration_time in {where} applies to 'trapezoidal' only")
        return Quintic(duration)
    raise ScenarioError(f"unknown timing {kind!r} in {where}; available: trapezoidal, quintic")


def path_keys(table: Table) -> tuple[str, ...]:
    """Keys a task table may hold for its path and timing law."""
    kind = str(table.get("path", "circle"))
    return ("path", *_PATH_KEYS.get(kind, ()), *_TIMING_KEYS)


def _build_task(table: Table, robot: Robot) -> Task:
    kind = str(table.get("type", "position"))
    entry = _REGISTERED_TASK_TYPES.get(kind) or _TASK_TYPES.get(kind)
    if entry is None:
        available = sorted(names(_TASK_TYPES, _REGISTERED_TASK_TYPES))
        raise ScenarioError(f"unknown task type {kind!r}; available: {', '.join(available)}")
    builder = resolve(entry, f"task type {kind!r}")
    return builder({k: v for k, v in table.items() if k != "type"}, robot)


def _position_task(table: Table, robot: Robot) -> Task:
    check_keys(table, (*path_keys(table), "axes"), "[task] (type 'position')")
    reference = CartesianReference(build_path(table), build_timing(table))
    return PositionTask(robot, reference, table.get("axes"))


_SHARED = (  # [controller] keys that are Tuning fields of the same name
    "clik_gain",
    "solver",
    "solver_settings",
    "start_tolerance",
    "task_penalty",
)
_PASSED_THROUGH = (  # [controller] keys that are PredictiveConfig fields of the same name
    "relinearize",
    "rate_limit",
    "soft_beyond_control_horizon",
)
_CONTROLLER_KEYS = (
    "order",
    "sample_time",
    "grid",
    "tail",
    "cost",
    "input_weight",
    "range_weight",
    *_SHARED,
    *_PASSED_THROUGH,
)
_GRID_KEYS = (
    "step_starts",
    "control_ends",
    "prediction_times",
    "n_control",
    "n_prediction",
    "prediction_horizon",
    "control_horizon",
    "factor",
)


def _build_grid(value: Any, sample_time: float, tail: Any) -> TimeGrid:
    if value is None or value == "table1":
        return TimeGrid.table1(sample_time, tail)
    if value == "doubling":
        return TimeGrid.doubling(sample_time, tail)
    if not isinstance(value, dict):
        raise ScenarioError(
            f"[controller] grid must be 'table1', 'doubling' or a table, got {value!r}"
        )
    check_keys(value, _GRID_KEYS, "[controller.grid]")
    where = "[controller.grid]"
    if "factor" in value:
        n_control = integer(value, "n_control", where)
        return TimeGrid.growing(sample_time, n_control, number(value, "factor", where), tail)
    if "prediction_times" in value:
        if "step_starts" in value:
            return TimeGrid.from_step_starts(
                value["step_starts"], value["prediction_times"], sample_time, tail
            )
        return TimeGrid(
            sample_time,
            require(value, "control_ends", "[controller.grid]"),
            value["prediction_times"],
            tail,
        )
    return TimeGrid.geometric(
        sample_time,
        integer(value, "n_control", where),
        integer(value, "n_prediction", where),
        number(value, "prediction_horizon", where),
        number(value, "control_horizon", where) if "control_horizon" in value else None,
        tail,
    )


def _build_cost(table: Table, tuning: Tuning) -> Cost | None:
    """The predictive controller's cost: None for the tuning's (38)+(41), or another one."""
    where = "[controller]"
    name = text(table, "cost", where, "joint-range")
    if name == "joint-range":
        return None
    if name == "minimum-effort":
        for key in ("input_weight", "range_weight"):
            if key in table:
                raise ScenarioError(f"{key} in {where} applies to cost = 'joint-range' only")
        return MinimumEffort()
    raise ScenarioError(f"unknown cost {name!r}; available: joint-range, minimum-effort")


_PARSERS: dict[str, Callable[[Table, str, str], Any]] = {
    "clik_gain": lambda t, k, w: number(t, k, w),
    "relinearize": lambda t, k, w: integer(t, k, w),
    "rate_limit": lambda t, k, w: flag(t, k, w, False),
    "soft_beyond_control_horizon": lambda t, k, w: flag(t, k, w, True),
    "solver": lambda t, k, w: text(t, k, w, "daqp"),
    "solver_settings": lambda t, k, w: dict(_table(t, k)),
    "start_tolerance": lambda t, k, w: number(t, k, w),
    "task_penalty": lambda t, k, w: number(t, k, w),
}


def _build_controller(table: Table, n: int) -> tuple[Tuning, PredictiveConfig]:
    """The scenario's shared tuning and its predictive controller, from ``[controller]``."""
    check_keys(table, _CONTROLLER_KEYS, "[controller]")
    where = "[controller]"
    sample_time = number(table, "sample_time", where, 1e-3)
    tail = text(table, "tail", where, "zero")
    tuning = Tuning(
        sample_time=sample_time,
        input_weight=number(table, "input_weight", where, 5e-3),
        range_weight=table.get("range_weight"),
        **{key: _PARSERS[key](table, key, where) for key in _SHARED if key in table},
    )
    tuning.weight_matrix(n)  # W has the arm's shape
    options = {key: _PARSERS[key](table, key, where) for key in _PASSED_THROUGH if key in table}
    predictive = PredictiveConfig.from_tuning(
        tuning,
        order=integer(table, "order", where, 2),
        grid=_build_grid(table.get("grid"), sample_time, tail),
        cost=_build_cost(table, tuning),
        **options,
    )
    return tuning, predictive


def _initial_configuration(
    table: Table, robot: Robot, task: Task, bounds: JointBounds
) -> np.ndarray:
    check_keys(table, ("q",), "[initial]")
    if "q" in table:
        try:
            return as_float_array("[initial] q", table["q"], (robot.n_joints,))
        except InvalidInputError as error:
            raise ScenarioError(str(error)) from error
    finder = getattr(task, "initial_configuration", None)
    if callable(finder):
        return np.asarray(finder(bounds), dtype=float)
    if isinstance(task, PositionTask):
        start = task.reference.evaluate(0.0)[0]
        if len(task.position_rows) != robot.position_dim:
            raise ScenarioError("[initial] q is required when the task selects axes")
        return closest_configuration(robot, start, bounds)
    raise InvalidInputError("[initial] q is required for this task type")


# name: builder, or "module:function" of the [robots] extra, imported on first use
# (predik.scenarios.lazy).
_ROBOT_TYPES: dict[str, RobotBuilder | str] = {
    "planar": _planar,
    "urdf": "predik.scenarios.robots:urdf_robot",
}
_TASK_TYPES: dict[str, TaskBuilder | str] = {
    "position": _position_task,
    "pose": "predik.scenarios.robots:pose_task",
}
