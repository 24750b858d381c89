"""The metrics contract (docs/design.md, "Metrics"): typed records computed in one place.

A run's metrics are a :class:`RunMetrics` (nested ``TypedDict`` records: plain, JSON-ready
dicts whose keys, types and units are declared here). They are

- computed by :func:`compute_metrics`, the one function behind :func:`~predik.simulate`,
  ``predik run --json`` and every entry of ``predik compare``'s ``metrics.json``;
- described by :data:`METRICS_SCHEMA`, a JSON Schema generated from the records (field
  descriptions and units come from their ``Doc`` annotations);
- shown by :func:`render_metrics`, one list of columns (:data:`TABLE_COLUMNS`) that gives both
  the command line's table and ``metrics.md``.

Adding a metric: declare the field in its record (type and ``Doc`` with the unit) and compute it
in :func:`compute_metrics`; the schema follows, and mypy reports a declared key that is not
computed. Add a :class:`Column` to :data:`TABLE_COLUMNS` to show it in the tables too.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, TypedDict, get_args, get_origin, get_type_hints

import numpy as np

from ..collision.avoidance import CollisionAvoidance
from ..cycle.ladder import Level
from ..limits.bounds import DERIVATIVE_NAMES, JointBounds
from ..tasks.task import Task
from ..validation import FloatArray
from .log import RunLog


@dataclass(frozen=True)
class Doc:
    """What a metrics field means, with its unit; becomes the field's schema ``description``.

    Attributes:
        text: One sentence, the unit in brackets (``"[m]"``).
    """

    text: str


@dataclass(frozen=True)
class Keys:
    """The fixed keys of a ``dict[str, V]`` field, made required properties in the schema.

    Attributes:
        names: The keys, in order.
    """

    names: tuple[str, ...]


LEVEL_NAMES: tuple[str, ...] = tuple(level.name.lower() for level in Level)
"""The keys of ``levels``: each :class:`~predik.cycle.ladder.Level`, lower-case."""


class _RequiredViolation(TypedDict):
    """Largest excess beyond each bound over all samples and joints (0: none)."""

    position: Annotated[float, Doc("Largest excess beyond a position bound [rad].")]
    velocity: Annotated[float, Doc("Largest excess beyond a velocity bound [rad/s].")]
    acceleration: Annotated[
        float,
        Doc(
            "Largest excess beyond an acceleration bound [rad/s²] (for k = 1: of the finite "
            "difference of the commanded velocity)."
        ),
    ]


class Violation(_RequiredViolation, total=False):
    """Largest excess beyond each bound over all samples and joints (0: none).

    ``jerk`` is there when some joint has a finite jerk bound.
    """

    jerk: Annotated[
        float,
        Doc(
            "Largest excess beyond a jerk bound [rad/s³] (for k ≤ 2: of the finite difference "
            "of the acceleration); present when some joint has a finite jerk bound."
        ),
    ]


class Peak(TypedDict):
    """Largest absolute value over all samples and joints (derivatives above k: differences)."""

    velocity: Annotated[float, Doc("Peak |q̇| [rad/s].")]
    acceleration: Annotated[float, Doc("Peak |q̈| [rad/s²].")]
    jerk: Annotated[float, Doc("Peak |q⃛| [rad/s³].")]


class Latency(TypedDict):
    """How long after its period began each command was written [s]."""

    median: Annotated[float, Doc("Median over the cycles [s].")]
    p99: Annotated[float, Doc("99th percentile over the cycles [s].")]
    max: Annotated[float, Doc("Largest [s].")]


class TimingStats(Latency):
    """Statistics of a per-cycle time (NaN when no cycle was run)."""

    first: Annotated[float, Doc("First cycle [s] (set-up included).")]


class QPSize(TypedDict):
    """Size of a cycle's QP (all 0 for controllers without one)."""

    variables: Annotated[int, Doc("Decision variables.")]
    equalities: Annotated[int, Doc("Equality rows.")]
    inequalities: Annotated[int, Doc("Inequality rows (two-sided rows counted once).")]


class TimeScaling(TypedDict):
    """Progress along the task when the controller slows it down (docs/design.md, "Fallbacks")."""

    min: Annotated[float, Doc("Smallest progress rate [-] (1: never slowed).")]
    final_delay_s: Annotated[
        float, Doc("Lag of the task clock behind the time at the end of the run [s].")
    ]


class RangeUsage(TypedDict):
    """How far the joints stray from q̄: |q − q̄| over the half range, per joint and sample."""

    rms: Annotated[
        float,
        Doc(
            "RMS over samples and joints [-] (0: at q̄ throughout; with q̄ mid-range 1 is a "
            "bound), joints held by a range narrower than 1e-12 left out; NaN when no joint "
            "has a finite position range."
        ),
    ]
    max: Annotated[float, Doc("Largest over samples and joints [-].")]


class AssumedBound(TypedDict):
    """A bound that no source gave (not the URDF, a datasheet or the scenario): predik's guess."""

    joint: Annotated[str, Doc("Joint name (the URDF's; 'joint i' for robots without names).")]
    derivative: Annotated[str, Doc("The bounded derivative: 'acceleration' or 'jerk'.")]
    value: Annotated[
        float, Doc("The symmetric bound assumed [rad/s² or m/s², rad/s³ or m/s³: see unit].")
    ]
    unit: Annotated[str, Doc("Its unit, by joint type ('rad/s²', 'm/s²', …).")]


class _RequiredMetrics(TypedDict):
    """The keys of every run (see :class:`RunMetrics`)."""

    scenario: Annotated[str, Doc("Scenario name ('' when run without one).")]
    controller: Annotated[str, Doc("Controller name (predictive, local-qp, pinv, pink, ...).")]
    order: Annotated[int, Doc("k: the command is q^(k).")]
    cycles: Annotated[int, Doc("Control cycles run.")]
    duration_s: Annotated[float, Doc("Simulated time, cycles × T [s].")]
    task_error_max: Annotated[
        float, Doc("Largest end-effector position error against the reference [m].")
    ]
    task_error_rms: Annotated[float, Doc("RMS of the end-effector position error [m].")]
    task_progress: Annotated[
        float,
        Doc(
            "Fraction of the task done at the end of the run [-], 0..1: the path's progress "
            "s at the task clock (behind the time when the controller slowed the task down)."
        ),
    ]
    violation: Annotated[Violation, Doc("Largest excess beyond each bound (0: none).")]
    peak: Annotated[Peak, Doc("Peak absolute joint derivatives.")]
    range_usage: Annotated[
        RangeUsage,
        Doc("Distance from the joint-range objective's q̄, normalised by the half ranges."),
    ]
    control_rms: Annotated[
        float,
        Doc("RMS of the applied command u = q^(k) over cycles and joints [rad/s^k]."),
    ]
    fallback_cycles: Annotated[int, Doc("Cycles not solved at the nominal level.")]
    levels: Annotated[
        dict[str, int],
        Doc("Cycles per level of the controller (nominal, soft_tail, ...)."),
        Keys(LEVEL_NAMES),
    ]
    cycle_time_s: Annotated[TimingStats, Doc("Whole control cycle, build and solve [s].")]
    solve_time_s: Annotated[TimingStats, Doc("Time inside the QP solver per cycle [s].")]
    qp: Annotated[QPSize, Doc("Size of the cycle's QP.")]
    time_scaling: Annotated[TimeScaling, Doc("Slowing of the task along its path.")]
    interrupted: Annotated[
        bool, Doc("True if the run was stopped early (the metrics cover the cycles run).")
    ]
    saturated_cycles: Annotated[
        int, Doc("Cycles with some joint's command u = q^(k) at its bound (within 1e-9).")
    ]
    assumed_bounds: Annotated[
        list[AssumedBound],
        Doc(
            "The bounds of the run that predik assumed, one entry per joint and derivative "
            "(empty: every bound came from the URDF, a datasheet or the scenario)."
        ),
    ]


class RealtimeStats(TypedDict):
    """The paced loop's timing (``predik run --realtime``)."""

    deadline_misses: Annotated[
        int, Doc("Cycles whose command was written more than one period after it began.")
    ]
    latency_s: Annotated[Latency, Doc("Delay from a period's start to its command [s].")]


class _RealtimeMetrics(TypedDict, total=False):
    """The key of runs paced on the wall clock (see :class:`RunMetrics`)."""

    realtime: Annotated[
        RealtimeStats, Doc("Deadline misses and latency of the paced loop (--realtime only).")
    ]


class _OrientationMetrics(TypedDict, total=False):
    """The keys of runs on tasks with orientation rows (see :class:`RunMetrics`)."""

    orientation_error_max: Annotated[
        float, Doc("Largest end-effector orientation error (pose tasks only) [rad].")
    ]
    orientation_error_rms: Annotated[
        float, Doc("RMS of the end-effector orientation error (pose tasks only) [rad].")
    ]


class _StreamingMetrics(TypedDict, total=False):
    """The keys of runs on streamed targets (see :class:`RunMetrics`)."""

    target_error_max: Annotated[
        float,
        Doc(
            "Largest end-effector position error against the raw latest target of the stream "
            "(streaming tasks only; task_error_* is against the generated reference) [m]."
        ),
    ]
    target_error_rms: Annotated[
        float, Doc("RMS of the position error against the raw latest target [m].")
    ]


class PlantMetrics(TypedDict, total=False):
    """The keys of the plant that executed the commands (see :class:`RunMetrics`).

    ``plant`` is in every run's metrics; the other two only in runs on a physics plant
    (``--plant mujoco``, :func:`plant_metrics`).
    """

    plant: Annotated[
        str,
        Doc(
            "The plant that executed the commands: 'integrator' (exact) or 'mujoco' "
            "(physics, under a joint-level controller)."
        ),
    ]
    torque_peak_ratio: Annotated[
        float,
        Doc("Peak |τ| over τ_max, the largest over the joints [-] (1: at an effort limit)."),
    ]
    command_tracking_error_max: Annotated[
        float,
        Doc(
            "Largest |q_measured − q_command| at the end of a period, over periods and "
            "joints [rad or m]."
        ),
    ]


class CollisionMetrics(TypedDict, total=False):
    """The keys of runs on scenarios with obstacles (see :class:`RunMetrics`)."""

    clearance_min: Annotated[
        float,
        Doc(
            "Smallest distance over the run between any checked pair (robot body and "
            "obstacle, or two robot bodies), at every sample [m]; negative: they overlapped."
        ),
    ]
    clearance_margin: Annotated[
        float, Doc("The scenario's collision margin: the distance to keep [m].")
    ]
    clearance_pair: Annotated[
        str, Doc("The pair at the smallest distance (e.g. 'link 2 – sphere 1').")
    ]
    clearance_time_s: Annotated[float, Doc("When the smallest distance occurred [s].")]


class _OptionalMetrics(
    _OrientationMetrics,
    _RealtimeMetrics,
    _StreamingMetrics,
    PlantMetrics,
    CollisionMetrics,
    total=False,
):
    """The keys only some runs have."""


class RunMetrics(_RequiredMetrics, _OptionalMetrics):
    """The metrics of one run (docs/design.md, "Metrics"), as written by ``predik run --json``.

    A plain dict at run time: ``metrics["peak"]["acceleration"]``. Every key is present but
    ``orientation_error_max`` and ``orientation_error_rms``, which only tasks with orientation
    rows have, ``realtime``, which only runs paced on the wall clock have,
    ``target_error_max`` and ``target_error_rms``, which only streaming tasks have, and
    ``violation["jerk"]``, present when a jerk bound is, and ``torque_peak_ratio`` and
    ``command_tracking_error_max``, which only runs on a physics plant have (``plant`` is
    always computed, optional in the schema for files written before it), and the
    ``clearance_*`` keys, which only runs among obstacles have. Field meanings and
    units are in the annotations and in :data:`METRICS_SCHEMA`.
    """


def joint_profiles(log: RunLog) -> dict[int, FloatArray]:
    """q, q̇, q̈ and q⃛ per sample, ``{d: (samples, n)}`` for d = 0..3.

    Derivatives below k are the logged states (N + 1 samples); d = k is the applied input
    (N samples, one per cycle); higher derivatives are backward finite differences of the one
    below, starting from rest (``(x_i - x_{i-1}) / T``).
    """
    k, T = log.order, log.sample_time
    profiles: dict[int, FloatArray] = {d: log.state[:, :, d] for d in range(k)}
    profiles[k] = log.command
    for d in range(k + 1, 4):
        below = profiles[d - 1]
        profiles[d] = np.diff(below, axis=0, prepend=np.zeros((1, below.shape[1]))) / T
    return profiles


def bound_violations(profiles: dict[int, FloatArray], bounds: JointBounds) -> Violation:
    """Largest excess beyond each bound over all samples and joints (0 if none)."""
    result = {}
    for d, name in enumerate(DERIVATIVE_NAMES[:3]):
        lo, hi = bounds.of(d)
        values = profiles[d]
        excess = np.maximum(values - hi, lo - values)
        result[name] = float(max(0.0, np.nanmax(excess))) if values.size else 0.0
    violation = Violation(
        position=result["position"],
        velocity=result["velocity"],
        acceleration=result["acceleration"],
    )
    lo, hi = bounds.of(3)
    if np.isfinite(lo).any() or np.isfinite(hi).any():
        jerk = profiles[3]
        excess = np.maximum(jerk - hi, lo - jerk)
        violation["jerk"] = float(max(0.0, np.nanmax(excess))) if jerk.size else 0.0
    return violation


HELD_RANGE = 1e-12
"""A position range narrower than this [rad or m] holds its joint: ``range_usage`` leaves it out."""


def range_usage(positions: FloatArray, bounds: JointBounds, reference: FloatArray) -> RangeUsage:
    """|q − q̄| over the half range of each joint, RMS and largest over samples and joints.

    Joints with an infinite position range are left out (NaN when none is finite), and so are
    joints held in place (a range narrower than :data:`HELD_RANGE`): dividing by a half range
    of 1e-320 rad would overflow.
    """
    lo, hi = bounds.of(0)
    finite = np.isfinite(lo) & np.isfinite(hi) & (hi - lo >= HELD_RANGE)
    if not finite.any() or positions.size == 0:
        nan = float("nan")
        return RangeUsage(rms=nan, max=nan)
    half = 0.5 * (hi[finite] - lo[finite])
    usage = np.abs(positions[:, finite] - reference[finite]) / half
    return RangeUsage(rms=_rms(usage), max=float(usage.max()))


def saturated_cycles(log: RunLog, bounds: JointBounds, tolerance: float = 1e-9) -> int:
    """Cycles in which some joint's command u = q^(k) lies at its bound (within tolerance)."""
    lo, hi = bounds.of(log.order)
    command = log.command
    at_bound = (command >= hi - tolerance) | (command <= lo + tolerance)
    return int(np.count_nonzero(at_bound.any(axis=1)))


def plant_metrics(
    torque_peak: FloatArray, effort_limit: FloatArray, tracking_error: FloatArray
) -> PlantMetrics:
    """The metrics of a run executed by a physics plant.

    Args:
        torque_peak: Peak |τ| of each joint over the run [N·m or N], ``(n,)``.
        effort_limit: τ_max of each joint (inf: none), ``(n,)``.
        tracking_error: |q_measured − q_command| at the end of each period, ``(periods, n)``.
    """
    limit = np.asarray(effort_limit, dtype=float)
    ratio = np.asarray(torque_peak, dtype=float) / limit
    ratio = ratio[np.isfinite(limit)]
    error = np.asarray(tracking_error, dtype=float)
    return PlantMetrics(
        plant="mujoco",
        torque_peak_ratio=float(ratio.max()) if ratio.size else 0.0,
        command_tracking_error_max=float(np.abs(error).max()) if error.size else 0.0,
    )


def collision_metrics(log: RunLog, avoidance: CollisionAvoidance) -> CollisionMetrics:
    """``clearance_*`` of a run: the closest approach of any checked pair, at every sample."""
    found = avoidance.clearance(log.positions, log.time[: len(log.positions)])
    return CollisionMetrics(
        clearance_min=found.distance,
        clearance_margin=float(avoidance.margin),
        clearance_pair=found.pair,
        clearance_time_s=found.time,
    )


def latency_stats(values: FloatArray) -> Latency:
    """Median, 99th percentile and largest of per-cycle times [s] (NaN when there are none)."""
    if values.size == 0:
        nan = float("nan")
        return Latency(median=nan, p99=nan, max=nan)
    return Latency(
        median=float(np.median(values)),
        p99=float(np.percentile(values, 99)),
        max=float(values.max()),
    )


def _stats(values: FloatArray) -> TimingStats:
    return TimingStats(
        **latency_stats(values), first=float(values[0]) if values.size else float("nan")
    )


def compute_metrics(
    log: RunLog,
    task: Task,
    bounds: JointBounds,
    *,
    scenario: str = "",
    controller: str = "",
    qp_size: dict[str, int] | None = None,
    interrupted: bool = False,
    range_reference: FloatArray | None = None,
    assumed_bounds: Sequence[AssumedBound] = (),
    plant: PlantMetrics | None = None,
    collision: CollisionMetrics | None = None,
) -> RunMetrics:
    """The metrics of docs/design.md, "Metrics" (plus a few diagnostics) of a run, JSON-ready.

    The task error is measured against the reference at the nominal time of each sample
    (against the scaled task time when the controller slows the task down, reported in
    ``time_scaling``).

    Args:
        log: The run's log (trimmed to the cycles run).
        task: The task tracked.
        bounds: The joint bounds of the run.
        scenario: Scenario name written into the metrics.
        controller: Controller name written into the metrics.
        qp_size: ``Controller.qp_size()``; ``None``: no QP (all 0).
        interrupted: Whether the run was stopped early.
        range_reference: q̄ of ``range_usage`` [rad], ``(n,)``; None: the mid-range.
        assumed_bounds: The bounds of ``bounds`` that were assumed (a scenario's
            ``assumed_bounds``), copied into the metrics.
        plant: The physics plant's metrics (:func:`plant_metrics`); None: the integrator's.
        collision: The clearance of a run among obstacles (:func:`collision_metrics`).
    """
    profiles = joint_profiles(log)
    position_error, orientation_error = task.error_norms(log.positions, log.task_time)
    levels = np.asarray(log.level)
    size = qp_size or {}
    q_bar = bounds.mid_range if range_reference is None else np.asarray(range_reference)
    optional: _OptionalMetrics = {}
    if task.orientation_rows:
        optional = {
            "orientation_error_max": float(orientation_error.max()),
            "orientation_error_rms": _rms(orientation_error),
        }
    metrics: RunMetrics = {
        "scenario": scenario,
        "controller": controller,
        "order": log.order,
        "cycles": int(log.cycles_done),
        "duration_s": float(log.cycles_done * log.sample_time),
        "task_error_max": float(position_error.max()),
        "task_error_rms": _rms(position_error),
        "task_progress": task.progress(float(log.task_time[-1])),
        "violation": bound_violations(profiles, bounds),
        "peak": {
            "velocity": _peak(profiles[1]),
            "acceleration": _peak(profiles[2]),
            "jerk": _peak(profiles[3]),
        },
        "range_usage": range_usage(log.positions, bounds, q_bar),
        "control_rms": _rms(log.command) if log.command.size else 0.0,
        "fallback_cycles": int(np.count_nonzero(levels > Level.NOMINAL)),
        "levels": {level.name.lower(): int(np.count_nonzero(levels == level)) for level in Level},
        "cycle_time_s": _stats(log.cycle_time),
        "solve_time_s": _stats(log.solve_time),
        "qp": {
            "variables": int(size.get("variables", 0)),
            "equalities": int(size.get("equalities", 0)),
            "inequalities": int(size.get("inequalities", 0)),
        },
        "time_scaling": {
            "min": float(log.time_scaling.min()) if log.time_scaling.size else 1.0,
            "final_delay_s": float(log.time[-1] - log.task_time[-1]),
        },
        **optional,
        **target_error_metrics(log, task),
        "interrupted": interrupted,
        "saturated_cycles": saturated_cycles(log, bounds),
        "assumed_bounds": [AssumedBound(**entry) for entry in assumed_bounds],
        **(plant or PlantMetrics(plant="integrator")),
        **(collision or {}),
    }

    return metrics


def target_error_metrics(log: RunLog, task: Task) -> _StreamingMetrics:
    """``target_error_max`` and ``target_error_rms`` of a streaming task; {} for other tasks.

    The error is the end effector's position against the raw latest target at each sample's
    task time (:meth:`~predik.tasks.task.Task.target_error_norms`).
    """
    errors = task.target_error_norms(log.positions, log.task_time)
    if errors is None:
        return {}
    return {"target_error_max": float(np.max(errors)), "target_error_rms": _rms(errors)}


_SQUARE_SAFE = 1e150  # |x| below which x² cannot overflow, even summed over 10⁸ samples


def _rms(values: FloatArray) -> float:
    """Root mean square of ``values`` (non-empty), without overflowing the squares.

    Values beyond ~1e154 (a range usage over a position range of 1e-300 rad) would square to
    inf; they are scaled by the largest first. Below :data:`_SQUARE_SAFE` the plain formula.
    """
    peak = float(np.max(np.abs(values)))
    if peak < _SQUARE_SAFE or not np.isfinite(peak):
        return float(np.sqrt(np.mean(values**2)))
    return peak * float(np.sqrt(np.mean((values / peak) ** 2)))


def _peak(values: FloatArray) -> float:
    return float(np.abs(values).max()) if values.size else 0.0


# --- JSON Schema, generated from the records ---------------------------------------------

_JSON_TYPES: dict[type, str] = {bool: "boolean", int: "integer", float: "number", str: "string"}


def _is_typeddict(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, dict) and hasattr(tp, "__required_keys__")


def _schema_of(tp: Any, metadata: tuple[Any, ...] = ()) -> dict[str, Any]:
    """The JSON Schema of one annotation; ``metadata`` is what ``Annotated`` added to it."""
    if get_origin(tp) is Annotated:
        inner, *extra = get_args(tp)
        return _schema_of(inner, (*metadata, *extra))
    keys = next((item for item in metadata if isinstance(item, Keys)), None)
    schema: dict[str, Any]
    if _is_typeddict(tp):
        schema = _object_schema(tp)
    elif get_origin(tp) is dict:
        value = _schema_of(get_args(tp)[1])
        schema = {"type": "object"}
        if keys is None:
            schema["additionalProperties"] = value
        else:
            schema["properties"] = {name: dict(value) for name in keys.names}
            schema["required"] = list(keys.names)
            schema["additionalProperties"] = False
    elif get_origin(tp) is list:
        schema = {"type": "array", "items": _schema_of(get_args(tp)[0])}
    elif tp in _JSON_TYPES:
        schema = {"type": _JSON_TYPES[tp]}
    else:
        raise TypeError(f"no JSON Schema for the metrics annotation {tp!r}")
    for item in metadata:
        if isinstance(item, Doc):
            schema["description"] = item.text  # the field's meaning, over its record's
    return schema


def _object_schema(record: type) -> dict[str, Any]:
    hints = get_type_hints(record, include_extras=True)
    doc = (record.__doc__ or "").strip().splitlines()
    schema: dict[str, Any] = {"type": "object"}
    if doc:
        schema["description"] = doc[0]
    schema["properties"] = {name: _schema_of(hint) for name, hint in hints.items()}
    required: frozenset[str] = record.__required_keys__  # type: ignore[attr-defined]
    schema["required"] = [name for name in hints if name in required]
    schema["additionalProperties"] = False
    return schema


def metrics_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of one run's metrics, generated from :class:`RunMetrics`.

    Every record is an object with ``additionalProperties: false``: a key computed but not
    declared in the records fails validation.
    """
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "predik run metrics",
        **_object_schema(RunMetrics),
    }


METRICS_SCHEMA: dict[str, Any] = metrics_schema()
"""JSON Schema of ``predik run --json`` and of each entry of ``predik compare``'s
``metrics.json`` (which holds an array of them)."""


# --- One renderer: the command line's table and metrics.md -------------------------------


ZERO_BELOW = 1e-9
"""Table cells show values of smaller magnitude as 0 (rounding, not a violation); the JSON
keeps the raw numbers."""


def _g(value: float) -> str:
    return "0" if abs(value) < ZERO_BELOW else f"{value:.3g}"


def _progress(m: RunMetrics) -> str:
    cell = f"{100.0 * m['task_progress']:.3g} %"
    delay = m["time_scaling"]["final_delay_s"]
    return cell if delay < ZERO_BELOW else f"{cell}, {delay:.2g} s late"


def _levels(m: RunMetrics) -> str:
    counts = [f"{name} {count}" for name, count in m["levels"].items() if name != "nominal"]
    return ", ".join(c for c in counts if not c.endswith(" 0")) or "none"


def _range_usage(m: RunMetrics) -> str:
    usage = m["range_usage"]
    return f"{_g(usage['rms'])} / {_g(usage['max'])}"


def _cycle_time(m: RunMetrics) -> str:
    t = m["cycle_time_s"]
    return f"{t['median'] * 1e6:.0f} / {t['p99'] * 1e6:.0f}"


def _orientation(m: RunMetrics) -> str:
    return _g(m["orientation_error_max"]) if "orientation_error_max" in m else "–"


def _any_clearance(runs: list[RunMetrics]) -> bool:
    return any("clearance_min" in m for m in runs)


def _clearance(m: RunMetrics) -> str:
    if "clearance_min" not in m:
        return "–"
    return f"{m['clearance_min']:.4f} / {m['clearance_margin']:g}"


def _any_physics(runs: list[RunMetrics]) -> bool:
    return any("torque_peak_ratio" in m for m in runs)


def _plant_cell(m: RunMetrics, key: str) -> str:
    value = m.get(key)
    return "–" if not isinstance(value, float) else _g(value)


def _any_orientation(runs: list[RunMetrics]) -> bool:
    return any("orientation_error_max" in m for m in runs)


def _target_error(m: RunMetrics) -> str:
    if "target_error_rms" not in m:
        return "–"
    return f"{_g(m['target_error_rms'])} / {_g(m['target_error_max'])}"


def _any_target(runs: list[RunMetrics]) -> bool:
    return any("target_error_rms" in m for m in runs)


@dataclass(frozen=True)
class Column:
    """One column of the metrics table.

    Attributes:
        label: Header, with the unit in brackets (plain text; escaped by each output).
        cell: The cell of one run.
        shown: Whether the column applies to these runs (default: always).
        breaks: Where a cell may wrap (``", "`` for lists); None: never.
    """

    label: str
    cell: Callable[[RunMetrics], str]
    shown: Callable[[list[RunMetrics]], bool] = lambda runs: True
    breaks: str | None = None


TABLE_COLUMNS: tuple[Column, ...] = (
    Column("controller", lambda m: m["controller"]),
    Column("k", lambda m: str(m["order"])),
    Column("task error max [m]", lambda m: _g(m["task_error_max"])),
    Column("task error rms [m]", lambda m: _g(m["task_error_rms"])),
    Column("orientation error max [rad]", _orientation, _any_orientation),
    Column("target error rms / max [m]", _target_error, _any_target),
    Column("task done", _progress),
    Column("violation q [rad]", lambda m: _g(m["violation"]["position"])),
    Column("violation q̇ [rad/s]", lambda m: _g(m["violation"]["velocity"])),
    Column("violation q̈ [rad/s²]", lambda m: _g(m["violation"]["acceleration"])),
    Column("peak |q̇| [rad/s]", lambda m: _g(m["peak"]["velocity"])),
    Column("peak |q̈| [rad/s²]", lambda m: _g(m["peak"]["acceleration"])),
    Column("peak |q⃛| [rad/s³]", lambda m: _g(m["peak"]["jerk"])),
    Column("range usage rms / max", _range_usage),
    Column("control rms", lambda m: _g(m["control_rms"])),
    Column("saturated cycles", lambda m: str(m["saturated_cycles"])),
    Column("fallback cycles by level", _levels, breaks=", "),
    Column("clearance min / margin [m]", _clearance, _any_clearance),
    Column("cycle median / p99 [µs]", _cycle_time),
    Column("peak |τ| / τ_max", lambda m: _plant_cell(m, "torque_peak_ratio"), _any_physics),
    Column(
        "command tracking max [rad]",
        lambda m: _plant_cell(m, "command_tracking_error_max"),
        _any_physics,
    ),
)
"""The columns of the metrics table, in order (the CLI's table and ``metrics.md``)."""

TABLE_CAPTION = (
    "Values below 1e-9 are shown as 0 (metrics.json keeps the raw numbers). Violation: the "
    "largest excess beyond a bound (0: none); for k = 1 the acceleration is the finite "
    "difference of the commanded velocity. Peaks of derivatives above the command are backward "
    "finite differences. Task done: the fraction of the path at the end of the run, and how "
    "late the task clock runs when the controller slowed it down. Range usage: |q − q̄| over "
    "the half range (0 at q̄; with q̄ mid-range 1 is a bound). Control rms: RMS of the applied "
    "command (rad/s for k = 1, rad/s² for k = 2). Saturated cycles: a joint's command at its "
    "bound. Fallback cycles by level: cycles solved below the nominal level (docs/design.md, "
    '"Fallbacks").'
)
"""The caption under every metrics table."""


@dataclass(frozen=True)
class MetricsTable:
    """The metrics of several runs as text cells, one row per run.

    Attributes:
        headers: Column labels (:data:`TABLE_COLUMNS`).
        rows: One tuple of cells per run.
    """

    headers: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    widths: tuple[int, ...] = ()

    def split(self, width: int, keys: int = 2) -> list[MetricsTable]:
        """The table as several, each at most ``width`` characters wide when boxed.

        The first ``keys`` columns (controller, k) start every part. A boxed column takes its
        width (:attr:`widths`: the longest cell, or piece of a cell where it may wrap, or word
        of its header) plus three characters (padding and rule).
        """
        widths = self.widths or tuple(
            max([len(word) for word in h.split()] + [len(r[i]) for r in self.rows])
            for i, h in enumerate(self.headers)
        )
        key_width = 1 + sum(w + 3 for w in widths[:keys])
        parts: list[list[int]] = [[]]
        used = key_width
        for i in range(keys, len(self.headers)):
            if parts[-1] and used + widths[i] + 3 > width:
                parts.append([])
                used = key_width
            parts[-1].append(i)
            used += widths[i] + 3
        tables = []
        for part in parts:
            chosen = [*range(keys), *part]
            tables.append(
                MetricsTable(
                    headers=tuple(self.headers[i] for i in chosen),
                    rows=tuple(tuple(row[i] for i in chosen) for row in self.rows),
                    widths=tuple(widths[i] for i in chosen),
                )
            )
        return tables

    def to_markdown(self) -> str:
        """The table in Markdown (``|`` in cells escaped), without a trailing newline."""

        def line(cells: Iterable[str]) -> str:
            return "| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |"

        return "\n".join(
            [line(self.headers), "|" + "---|" * len(self.headers), *map(line, self.rows)]
        )


def render_metrics(
    metrics: Iterable[RunMetrics], columns: tuple[Column, ...] = TABLE_COLUMNS
) -> MetricsTable:
    """The cells of the metrics table of ``metrics`` (one row per run).

    Columns whose ``shown`` is false for these runs are left out.
    """
    runs = list(metrics)
    chosen = [column for column in columns if column.shown(runs)]
    rows = tuple(tuple(column.cell(m) for column in chosen) for m in runs)

    def width(i: int, column: Column) -> int:
        pieces = [word for word in column.label.split()]
        for row in rows:
            pieces += row[i].split(column.breaks) if column.breaks else [row[i]]
        return max(len(piece) for piece in pieces)

    return MetricsTable(
        headers=tuple(column.label for column in chosen),
        rows=rows,
        widths=tuple(width(i, column) for i, column in enumerate(chosen)),
    )
