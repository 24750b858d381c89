r"""Random tasks: reachable targets drawn with a seed, away from the start.

Each task starts at the base scenario's start pose :math:`p_0 = f(q_0)` (at rest, the base's
:math:`q_0`) and reaches a target :math:`p^* = f(q^*)`, the forward kinematics of a
configuration :math:`q^*` drawn uniformly within the joint bounds (shrunk by ``joint_margin``
of each range) and within ``joint_spread`` of :math:`q_0`: the target is reachable by
construction. A draw is kept when :math:`d_{min} \le \|p^* - p_0\| \le d_{max}` and every
``check_points`` point of the path between the ends is reached by inverse kinematics within the
position bounds (:func:`~predik.robots.initial.closest_configuration`); else it is drawn again.

The kinds (:data:`~predik.sweep.study.TASK_KINDS`):

- ``line``: a position task along the segment :math:`p_0 \to p^*`;
- ``circle``: a position task along the circle with :math:`p_0` and :math:`p^*` at the ends of a
  diameter, in a plane drawn at random: it passes :math:`p^*` halfway (:math:`s = 1/2`) and
  returns to :math:`p_0`;
- ``pose``: a pose task along the segment, the orientation turning from :math:`R_0` to
  :math:`R^* = R(q^*)` (slerp): the whole pose of :math:`q^*` (a URDF robot).

Only the ends (and the checked points) are known to be reachable; the rest of the path is
checked by the robot's workspace test as the scenario loader does.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ScenarioError, WorkspaceError
from ..robots.initial import closest_configuration
from ..scenarios.scenario import Scenario
from ..validation import FloatArray
from .study import TaskSampling

MAX_DRAWS = 1000
"""Draws per task before giving up (the message says which settings to widen)."""

CHECK_TOLERANCE = 1e-6
"""Largest miss [m] of the inverse kinematics that checks a path point reachable."""

_DENSE = 201  # points of each path tested by the robot's workspace test


@dataclass(frozen=True)
class RandomTask:
    """One random task of a base scenario.

    Attributes:
        index: Its number among the base's tasks, from 0.
        kind: ``"line"``, ``"circle"`` or ``"pose"``.
        q_target: q* [rad or m], ``(n,)``: the configuration whose pose is the target.
        target: p* = f(q*) [m], ``(dim,)``.
        tables: The scenario tables it sets: ``[task]`` (world coordinates) and ``[initial]``
            (q = the base's q0).
    """

    index: int
    kind: str
    q_target: FloatArray
    target: FloatArray
    tables: dict[str, Any]


def _seed(label: str) -> int:
    """A stable 32-bit number of a base's label (Python's ``hash`` varies between processes)."""
    return int(hashlib.sha256(label.encode("utf-8")).hexdigest()[:8], 16)


def _box(scenario: Scenario, sampling: TaskSampling) -> tuple[FloatArray, FloatArray]:
    """The box q* is drawn in: the bounds shrunk by the margin, within the spread of q0."""
    q0 = scenario.q0
    lo, hi = scenario.bounds.position_min, scenario.bounds.position_max
    span = hi - lo
    finite = np.isfinite(span)
    inner_lo = np.where(finite, lo + sampling.joint_margin * np.where(finite, span, 0.0), -np.inf)
    inner_hi = np.where(finite, hi - sampling.joint_margin * np.where(finite, span, 0.0), np.inf)
    lower = np.maximum(inner_lo, q0 - sampling.joint_spread)
    upper = np.minimum(inner_hi, q0 + sampling.joint_spread)
    empty = lower > upper  # q0 within the margin of a bound: that joint stays near q0
    held = np.clip(q0, inner_lo, inner_hi)
    return np.where(empty, held, lower), np.where(empty, held, upper)


def _path_points(
    kind: str, p0: FloatArray, target: FloatArray, e2: FloatArray, s: FloatArray
) -> FloatArray:
    """Points of the path at path fractions ``s`` (``(m,)`` → ``(m, dim)``)."""
    if kind == "circle":
        center, radius = 0.5 * (p0 + target), 0.5 * float(np.linalg.norm(target - p0))
        e1 = (p0 - center) / radius
        theta = 2.0 * np.pi * s[:, None]
        return center + radius * (np.cos(theta) * e1 + np.sin(theta) * e2)
    return p0 + s[:, None] * (target - p0)


def _plane_direction(p0: FloatArray, target: FloatArray, rng: np.random.Generator) -> FloatArray:
    """e2: a unit vector orthogonal to the diameter p0 → p* (a random one in 3-D)."""
    e1 = (p0 - target) / np.linalg.norm(p0 - target)
    if e1.size == 2:
        return np.array([-e1[1], e1[0]]) * rng.choice([-1.0, 1.0])
    while True:
        v = rng.standard_normal(e1.size)
        v -= (v @ e1) * e1
        norm = float(np.linalg.norm(v))
        if norm > 1e-6:
            return v / norm


def _reachable(
    scenario: Scenario,
    kind: str,
    q_target: FloatArray,
    target: FloatArray,
    e2: FloatArray,
    check_points: int,
) -> bool:
    """Whether the path passes the workspace test and its inner points the IK check."""
    robot, p0 = scenario.robot, scenario.robot.position(scenario.q0)
    dense = _path_points(kind, p0, target, e2, np.linspace(0.0, 1.0, _DENSE))
    if not np.asarray(robot.workspace_contains(dense), dtype=bool).all():
        return False
    fractions = np.arange(1, check_points + 1) / (check_points + 1)
    for s, point in zip(fractions, _path_points(kind, p0, target, e2, fractions), strict=True):
        # the joint path q0 → q* (and back, on the circle) as the reference and first guess
        along = 1.0 - abs(1.0 - 2.0 * s) if kind == "circle" else s
        guess = (1.0 - along) * scenario.q0 + along * q_target
        try:
            closest_configuration(
                robot, point, scenario.bounds, guess, guess, CHECK_TOLERANCE, restarts=2
            )
        except WorkspaceError:
            return False
    return True


def _tables(
    scenario: Scenario,
    kind: str,
    q_target: FloatArray,
    target: FloatArray,
    e2: FloatArray,
    sampling: TaskSampling,
) -> dict[str, Any]:
    """The ``[task]`` and ``[initial]`` tables of a drawn task, in world coordinates."""
    p0 = np.asarray(scenario.robot.position(scenario.q0), dtype=float)
    duration = scenario.task.duration if sampling.duration is None else sampling.duration
    task: dict[str, Any] = {"timing": sampling.timing, "duration": float(duration)}
    if kind == "circle":
        center = 0.5 * (p0 + target)
        radius = 0.5 * float(np.linalg.norm(target - p0))
        e1 = (p0 - center) / radius
        task.update(
            type="position",
            path="circle",
            center=center.tolist(),
            radius=radius,
            start_angle=0.0,  # starts at c + r e1 = p0
            turns=1.0,
            basis=[e1.tolist(), e2.tolist()],
        )
    else:
        task.update(type="position", path="line", start=p0.tolist(), end=target.tolist())
    if kind == "pose":
        frame_pose = scenario.robot.frame_pose  # type: ignore[attr-defined]
        _, R0 = frame_pose(scenario.q0)
        _, R_target = frame_pose(q_target)
        task.update(
            type="pose",
            orientation=np.asarray(R0).tolist(),
            orientation_end=np.asarray(R_target).tolist(),
        )
    return {"task": task, "initial": {"q": scenario.q0.tolist()}}


def draw_tasks(label: str, scenario: Scenario, sampling: TaskSampling) -> list[RandomTask]:
    """The random tasks of one base scenario (the same for the same label and settings).

    Args:
        label: The base's label in the study (part of the seed: each base has its own tasks).
        scenario: The base scenario (robot, bounds, q0, task duration).
        sampling: The study's ``[tasks]``.

    Raises:
        ScenarioError: ``pose`` on a robot without orientation, or no target found within
            :data:`MAX_DRAWS` draws (the message names the settings to widen).
    """
    robot = scenario.robot
    if "pose" in sampling.kinds and not callable(getattr(robot, "frame_pose", None)):
        raise ScenarioError(
            f"[tasks] kinds: 'pose' needs a robot with an orientation (type 'urdf'); base "
            f"{label!r} has {robot!r}: use 'line' or 'circle'"
        )
    rng = np.random.default_rng([sampling.seed, _seed(label)])
    lower, upper = _box(scenario, sampling)
    p0 = np.asarray(robot.position(scenario.q0), dtype=float)
    tasks = []
    for index in range(sampling.count):
        kind = sampling.kinds[index % len(sampling.kinds)]
        for _ in range(MAX_DRAWS):
            q_target = rng.uniform(lower, upper)
            target = np.asarray(robot.position(q_target), dtype=float)
            distance = float(np.linalg.norm(target - p0))
            if not sampling.min_distance <= distance <= sampling.max_distance:
                continue
            e2 = _plane_direction(p0, target, rng)
            if _reachable(scenario, kind, q_target, target, e2, sampling.check_points):
                tables = _tables(scenario, kind, q_target, target, e2, sampling)
                tasks.append(RandomTask(index, kind, q_target, target, tables))
                break
        else:
            raise ScenarioError(
                f"[tasks] base {label!r}: no {kind} task found in {MAX_DRAWS} draws with a "
                f"target between min_distance = {sampling.min_distance} m and max_distance = "
                f"{sampling.max_distance} m within joint_spread = {sampling.joint_spread} of the "
                "start; widen the distances or the spread"
            )
    return tasks
