"""The mink baseline of the scenarios (the [mujoco] extra): the controller kind ``"mink"``.

Named in :data:`predik.scenarios.scenario._CONTROLLERS` as ``"module:function"`` and imported on
first use; ``predik compare`` runs it after the pink baseline on URDF robots when mink is
installed (:data:`predik.scenarios.scenario._PEERS`).
"""

from __future__ import annotations

from ..controllers.base import Controller
from ..controllers.mink_ik import MinkController
from ..controllers.peer_collision import mujoco_body_shapes
from ..exceptions import InvalidInputError
from ..robots.mujoco import mujoco_model, require_mujoco
from .scenario import Scenario


def make_mink(scenario: Scenario, order: int | None) -> Controller:
    """The mink baseline on the scenario's MuJoCo model, at velocity level (order 1 or None).

    Configured as the pink baseline: the scenario's bounds, start tolerance and q̄ (or q0) as
    the posture target. With ``scenario.collision``, its obstacles become mocap geoms of mink's
    model and mink's ``CollisionAvoidanceLimit`` keeps the same pairs its margin apart
    (:mod:`predik.controllers.mink_ik`).
    """
    if order not in (None, 1):
        raise InvalidInputError(f"mink is a velocity-level method: order must be 1, got {order!r}")
    require_mujoco("the mink baseline")
    if scenario.robot.position_dim != 3:
        raise InvalidInputError(
            f"the mink baseline needs a URDF robot, scenario {scenario.name!r} has "
            f"{scenario.robot!r}"
        )
    tuning = scenario.tuning
    posture = scenario.q0 if tuning.range_reference is None else tuning.range_reference
    collision = scenario.collision
    obstacles = () if collision is None else collision.scene.obstacles
    model = mujoco_model(
        scenario.robot, obstacles=obstacles, body_shapes=mujoco_body_shapes(collision)
    )
    return MinkController(
        model,
        scenario.task,
        scenario.bounds,
        tuning.sample_time,
        posture=posture,
        start_tolerance=tuning.start_tolerance,
        collision=collision,
    )
