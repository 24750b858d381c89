"""A scenario: robot, bounds, task, initial state and controller tuning, in one object.

The controller kinds and the peer baselines of ``predik compare`` are the tables
:data:`_CONTROLLERS` and :data:`_PEERS` at the end of this module; users add their own with
:func:`register_controller` and :func:`register_peer_baseline`.
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..collision.avoidance import CollisionAvoidance
from ..controllers.base import Controller
from ..controllers.predictive import SHARED_FIELDS, PredictiveConfig, PredictiveController
from ..controllers.tuning import Tuning
from ..cycle.distance import DistanceRows
from ..exceptions import InvalidInputError
from ..limits.bounds import DERIVATIVE_NAMES, JointBounds
from ..robots.base import Robot, joint_names, joint_types, joint_unit
from ..simulation.metrics import AssumedBound
from ..simulation.physics import PlantOptions
from ..tasks.task import Task
from ..validation import FloatArray, as_float_array, as_order, as_positive_float
from .baselines import make_local_qp, make_pinv
from .lazy import names, resolve

ControllerFactory = Callable[["Scenario", "int | None"], Controller]
"""``factory(scenario, order)``; ``order`` None: the kind's default (the scenario's order for
the predictive controller and the local QP, 1 for velocity-level methods)."""
Peer = tuple[int, Callable[["Scenario"], bool]]
"""``(order k, applies(scenario))`` of a peer baseline."""

# Users' own entries (register_*); predik's are the tables at the end of this module.
_REGISTERED_CONTROLLERS: dict[str, ControllerFactory] = {}
_REGISTERED_PEERS: dict[str, Peer] = {}


def register_controller(name: str, factory: ControllerFactory) -> None:
    """Make a controller kind available to :meth:`Scenario.make_controller` and the CLI.

    Args:
        name: The kind's name; one of predik's (:func:`controller_kinds`) is replaced.
        factory: ``factory(scenario, order) -> Controller``; ``order`` None asks for the kind's
            default.
    """
    _REGISTERED_CONTROLLERS[name] = factory


def register_peer_baseline(name: str, order: int, applies: Callable[[Scenario], bool]) -> None:
    """Add a controller kind to ``predik compare`` for the scenarios it applies to.

    Args:
        name: A controller kind (:func:`controller_kinds`, e.g. ``"pink"``, or one added with
            :func:`register_controller`).
        order: The order k it runs at.
        applies: Predicate on the scenario (e.g. "the robot is a URDF robot").
    """
    _REGISTERED_PEERS[name] = (order, applies)


def peer_baselines(scenario: Scenario) -> tuple[tuple[str, int], ...]:
    """``(kind, order)`` of the peer baselines that apply to ``scenario``."""
    peers = {**_PEERS, **_REGISTERED_PEERS}
    return tuple((name, order) for name, (order, applies) in peers.items() if applies(scenario))


def controller_kinds() -> tuple[str, ...]:
    """Names accepted by :meth:`Scenario.make_controller` (``pink`` with the [robots] extra)."""
    return names(_CONTROLLERS, _REGISTERED_CONTROLLERS)


@dataclass
class Scenario:
    """Everything needed to run a controller on a task.

    Attributes:
        name: Identifier (built-in name or file stem).
        description: One line for listings.
        robot: Kinematics.
        task: The Cartesian task.
        bounds: Joint bounds.
        q0: Initial joint positions, shape ``(n,)``; the arm starts at rest.
        tuning: The settings every controller kind reads (sample time, CLIK gain, λ, W, q̄,
            solver, task penalty, start tolerance).
        predictive: The predictive controller (its ``order`` is the default order), e.g.
            :meth:`PredictiveConfig.from_tuning` of ``tuning``: its shared fields must agree
            with ``tuning``.
        options: Extra settings for other controller kinds (e.g. local-QP parameters).
        velocity_rate_limit: k = 1 only: the predictive controller and the local QP also bound
            the rate of their velocity command by the acceleration bounds (``rate_limit``), as
            a real robot's reflexes require; on by default for URDF robots, off for the
            paper's planar arm, whose formulation (3) bounds velocity only.
        paper_claims: Whether ``predik compare`` measures the paper's claims (Section 4) on
            this scenario: true for the paper's experiment, and for files that ask for it.
        assumed_bounds: The bounds of ``bounds`` that no source gave (:func:`assumed_bounds`):
            predik's generic acceleration and jerk on a URDF without a datasheet, unless the
            file sets them. The command line warns of them and the metrics list them.
        comparison_runs: The ``(kind, order)`` runs of ``predik compare`` on this scenario;
            None: the default runs and the peer baselines (``panda-teleop``: the predictive
            controller at k = 3 and pink).
        plant: The plant that executes the commands (a file's ``plant``; ``--plant`` on the
            command line overrides it): the exact integrator by default.
        collision: Obstacles (and self-collision) to keep clear of, with the margin: the
            predictive controller gets distance rows (:class:`~predik.cycle.distance.DistanceRows`),
            the peers their own collision limits, and every run's metrics its
            ``clearance_min``; None: empty space.
        duration: Simulated time of a run [s] (a file's ``duration``); None: the task's. Longer
            than the task where the task may have to wait (an obstacle on the path).
    """

    name: str
    description: str
    robot: Robot
    task: Task
    bounds: JointBounds
    q0: FloatArray
    tuning: Tuning
    predictive: PredictiveConfig
    options: dict[str, Any] = field(default_factory=dict)
    velocity_rate_limit: bool = False
    paper_claims: bool = False
    assumed_bounds: tuple[AssumedBound, ...] = ()
    comparison_runs: tuple[tuple[str, int], ...] | None = None
    plant: PlantOptions = field(default_factory=PlantOptions)
    collision: CollisionAvoidance | None = None
    duration: float | None = None

    def __post_init__(self) -> None:
        if self.predictive.grid.sample_time != self.tuning.sample_time:
            raise InvalidInputError(
                f"the predictive grid's sample time {self.predictive.grid.sample_time} s "
                f"differs from the tuning's {self.tuning.sample_time} s"
            )
        for name in SHARED_FIELDS:
            if getattr(self.predictive, name) != getattr(self.tuning, name):
                raise InvalidInputError(
                    f"the predictive controller's {name} = {getattr(self.predictive, name)!r} "
                    f"differs from the tuning's {getattr(self.tuning, name)!r}; build it with "
                    "PredictiveConfig.from_tuning(tuning, ...)"
                )
        self.q0 = as_float_array("q0", self.q0, (self.bounds.n_joints,))
        if self.duration is not None:
            self.duration = as_positive_float("duration", self.duration)
        if (
            self.collision is not None
            and self.collision.scene.bodies.n_joints != self.robot.n_joints
        ):
            raise InvalidInputError(
                f"the collision bodies have {self.collision.scene.bodies.n_joints} joints but the "
                f"robot has {self.robot.n_joints}"
            )
        if self.robot.n_joints != self.bounds.n_joints:
            raise InvalidInputError(
                f"the robot has {self.robot.n_joints} joints but the bounds have "
                f"{self.bounds.n_joints}"
            )

    @property
    def sample_time(self) -> float:
        """Control period T [s]."""
        return self.tuning.sample_time

    @property
    def run_duration(self) -> float:
        """Simulated time of a run [s]: :attr:`duration`, else the task's."""
        return self.task.duration if self.duration is None else self.duration

    @property
    def order(self) -> int:
        """Default integrator order k."""
        return self.predictive.order

    @property
    def range_reference(self) -> FloatArray:
        """q̄ of the joint-range objective [rad], ``(n,)``: the tuning's, or the mid-range."""
        return self.tuning.reference(self.bounds.mid_range)

    def initial_state(self, order: int | None = None) -> FloatArray:
        """ξ0 = [q0, 0, …] (at rest), joint-major, shape ``(n k,)``."""
        k = self.order if order is None else as_order(order)
        state = np.zeros((self.bounds.n_joints, k))
        state[:, 0] = self.q0
        return state.ravel()

    def with_order(self, order: int) -> Scenario:
        """A copy whose predictive controller uses order k."""
        return replace(self, predictive=replace(self.predictive, order=as_order(order)))

    def make_controller(self, kind: str = "predictive", order: int | None = None) -> Controller:
        """Build a controller of the given kind for this scenario.

        Args:
            kind: A registered kind (:func:`controller_kinds`).
            order: k; ``None``: the kind's default (the scenario's order for ``predictive``
                and ``local-qp``, 1 for the velocity-level ``pinv`` and ``pink``).

        Raises:
            InvalidInputError: If there is no such kind.
            ScenarioError: If the kind needs Pinocchio (``pink``) and it is not installed; the
                message names the extra.
        """
        entry = _REGISTERED_CONTROLLERS.get(kind) or _CONTROLLERS.get(kind)
        if entry is None:
            raise InvalidInputError(
                f"unknown controller {kind!r}; available: {', '.join(controller_kinds())}"
            )
        factory = resolve(entry, f"controller {kind!r}")
        return factory(self, None if order is None else as_order(order))


def assumed_bounds(
    robot: Robot, bounds: JointBounds, given: Mapping[str, Collection[int]] | None = None
) -> tuple[AssumedBound, ...]:
    """The bounds of ``bounds`` that the robot's ``bound_sources`` calls assumed.

    A :class:`~predik.robots.pinocchio.PinocchioRobot` assumes the acceleration and jerk bounds
    a URDF cannot hold (10 rad/s² and 5000 rad/s³, or a named model's assumed values) unless
    they are given; robots without ``bound_sources`` assume none.

    Args:
        robot: The robot.
        bounds: The scenario's bounds (the values reported).
        given: ``{derivative name: joint indices}`` the scenario sets itself (its
            ``[bounds]``): not assumed.

    Returns:
        One entry per joint and assumed derivative, with the unit of the joint's type.
    """
    sources = getattr(robot, "bound_sources", {})
    given = given or {}
    names, types = joint_names(robot), joint_types(robot)
    records = []
    for d, derivative in enumerate(DERIVATIVE_NAMES):
        if not str(sources.get(derivative, "")).startswith("assumed"):
            continue
        lo, hi = bounds.of(d)
        for i in sorted(set(range(bounds.n_joints)) - set(given.get(derivative, ()))):
            records.append(
                AssumedBound(
                    joint=names[i],
                    derivative=derivative,
                    value=float(max(-lo[i], hi[i])),
                    unit=joint_unit(types[i], d),
                )
            )
    return tuple(records)


def assumed_bounds_note(records: Sequence[AssumedBound]) -> str:
    """One sentence on the assumed bounds ("" if none), for the command line and metrics.md."""
    if not records:
        return ""
    groups: dict[tuple[str, float, str], list[str]] = {}
    for record in records:
        key = (record["derivative"], record["value"], record["unit"])
        groups.setdefault(key, []).append(record["joint"])
    parts = [
        f"{derivative} ±{value:g} {unit} ({', '.join(joints)})"
        for (derivative, value, unit), joints in groups.items()
    ]
    return (
        "assumed bounds (neither the URDF nor the scenario gives them): "
        + "; ".join(parts)
        + ". Set the robot's own in [bounds] (per joint: acceleration = {joint_name = value})."
    )


def make_predictive(scenario: Scenario, order: int | None) -> Controller:
    """The predictive controller of the scenario, at ``order`` (default: the scenario's).

    At k = 1 the scenario's ``velocity_rate_limit`` turns ``rate_limit`` on.
    """
    order = scenario.order if order is None else order
    config = replace(scenario.predictive, order=order)
    if order == 1 and scenario.velocity_rate_limit:
        config = replace(config, rate_limit=True)
    avoidance = scenario.collision
    if avoidance is not None:
        rows = DistanceRows(
            avoidance.scene, avoidance.margin, avoidance.pairs_per_instant, avoidance.instants
        )
        config = replace(config, constraints=(*config.constraints, rows))
    return PredictiveController(scenario.task, scenario.bounds, config)


def make_predictive_ignoring_obstacles(scenario: Scenario, order: int | None) -> Controller:
    """The predictive controller of the scenario without its distance rows.

    The same controller as ``predictive`` in every other respect: what the rows change.
    """
    controller = make_predictive(replace(scenario, collision=None), order)
    controller.name = "predictive-ignoring-obstacles"
    return controller


def _has_urdf_robot(scenario: Scenario) -> bool:
    """Whether the scenario's robot is a :class:`~predik.robots.pinocchio.PinocchioRobot`."""
    # A PinocchioRobot exists only once its module is imported: no need to import Pinocchio here.
    module = sys.modules.get("predik.robots.pinocchio")
    return module is not None and isinstance(scenario.robot, module.PinocchioRobot)


def _has_urdf_robot_and_mink(scenario: Scenario) -> bool:
    """A URDF robot, and mink and MuJoCo installed (looked for without importing them)."""
    found = all(importlib.util.find_spec(name) is not None for name in ("mink", "mujoco"))
    return found and _has_urdf_robot(scenario)


# name: factory(scenario, order), or "module:function" of the [robots] extra, imported on first
# use (predik.scenarios.lazy); controller_kinds() lists the latter when Pinocchio is installed.
_CONTROLLERS: dict[str, ControllerFactory | str] = {
    "predictive": make_predictive,
    "predictive-ignoring-obstacles": make_predictive_ignoring_obstacles,
    "local-qp": make_local_qp,
    "pinv": make_pinv,
    "pink": "predik.scenarios.robots:make_pink",
    "mink": "predik.scenarios.mujoco:make_mink",
}

# name: (order k, applies(scenario)): the controller kinds ``predik compare`` runs after its
# DEFAULT_RUNS (predik.comparison), on the scenarios they apply to.
_PEERS: dict[str, Peer] = {
    "pink": (1, _has_urdf_robot),
    "mink": (1, _has_urdf_robot_and_mink),
}
