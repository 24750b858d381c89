"""Built-in scenarios, by name: every entry is in the table :data:`_BUILTINS` below.

The URDF robots' built-ins (``panda-circle``, ``ur5-line``) live in
:mod:`predik.scenarios.robots`, which imports Pinocchio (the ``[robots]`` extra): their factories
here import it only when the scenario is built, so listing or loading the planar built-ins needs
no Pinocchio.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.util import find_spec
from types import ModuleType

import numpy as np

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
from .scenario import Scenario

# The built-ins that need an optional extra, the extra, and the module that tells it is installed.
_NEEDS_EXTRA = {"panda-circle": "robots", "ur5-line": "robots", "panda-teleop": "robots"}
_EXTRA_MODULE = {"robots": "pinocchio"}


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
    "panda-circle": (
        "Franka Panda (7 joints): circle r = 0.15 m in a vertical plane, orientation fixed, k = 2",
        panda_circle,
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
