"""Built-in scenarios, by name."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..controllers.predictive import PredictiveConfig
from ..costs.terms import paper_cost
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

_BUILTINS: dict[str, tuple[str, Callable[[], Scenario]]] = {}
# Built-ins registered by optional modules, and the extra that brings each.
_NEEDS_EXTRA = {"panda-circle": "robots", "ur5-line": "robots"}


def register_scenario(name: str, description: str, factory: Callable[[], Scenario]) -> None:
    """Add a built-in scenario (a factory, so that building it costs nothing until asked)."""
    _BUILTINS[name] = (description, factory)


def builtin_scenarios() -> dict[str, str]:
    """``{name: description}`` of the built-in scenarios."""
    return {name: description for name, (description, _) in _BUILTINS.items()}


def get_builtin(name: str) -> Scenario:
    """Build the built-in scenario ``name``.

    Raises:
        ScenarioError: If there is no such built-in.
    """
    if name not in _BUILTINS and name in _NEEDS_EXTRA:
        extra = _NEEDS_EXTRA[name]
        raise ScenarioError(
            f'scenario {name!r} needs the [{extra}] extra: pip install "predik[{extra}]"'
        )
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
    """The paper's Section 4 with Tables 1 and 2 (DESIGN.md §3 for what the paper leaves open).

    A 4-link planar arm with unit links draws the circle of centre (0, 2) and radius 1 from
    (1, 2) in 3 s with a trapezoidal speed (0.5 s acceleration phase, peak 2.51 m/s), minimising
    the joint-range cost (41) with λ = 5·10⁻³, at 1 kHz.
    """
    robot = PlanarArm([1.0, 1.0, 1.0, 1.0])
    bounds = paper_bounds()
    reference = CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5))
    q0 = closest_configuration(robot, [1.0, 2.0], bounds)
    return Scenario(
        name="paper-planar4",
        description="Section 4 of the paper: 4-link planar arm, circle r = 1 m in 3 s, Tables 1-2",
        robot=robot,
        task=PositionTask(robot, reference),
        bounds=bounds,
        q0=q0,
        predictive=PredictiveConfig(order=2, grid=TimeGrid.table1(1e-3), cost=paper_cost(5e-3)),
    )


register_scenario(
    "paper-planar4",
    "the paper's Section 4: 4-link planar arm, circle r = 1 m in 3 s, Tables 1-2",
    paper_planar4,
)
