"""Built-in scenarios, by name: every entry is in the table :data:`_BUILTINS` below.

The URDF robots' built-ins (``panda-circle``, ``ur5-line``) live in
:mod:`predik.scenarios.robots`, which imports Pinocchio (the ``[robots]`` extra): their factories
here import it only when the scenario is built, so listing or loading the planar built-ins needs
no Pinocchio.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from importlib.util import find_spec
from types import ModuleType
from typing import cast

import numpy as np

from ..collision.avoidance import CollisionAvoidance
from ..collision.bodies import PlanarLinks
from ..collision.scene import CollisionScene
from ..collision.shapes import Sphere, Waypoints
from ..controllers.predictive import PredictiveConfig
from ..controllers.tuning import Tuning
from ..exceptions import ScenarioError
from ..limits.bounds import JointBounds
from ..robots.initial import closest_configuration
from ..robots.planar import PlanarArm
from ..tasks.paths import Circle
from ..tasks.reference import CartesianReference
from ..tasks.task import PositionTask
from ..tasks.timing import Trapezoidal
from ..timegrid import TimeGrid
from .scenario import Scenario

# The built-ins that need an optional extra, the extra, and the module that tells it is installed.
_NEEDS_EXTRA = {
    "planar4-obstacle": "collision",
    "planar4-crossing": "collision",
    "panda-circle": "robots",
    "panda-obstacle": "robots",
    "ur5-line": "robots",
    "panda-teleop": "robots",
}
_EXTRA_MODULE = {"robots": "pinocchio", "collision": "coal"}


def register_scenario(name: str, description: str, factory: Callable[[], Scenario]) -> None:
    """Add a scenario of your own to the built-ins, as a factory (nothing is built until asked).

    Args:
        name: The name :func:`get_builtin` and the command line accept; an existing name is
            replaced.
        description: One line for ``predik scenarios``.
        factory: Builds the scenario, without arguments.
    """
    _BUILTINS[name] = (description, factory)


def _installed(name: str) -> bool:
    """Whether the extra that the built-in ``name`` needs (if any) is installed."""
    extra = _NEEDS_EXTRA.get(name)
    return extra is None or find_spec(_EXTRA_MODULE[extra]) is not None


def builtin_scenarios() -> dict[str, str]:
    """``{name: description}`` of the built-in scenarios whose extras are installed."""
    return {name: description for name, (description, _) in _BUILTINS.items() if _installed(name)}


def _missing_extra(name: str) -> ScenarioError:
    extra = _NEEDS_EXTRA[name]
    return ScenarioError(
        f'scenario {name!r} needs the [{extra}] extra: pip install "predik[{extra}]"'
    )


def get_builtin(name: str) -> Scenario:
    """Build the built-in scenario ``name``.

    Args:
        name: One of :func:`builtin_scenarios` (``"paper-planar4"``, ``"panda-circle"``, …).

    Raises:
        ScenarioError: If there is no such built-in, or it needs an extra that is not installed
            (the message says which and how to install it).
    """
    if name in _NEEDS_EXTRA and (name not in _BUILTINS or not _installed(name)):
        raise _missing_extra(name)
    if name not in _BUILTINS:
        raise ScenarioError(
            f"unknown scenario {name!r}; built-in scenarios: {', '.join(sorted(_BUILTINS))} "
            "(or give the path of a TOML file)"
        )
    return _BUILTINS[name][1]()


def paper_bounds() -> JointBounds:
    """Table 2: q1 ∈ [0, π], q2..q4 ∈ [-π/2, π/2], |q̇| ≤ 4 rad/s, |q̈| ≤ 100 rad/s²."""
    half = np.pi / 2
    return JointBounds.symmetric(
        [0.0, -half, -half, -half], [np.pi, half, half, half], velocity=4.0, acceleration=100.0
    )


def paper_planar4() -> Scenario:
    """The paper's Section 4 with Tables 1 and 2 (what the paper leaves open: docs/design.md).

    A 4-link planar arm with unit links draws the circle of centre (0, 2) and radius 1 from
    (1, 2) in 3 s with a trapezoidal speed (0.5 s acceleration phase, peak 2.51 m/s), minimising
    the joint-range cost (41) with λ = 5·10⁻³, at 1 kHz.
    """
    robot = PlanarArm([1.0, 1.0, 1.0, 1.0])
    bounds = paper_bounds()
    reference = CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5))
    q0 = closest_configuration(robot, [1.0, 2.0], bounds)
    tuning = Tuning(sample_time=1e-3, input_weight=5e-3)  # Table 1: T, λ; W = I, q̄ mid-range
    return Scenario(
        name="paper-planar4",
        description="Section 4 of the paper: 4-link planar arm, circle r = 1 m in 3 s, Tables 1-2",
        robot=robot,
        task=PositionTask(robot, reference),
        bounds=bounds,
        q0=q0,
        tuning=tuning,
        predictive=PredictiveConfig.from_tuning(tuning, order=2),
        paper_claims=True,
    )


OBSTACLE_MARGIN = 0.02
"""d_margin of the built-ins with obstacles [m]."""
OBSTACLE_REACH = 0.15
"""The broad phase of the planar built-ins with obstacles [m]: pairs farther apart get no row
(the margin plus 13 cm, more than the arm's plan moves a link between two cycles)."""
PLANAR_LINK_RADIUS = 0.05
"""Radius of the planar arm's link capsules in the built-ins with obstacles [m]."""


def planar4_obstacle() -> Scenario:
    """The paper's arm and circle with a disc in the way of its elbow, not of its end effector.

    The disc (centre (−1.6, 0.2) m, radius 0.1 m) lies where link 2 passes on the paper's run:
    the predictive controller without distance rows drives the link 3.7 cm into it while the
    end effector stays 0.9 m away. The links are capsules of radius 5 cm; the margin is 2 cm.
    Table 1's grid with the viable tail (every cycle nominal on the paper's task, docs/design.md,
    "The viable tail"), two distance rows per control instant.
    """
    scenario = paper_planar4()
    links = PlanarLinks(cast(PlanarArm, scenario.robot), PLANAR_LINK_RADIUS)
    disc = Sphere(np.array([-1.6, 0.2]), 0.1, name="disc")
    scene = CollisionScene(links, [disc], self_collision=False, reach=OBSTACLE_REACH)
    return replace(
        scenario,
        name="planar4-obstacle",
        description="the paper's arm and circle, a disc in the way of link 2",
        predictive=replace(scenario.predictive, grid=TimeGrid.table1(1e-3, tail="viable")),
        paper_claims=False,
        collision=CollisionAvoidance(scene, OBSTACLE_MARGIN, pairs_per_instant=2),
    )


def planar4_crossing() -> Scenario:
    """The paper's arm and circle with a disc that stands on the path, then leaves.

    The disc (radius 0.1 m) stands on the circle 30° ahead of the start until 1.2 s (the end
    effector's reference reaches the margin, 0.17 m from the disc's centre, at 0.375 s and the
    centre at 0.456 s), then moves 0.5 m radially outward by 1.5 s
    (:class:`~predik.collision.shapes.Waypoints`). The end effector cannot leave its path, so
    the task must wait: the controller slows it down along the path (task scaling, docs/design.md
    "Fallbacks"; at k = 1 the cycles that cannot wait start from the measurement,
    :mod:`predik.controllers.predictive`) and resumes once the disc has gone. The run lasts
    4 s, the task's 3 s plus the wait. Otherwise as ``planar4-obstacle``; the rows read the
    disc where it will be at each control instant.
    """
    scenario = planar4_obstacle()
    angle = np.pi / 6
    on_path = np.array([np.cos(angle), 2.0 + np.sin(angle)])
    away = on_path + 0.5 * np.array([np.cos(angle), np.sin(angle)])
    motion = Waypoints(np.array([0.0, 1.2, 1.5]), np.array([on_path, on_path, away]))
    disc = Sphere(on_path, 0.1, motion=motion, name="disc")
    links = PlanarLinks(cast(PlanarArm, scenario.robot), PLANAR_LINK_RADIUS)
    scene = CollisionScene(links, [disc], self_collision=False, reach=OBSTACLE_REACH)
    return replace(
        scenario,
        name="planar4-crossing",
        description="the paper's arm and circle, a disc on the path that leaves after 1.2 s",
        collision=CollisionAvoidance(scene, OBSTACLE_MARGIN, pairs_per_instant=2),
        duration=4.0,
    )


def _robots_module(name: str) -> ModuleType:
    """:mod:`predik.scenarios.robots`, imported on first use (it imports Pinocchio).

    Raises:
        ScenarioError: If Pinocchio is not installed; the message names the extra of ``name``.
    """
    try:
        from . import robots
    except ModuleNotFoundError as error:
        if error.name != _EXTRA_MODULE[_NEEDS_EXTRA[name]]:
            raise
        raise _missing_extra(name) from error
    return robots


def panda_circle() -> Scenario:
    """Franka Panda, circle in a vertical plane: :func:`predik.scenarios.robots.panda_circle`."""
    scenario: Scenario = _robots_module("panda-circle").panda_circle()
    return scenario


def panda_obstacle() -> Scenario:
    """The Panda's circle, a ball by the forearm: :func:`predik.scenarios.robots.panda_obstacle`."""
    scenario: Scenario = _robots_module("panda-obstacle").panda_obstacle()
    return scenario


def ur5_line() -> Scenario:
    """UR5, straight line, position only: :func:`predik.scenarios.robots.ur5_line`."""
    scenario: Scenario = _robots_module("ur5-line").ur5_line()
    return scenario


def panda_teleop() -> Scenario:
    """Franka Panda at k = 3 on a stream: :func:`predik.scenarios.teleop.panda_teleop`."""
    _robots_module("panda-teleop")  # Pinocchio, or the error naming the extra
    from .teleop import panda_teleop as build

    return build()


# name: (description for ``predik scenarios``, factory)
_BUILTINS: dict[str, tuple[str, Callable[[], Scenario]]] = {
    "paper-planar4": (
        "the paper's Section 4: 4-link planar arm, circle r = 1 m in 3 s, Tables 1-2",
        paper_planar4,
    ),
    "planar4-obstacle": (
        "the paper's arm and circle with a disc in the way of link 2 (distance rows)",
        planar4_obstacle,
    ),
    "planar4-crossing": (
        "the paper's arm and circle, a disc on the path that leaves after 1.2 s (the task waits)",
        planar4_crossing,
    ),
    "panda-circle": (
        "Franka Panda (7 joints): circle r = 0.15 m in a vertical plane, orientation fixed, k = 2",
        panda_circle,
    ),
    "panda-obstacle": (
        "Franka Panda's circle with a ball in the way of the forearm (distance rows)",
        panda_obstacle,
    ),
    "ur5-line": (
        "UR5 (6 joints): straight line of 0.36 m, position only (redundant by 3), k = 2",
        ur5_line,
    ),
    "panda-teleop": (
        "Franka Panda (7 joints): 90 Hz teleoperation stream with jumps and a stop, pose, k = 3",
        panda_teleop,
    ),
}
