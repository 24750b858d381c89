"""Scenario files (TOML): the format of README.md "Scenario files", read into a Scenario.

Sections: ``[robot]`` and ``[task]`` are required; ``[bounds]``, ``[initial]``,
``[controller]`` and ``[options]`` are optional, every key having a default. Every key and value
is checked when the file is loaded, those of ``[options.*]`` and ``solver_settings`` included:
an unknown key, a value of the wrong type (``true`` or ``"1"`` where a number belongs) or a
meaningless one (a joint that can never move) is a :class:`~predik.exceptions.ScenarioError`
whose message starts with the section (``"[task] radius must be …"``). The robot and task types
are the tables :data:`_ROBOT_TYPES` and :data:`_TASK_TYPES` at the end of this module
(``"urdf"`` and ``"pose"`` with the [robots] extra); users add their own with
:func:`register_robot_type` / :func:`register_task_type`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..controllers.predictive import PredictiveConfig
from ..controllers.tuning import Tuning
from ..costs.base import Cost
from ..costs.terms import MinimumEffort
from ..exceptions import InvalidInputError, PredikError, ScenarioError
from ..limits.bounds import DERIVATIVE_NAMES, JointBounds, check_position_magnitude
from ..qp.solvers import check_settings
from ..robots.base import Robot, joint_names
from ..robots.initial import closest_configuration
from ..robots.planar import PlanarArm
from ..simulation.physics import PlantOptions
from ..tasks.orientation import as_rotation, rpy_matrix
from ..tasks.paths import Circle, Line, Path, Waypoints
from ..tasks.reference import CartesianReference
from ..tasks.task import PositionTask, Task
from ..tasks.timing import Quintic, TimingLaw, Trapezoidal
from ..timegrid import TimeGrid
from ..validation import (
    FloatArray,
    as_flag,
    as_float_array,
    as_integer,
    as_number,
    as_table,
    as_text,
    check_keys,
    located,
)
from .baselines import OPTION_KINDS as _OPTION_KINDS
from .baselines import check_options
from .builtin import builtin_scenarios, get_builtin
from .lazy import names, resolve
from .obstacles import build_collision
from .posture import resolve_reference, resolve_weight
from .scenario import _REGISTERED_CONTROLLERS, Scenario, assumed_bounds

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

SECTIONS: tuple[str, ...] = (
    "name",
    "description",
    "duration",
    "paper_claims",
    "robot",
    "task",
    "bounds",
    "initial",
    "controller",
    "options",
    "plant",
    "obstacles",
    "collision",
)
"""The top-level keys and tables of a scenario file (docs/scenarios.md)."""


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


def require(table: Mapping[str, Any], key: str, where: str) -> Any:
    """``table[key]`` or a :class:`ScenarioError` saying it is missing."""
    if key not in table:
        raise ScenarioError(f"{where} needs the key {key!r}")
    return table[key]


def _typed(
    check: Callable[[str, Any], Any], table: Mapping[str, Any], key: str, where: str, default: Any
) -> Any:
    """``check(name, table[key])`` (``default`` when missing: None means required)."""
    value = table.get(key, default)
    if value is None:
        raise ScenarioError(f"{where} needs the key {key!r}")
    with located(where):
        return check(key, value)


def number(table: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
    """``table[key]`` as a float; a bool, a string or a missing required key is an error."""
    return float(_typed(as_number, table, key, where, default))


def integer(table: Mapping[str, Any], key: str, where: str, default: int | None = None) -> int:
    """``table[key]`` as an int; a float (2.9), a bool or a string is an error."""
    return int(_typed(as_integer, table, key, where, default))


def flag(table: Mapping[str, Any], key: str, where: str, default: bool) -> bool:
    """``table[key]`` as a bool (true / false only)."""
    return bool(_typed(as_flag, table, key, where, default))


def text(table: Mapping[str, Any], key: str, where: str, default: str | None = None) -> str:
    """``table[key]`` as a string."""
    return str(_typed(as_text, table, key, where, default))


def per_joint(value: Any, n: int, name: str, positive: bool = False) -> np.ndarray:
    """A scalar (for every joint) or a list of n numbers; ±inf allowed.

    Args:
        value: The TOML value.
        n: Number of joints.
        name: ``"[section] key"``, for messages.
        positive: Refuse a value below 0 (a symmetric bound ±value: a negative one would
            read as min > max; 0 is refused by :class:`JointBounds`, naming the joint that can
            never move).
    """
    if isinstance(value, bool | str):
        raise ScenarioError(f"{name} must be a number or a list of {n} numbers, got {value!r}")
    try:
        limits = as_float_array(name, value, allow_inf=True)
        if limits.ndim == 0:
            limits = np.full(n, float(limits))
        limits = as_float_array(name, limits, (n,), allow_inf=True)
    except InvalidInputError as error:
        raise ScenarioError(f"{error} (one value per joint, or a single number)") from error
    if positive and (limits < 0.0).any():
        i = int(np.argmax(limits < 0.0))
        raise ScenarioError(
            f"{name} must not be negative (it bounds to ± the value), got {limits[i]} for "
            f"joint {i + 1}; give the size of the bound"
        )
    return limits


def load_scenario(name_or_path: str | FilePath) -> Scenario:
    """A built-in scenario by name, or a scenario read from a TOML file.

    Args:
        name_or_path: A built-in name (:func:`builtin_scenarios`) or the path of a TOML file.

    Raises:
        ScenarioError: Unknown name, missing or unreadable file, malformed content.
    """
    given = str(name_or_path)
    if not given.strip():
        raise ScenarioError(
            f"no scenario given ({given!r}); give a built-in name "
            f"({', '.join(builtin_scenarios())}) or the path of a TOML file"
        )
    if given in builtin_scenarios():
        return get_builtin(given)
    path = FilePath(given)
    if path.suffix != ".toml" and not _exists(path):
        return get_builtin(given)  # raises with the list of built-ins
    data = _parse(path)
    if not data:
        raise ScenarioError(
            f"scenario file {given!r} is empty; a scenario needs a [robot] and a [task] table "
            "(docs/scenarios.md)"
        )
    return scenario_from_dict(data, default_name=path.stem, base_dir=path.parent)


MAX_FILE_BYTES = 16 * 2**20
"""Largest scenario file read [bytes]: scenario files are a few kB (a long waypoint list a few
MB); the limit keeps ``predik run /dev/zero`` from filling the memory."""


def _exists(path: FilePath) -> bool:
    """``path.exists()``, or a :class:`ScenarioError` where the check itself fails.

    ``Path.exists`` raises instead of answering for a name longer than the file system allows
    (ENAMETOOLONG) or a folder without search permission (EACCES).
    """
    try:
        return path.exists()
    except OSError as error:
        raise ScenarioError(
            f"cannot read scenario file {str(path)!r}: {error.strerror or error}"
        ) from error


def _read(path: FilePath) -> str:
    """The text of ``path`` (UTF-8, a byte-order mark dropped), at most MAX_FILE_BYTES long."""
    with path.open("rb") as file:
        content = file.read(MAX_FILE_BYTES + 1)
    if len(content) > MAX_FILE_BYTES:
        raise ScenarioError(
            f"scenario file {str(path)!r} is larger than {MAX_FILE_BYTES // 2**20} MB; a "
            "scenario file is a short TOML text file"
        )
    return content.decode("utf-8-sig")


def _parse(path: FilePath) -> Table:
    """The tables of a scenario file (a UTF-8 byte-order mark is dropped)."""
    name = str(path)
    if not _exists(path):
        raise ScenarioError(f"scenario file {name!r} does not exist")
    if path.is_dir():
        raise ScenarioError(f"{name!r} is a directory, not a scenario file; give a .toml file")
    try:
        return tomllib.loads(_read(path))
    except UnicodeDecodeError as error:
        raise ScenarioError(
            f"scenario file {name!r} is not UTF-8 text (byte {error.object[error.start]:#04x} "
            f"at offset {error.start}); a scenario file is a TOML text file"
        ) from error
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(f"cannot read scenario file {name!r}: {error}") from error


def scenario_from_dict(
    data: Mapping[str, Any], default_name: str = "scenario", base_dir: FilePath | None = None
) -> Scenario:
    """Build a scenario from the parsed TOML tables (docs/scenarios.md for the format).

    Every key and value is checked here, those of ``[options.*]`` and ``solver_settings``
    included, so that a file that loads runs with every controller kind.
    """
    check_keys(data, SECTIONS, "the scenario file")
    top = "the scenario file's"
    try:
        robot_table = dict(_table(data, "robot", required=True))
        if base_dir is not None:
            robot_table.setdefault("base_dir", str(base_dir))
        with located("[robot]"):
            robot, default_bounds = _build_robot(robot_table)
        bounds_table = _table(data, "bounds")
        with located("[bounds]"):
            bounds, given = _build_bounds(bounds_table, robot, default_bounds)
        task_table = _table(data, "task", required=True)
        with located("[task]"):
            task_table = relative_task(task_table, robot, _start_q(data, task_table, robot))
            task = _build_task(task_table, robot)
            task.check_workspace()
        controller = _table(data, "controller")
        urdf = robot_table.get("type") == "urdf"
        with located("[controller]"):
            tuning, predictive = _build_controller(controller, robot, bounds, urdf)
        _check_duration(task, tuning)
        with located("[initial]"):
            q0 = _initial_configuration(_table(data, "initial"), robot, task, bounds, tuning)
        with located("[controller]"):
            tuning, predictive = _with_posture(controller, tuning, predictive, q0, bounds, urdf)
        # A real robot's reflexes bound its acceleration: k = 1 bounds the command's rate on
        # URDF robots unless the file says otherwise (the paper's planar formulation does not).
        rate_limit = flag(controller, "velocity_rate_limit", "[controller]", urdf)
        scenario = Scenario(
            name=text(data, "name", top, default_name),
            description=text(data, "description", top, ""),
            robot=robot,
            task=task,
            bounds=bounds,
            q0=q0,
            tuning=tuning,
            predictive=predictive,
            options=_option_tables(_table(data, "options")),
            velocity_rate_limit=rate_limit,
            paper_claims=flag(data, "paper_claims", top, False),
            assumed_bounds=assumed_bounds(robot, bounds, given),
            duration=number(data, "duration", top) if "duration" in data else None,
        )
        scenario.collision = build_collision(
            data.get("obstacles"),
            _table(data, "collision") if "collision" in data else None,
            robot,
            None if base_dir is None else FilePath(base_dir),
        )
        if "plant" in data:  # plant = "mujoco", or a [plant] table with noise and delay
            with located("[plant]"):
                scenario.plant = PlantOptions.from_value(data["plant"])
        check_options(scenario)
        return scenario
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
        raise ScenarioError(f"[{key}] must be a table, got {value!r}")
    return value


def _check_duration(task: Task, tuning: Tuning) -> None:
    """Refuse a task over before the first cycle ends: no controller could follow it."""
    if task.duration < tuning.sample_time:
        raise ScenarioError(
            f"[task] duration = {task.duration!r} s is shorter than [controller] sample_time = "
            f"{tuning.sample_time!r} s: the task would be over before the first cycle ends; "
            "lengthen the duration or shorten the sample time"
        )


def _option_tables(options: Table) -> Table:
    """``[options]``: one table per controller kind that reads options.

    predik's kinds with options (:data:`predik.scenarios.baselines.OPTION_KINDS`) are checked
    by building them (:func:`~predik.scenarios.baselines.check_options`); the tables of the
    kinds users register are theirs to check.
    """
    readers = (*_OPTION_KINDS, *_REGISTERED_CONTROLLERS)
    for kind, table in options.items():
        if not isinstance(table, dict):
            raise ScenarioError(
                f"[options] {kind} must be a table ([options.{kind}]) of the settings of the "
                f"controller {kind!r}, got {table!r}"
            )
        if kind not in readers:
            raise ScenarioError(
                f"[options.{kind}] is read by no controller; the tables allowed: "
                f"{', '.join(f'[options.{name}]' for name in readers)} (the predictive "
                "controller's settings are the [controller] keys)"
            )
    return dict(options)


def _typed_builder(
    table: Table, what: str, default: str, builtin: Mapping[str, Any], registered: Mapping[str, Any]
) -> tuple[Any, Table]:
    """The builder of ``table["type"]`` (a user's registered type first) and the other keys.

    Raises:
        ScenarioError: An unknown type, with the available ones listed.
    """
    kind = text(table, "type", f"[{what}]", default)
    entry = registered.get(kind) or builtin.get(kind)
    if entry is None:
        available = sorted(names(builtin, registered))
        raise ScenarioError(f"unknown {what} type {kind!r}; available: {', '.join(available)}")
    return resolve(entry, f"{what} type {kind!r}"), {k: v for k, v in table.items() if k != "type"}


def _build_robot(table: Table) -> tuple[Robot, JointBounds | None]:
    builder, rest = _typed_builder(table, "robot", "planar", _ROBOT_TYPES, _REGISTERED_ROBOT_TYPES)
    robot: tuple[Robot, JointBounds | None] = builder(rest)
    return robot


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


def _build_bounds(
    table: Table, robot: Robot, defaults: JointBounds | None
) -> tuple[JointBounds, dict[str, set[int]]]:
    """The bounds of ``[bounds]`` over the robot's defaults, and the joints it sets.

    A value is a number (every joint), a list (one per joint) or a table ``{joint name =
    value}`` that sets the named joints and keeps the defaults of the others.

    Returns:
        The bounds, and ``{derivative name: indices of the joints the table sets}``.
    """
    check_keys(table, _bound_keys(), "[bounds]")
    n = robot.n_joints
    names = joint_names(robot)
    values: dict[str, Any] = {}
    given: dict[str, set[int]] = {}
    for d, name in enumerate(DERIVATIVE_NAMES):
        if defaults is not None:
            lo, hi = (np.array(side) for side in defaults.of(d))
        else:
            lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
        if name in table:
            if f"{name}_min" in table or f"{name}_max" in table:
                raise ScenarioError(f"[bounds] gives {name!r} together with {name}_min/_max")
            joints, limit = _bound_values(table[name], hi, names, f"[bounds] {name}", True)
            lo[joints], hi[joints] = -limit[joints], limit[joints]
            given.setdefault(name, set()).update(joints)
        for side, current in (("min", lo), ("max", hi)):
            key = f"{name}_{side}"
            if key in table:
                joints, limit = _bound_values(table[key], current, names, f"[bounds] {key}")
                current[joints] = limit[joints]
                given.setdefault(name, set()).update(joints)
        values[f"{name}_min"], values[f"{name}_max"] = lo, hi
    return JointBounds(**values), given


def _bound_values(
    value: Any, default: FloatArray, names: tuple[str, ...], where: str, positive: bool = False
) -> tuple[list[int], FloatArray]:
    """The joints a bound sets and the values per joint (``default`` where it sets none)."""
    n = len(names)
    if not isinstance(value, dict):
        return list(range(n)), per_joint(value, n, where, positive)
    unknown = [key for key in value if key not in names]
    if unknown:
        raise ScenarioError(
            f"{where} names the joint {unknown[0]!r}, which the robot does not have; its joints: "
            f"{', '.join(names)}"
        )
    joints = [names.index(key) for key in value]
    limits = np.array(default, dtype=float)
    for key, i in zip(value, joints, strict=True):
        if isinstance(value[key], bool | str | list | dict):
            raise ScenarioError(f"{where}.{key} must be a number, got {value[key]!r}")
        limits[i] = per_joint(value[key], 1, f"{where}.{key}")[0]
        if positive and limits[i] < 0.0:
            raise ScenarioError(
                f"{where}.{key} must not be negative (it bounds to ± the value), got "
                f"{limits[i]}; give the size of the bound"
            )
    return joints, limits


_PATH_KEYS = {
    "circle": ("center", "radius", "start_angle", "turns", "basis"),
    "line": ("start", "end"),
    "waypoints": ("points",),
}
_TIMING_KEYS = ("timing", "duration", "acceleration_time")


def build_path(table: Table, where: str = "[task]") -> Path:
    """The path of a task table: ``path = "circle" | "line" | "waypoints"`` and its keys."""
    kind = _path_kind(table, where)
    if kind == "circle":
        options = {key: table[key] for key in ("start_angle", "turns", "basis") if key in table}
        return Circle(require(table, "center", where), require(table, "radius", where), **options)
    if kind == "line":
        return Line(require(table, "start", where), require(table, "end", where))
    return Waypoints(require(table, "points", where))


def _path_kind(table: Table, where: str) -> str:
    kind = text(table, "path", where, "circle")
    if kind not in _PATH_KEYS:
        raise ScenarioError(f"unknown path {kind!r} in {where}; available: {', '.join(_PATH_KEYS)}")
    return kind


def build_timing(table: Table, where: str = "[task]") -> TimingLaw:
    """The timing law of a task table: ``timing = "trapezoidal" | "quintic"``."""
    kind = text(table, "timing", where, "trapezoidal")
    duration = number(table, "duration", where)
    if kind == "trapezoidal":
        return Trapezoidal(duration, number(table, "acceleration_time", where, duration / 6.0))
    if kind == "quintic":
        if "acceleration_time" in table:
            raise ScenarioError(
                f"{where} acceleration_time applies to timing = 'trapezoidal' only; remove it"
            )
        return Quintic(duration)
    raise ScenarioError(f"unknown timing {kind!r} in {where}; available: trapezoidal, quintic")


def path_keys(table: Table, where: str = "[task]") -> tuple[str, ...]:
    """Keys a task table may hold for its path and timing law."""
    return ("path", *_PATH_KEYS[_path_kind(table, where)], *_TIMING_KEYS)


RELATIVE_TO = ("world", "start")
"""Values of ``[task] relative_to``: coordinates in the world, or offsets from the start pose."""
FRAMES = ("world", "tool")
"""Values of ``[task] frame``: the axes of the offsets, the world's or the tool's at the start."""


def _start_q(data: Mapping[str, Any], task: Table, robot: Robot) -> FloatArray | None:
    """``[initial] q`` when the task is relative to the start pose (None otherwise)."""
    if task.get("relative_to", "world") != "start":
        return None
    initial = _table(data, "initial")
    if "q" not in initial:
        raise ScenarioError(
            "[task] relative_to = 'start' needs [initial] q: the start pose is the end "
            "effector's pose at that configuration"
        )
    with located("[initial]"):
        return as_float_array("q", initial["q"], (robot.n_joints,))


def relative_task(table: Table, robot: Robot, q0: FloatArray | None) -> Table:
    """The task table in world coordinates: ``relative_to`` and ``frame`` applied and removed.

    With ``relative_to = "start"`` the points (``center``, ``start``, ``end``, ``points``) are
    offsets d from the end effector's start position p0 = f(q0): p = p0 + R d, with R = I for
    ``frame = "world"`` (world axes) and R = R0, the start orientation, for ``frame = "tool"``
    (the tool's axes at the start); a circle's ``basis`` turns with R; a line's ``start``
    defaults to the start pose. A pose task's orientations (``orientation``/``rpy``, and
    ``orientation_end``/``rpy_end``) are rotations relative to R0: about the tool's axes
    (R0 R_rel) for ``frame = "tool"``, about the world's (R_rel R0) for ``"world"``; without
    one the start orientation is kept.

    Args:
        table: The ``[task]`` table.
        robot: The robot (a ``frame_pose`` method for ``frame = "tool"`` and orientations).
        q0: The start configuration (``[initial] q``); needed with ``relative_to = "start"``.

    Raises:
        ScenarioError: An unknown ``relative_to`` or ``frame``, ``frame`` without
            ``relative_to = "start"``, a tool frame on a robot without orientation, or an
            offset of the wrong shape.
    """
    where = "[task]"
    relative_to = text(table, "relative_to", where, "world")
    frame = text(table, "frame", where, "world")
    if relative_to not in RELATIVE_TO:
        raise ScenarioError(
            f"{where} relative_to must be {' or '.join(map(repr, RELATIVE_TO))}, got "
            f"{relative_to!r}"
        )
    if frame not in FRAMES:
        raise ScenarioError(
            f"{where} frame must be {' or '.join(map(repr, FRAMES))}, got {frame!r}"
        )
    rest = {key: value for key, value in table.items() if key not in ("relative_to", "frame")}
    if relative_to == "world":
        if "frame" in table:
            raise ScenarioError(
                f"{where} frame applies to relative_to = 'start' only (world coordinates have "
                "the world's axes); add relative_to = 'start' or remove frame"
            )
        return rest
    if q0 is None:  # pragma: no cover - scenario_from_dict reads [initial] q first
        raise ScenarioError(f"{where} relative_to = 'start' needs the start configuration")
    p0, R0 = _start_pose(robot, q0)
    if frame == "tool" and R0 is None:
        raise ScenarioError(
            f"{where} frame = 'tool' needs a robot with an orientation (type 'urdf'); "
            f"{robot!r} has a position only: use frame = 'world'"
        )
    axes = np.eye(p0.size) if frame == "world" or R0 is None else R0

    def moved(key: str, value: Any, shape: tuple[int | None, ...]) -> list[Any]:
        offsets = as_float_array(key, value, shape)
        return (p0 + offsets @ axes.T).tolist()

    dim = (p0.size,)
    kind = text(rest, "path", where, "circle")
    if kind == "line":  # from the start pose unless it says otherwise
        rest["start"] = moved("start", rest.get("start", np.zeros(p0.size)), dim)
    for key, many in _RELATIVE_POINTS.get(kind, {}).items():
        if key in rest:
            rest[key] = moved(key, rest[key], (None, p0.size) if many else dim)
    if kind == "circle" and "basis" in rest:  # directions: turned, not moved
        rest["basis"] = (as_float_array("basis", rest["basis"], (2, p0.size)) @ axes.T).tolist()
    if R0 is not None:
        _relative_orientations(rest, R0, frame)
    return rest


# path kind: {key of a point or of points: whether it holds several points}
_RELATIVE_POINTS: dict[str, dict[str, bool]] = {
    "line": {"end": False},
    "circle": {"center": False},
    "waypoints": {"points": True},
}


def _start_pose(robot: Robot, q0: FloatArray) -> tuple[FloatArray, FloatArray | None]:
    """p0 [m] and R0 (None for a robot without orientation) of the end effector at q0."""
    frame_pose = getattr(robot, "frame_pose", None)
    if callable(frame_pose):
        p0, R0 = frame_pose(q0)
        return np.asarray(p0, dtype=float), np.asarray(R0, dtype=float)
    return np.asarray(robot.position(q0), dtype=float), None


def _relative_orientations(table: Table, R0: FloatArray, frame: str) -> None:
    """Orientations relative to R0 made absolute in place (R0 kept for a pose without one)."""
    for matrix_key, rpy_key in (("orientation", "rpy"), ("orientation_end", "rpy_end")):
        if matrix_key in table and rpy_key in table:
            raise ScenarioError(f"[task] gives both {matrix_key!r} and {rpy_key!r}")
        if rpy_key in table:
            relative = rpy_matrix(as_float_array(rpy_key, table.pop(rpy_key), (3,)))
        elif matrix_key in table:
            relative = as_rotation(matrix_key, table[matrix_key])
        elif matrix_key == "orientation" and table.get("type") == "pose":
            relative = np.eye(3)  # keep the start orientation
        else:
            continue
        absolute = R0 @ relative if frame == "tool" else relative @ R0
        table[matrix_key] = absolute.tolist()


def _build_task(table: Table, robot: Robot) -> Task:
    builder, rest = _typed_builder(table, "task", "position", _TASK_TYPES, _REGISTERED_TASK_TYPES)
    task: Task = builder(rest, robot)
    return task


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
    "range_reference",
    "velocity_rate_limit",
    *_SHARED,
    *_PASSED_THROUGH,
)
# The tables of `grid`: the key that names a form, and the keys of that form.
_GRID_FORMS: dict[str, tuple[str, ...]] = {
    "factor": ("n_control", "factor"),
    "step_starts": ("step_starts", "prediction_times"),
    "control_ends": ("control_ends", "prediction_times"),
    "n_prediction": ("n_control", "n_prediction", "prediction_horizon", "control_horizon"),
}


_GRID_LISTS = {"step_starts", "control_ends", "prediction_times"}  # the keys holding times [s]


def _build_grid(value: Any, sample_time: float, tail: Any, urdf: bool = False) -> TimeGrid:
    if value == "four-step" or (value is None and urdf):
        return TimeGrid.four_step(sample_time, tail)  # URDF robots' default
    if value is None or value == "table1":
        return TimeGrid.table1(sample_time, tail)
    if value == "doubling":
        return TimeGrid.doubling(sample_time, tail)
    if not isinstance(value, dict):
        raise ScenarioError(
            f"[controller] grid must be 'table1', 'four-step', 'doubling' or a table, got {value!r}"
        )
    where = "[controller.grid]"
    form = next((key for key in _GRID_FORMS if key in value), None)
    if form is None:
        shown = "; ".join(" + ".join(keys) for keys in _GRID_FORMS.values())
        raise ScenarioError(f"{where} must give the keys of one grid form: {shown}; got {value!r}")
    # A key of another form would be silently ignored: refuse it.
    check_keys(value, _GRID_FORMS[form], f"{where} (the form with {form!r})")
    with located(where):
        return _grid_of_form(form, value, sample_time, tail)


def _grid_of_form(form: str, value: Table, sample_time: float, tail: Any) -> TimeGrid:
    where = "[controller.grid]"
    for key in _GRID_LISTS & value.keys():  # a bad list is named before a missing key
        as_float_array(key, value[key])
    if form == "factor":
        n_control = integer(value, "n_control", where)
        return TimeGrid.growing(sample_time, n_control, number(value, "factor", where), tail)
    if form == "step_starts":
        times = require(value, "prediction_times", where)
        return TimeGrid.from_step_starts(value["step_starts"], times, sample_time, tail)
    if form == "control_ends":
        return TimeGrid(
            sample_time, value["control_ends"], require(value, "prediction_times", where), tail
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
        for key in ("input_weight", "range_weight", "range_reference"):
            if key in table:
                raise ScenarioError(
                    f"{where} {key} applies to cost = 'joint-range' only; remove it"
                )
        return MinimumEffort()
    raise ScenarioError(f"{where} unknown cost {name!r}; available: joint-range, minimum-effort")


_PARSERS: dict[str, Callable[[Table, str, str], Any]] = {
    "clik_gain": lambda t, k, w: number(t, k, w),
    "relinearize": lambda t, k, w: integer(t, k, w),
    "rate_limit": lambda t, k, w: flag(t, k, w, False),
    "soft_beyond_control_horizon": lambda t, k, w: flag(t, k, w, True),
    "solver": lambda t, k, w: text(t, k, w, "daqp"),
    "solver_settings": lambda t, k, w: dict(_typed(as_table, t, k, w, None)),
    "start_tolerance": lambda t, k, w: number(t, k, w),
    "task_penalty": lambda t, k, w: number(t, k, w),
}


def _build_controller(
    table: Table, robot: Robot, bounds: JointBounds, urdf: bool
) -> tuple[Tuning, PredictiveConfig]:
    """The scenario's shared tuning and its predictive controller, from ``[controller]``.

    q̄ is set once the initial configuration is known (:func:`_with_posture`); W here:
    ``range_weight``, by default ``"range"`` on URDF robots and ``"identity"`` (the paper's)
    on the others (:mod:`predik.scenarios.posture`).
    """
    check_keys(table, _CONTROLLER_KEYS, "[controller]")
    where = "[controller]"
    n = robot.n_joints
    sample_time = number(table, "sample_time", where, 1e-3)
    tail = text(table, "tail", where, "viable" if urdf else "zero")
    weight = table.get("range_weight", "range" if urdf else "identity")
    reference = table.get("range_reference")
    if reference is not None and not isinstance(reference, str):
        resolve_reference(reference, bounds.mid_range, bounds, where)  # named before q0's search
    tuning = Tuning(
        sample_time=sample_time,
        input_weight=number(table, "input_weight", where, 5e-3),
        range_weight=resolve_weight(weight, robot, bounds, where),
        **{key: _PARSERS[key](table, key, where) for key in _SHARED if key in table},
    )
    tuning.weight_matrix(n)  # W has the arm's shape
    check_settings(tuning.solver, tuning.solver_settings)
    options = {key: _PARSERS[key](table, key, where) for key in _PASSED_THROUGH if key in table}
    predictive = PredictiveConfig.from_tuning(
        tuning,
        order=integer(table, "order", where, 2),
        grid=_build_grid(table.get("grid"), sample_time, tail, urdf),
        cost=_build_cost(table, tuning),
        **options,
    )
    return tuning, predictive


def _with_posture(
    table: Table,
    tuning: Tuning,
    predictive: PredictiveConfig,
    q0: FloatArray,
    bounds: JointBounds,
    urdf: bool,
) -> tuple[Tuning, PredictiveConfig]:
    """The tuning with q̄ of ``range_reference``, the joint-range cost rebuilt with it.

    ``range_reference`` defaults to ``"initial"`` on URDF robots, else ``"mid-range"``.
    """
    where = "[controller]"
    value = table.get("range_reference", "initial" if urdf else "mid-range")
    tuning = replace(tuning, range_reference=resolve_reference(value, q0, bounds, where))
    if text(table, "cost", where, "joint-range") == "joint-range":
        predictive = replace(predictive, cost=tuning.cost())
    return tuning, predictive


def _initial_configuration(
    table: Table, robot: Robot, task: Task, bounds: JointBounds, tuning: Tuning
) -> np.ndarray:
    """``[initial] q`` (within the position bounds), or the one found on the task's start.

    The search accepts a configuration within the controllers' ``start_tolerance`` of the start:
    the start check they make (:func:`~predik.tasks.task.check_initial_error`).
    """
    check_keys(table, ("q",), "[initial]")
    if "q" in table:
        q = as_float_array("q", table["q"], (robot.n_joints,))
        check_position_magnitude("q", q)
        bounds.check_state(q, 1)
        return q
    finder = getattr(task, "initial_configuration", None)
    if callable(finder):
        return np.asarray(finder(bounds, tuning.start_tolerance), dtype=float)
    if isinstance(task, PositionTask):
        start = task.reference.evaluate(0.0)[0]
        if len(task.position_rows) != robot.position_dim:
            raise ScenarioError("[initial] q is required when the task selects axes")
        return closest_configuration(robot, start, bounds, tolerance=tuning.start_tolerance)
    raise ScenarioError("[initial] q is required for this task type")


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
