"""Robot models shipped inside installed packages, so that nothing downloads at run time.

``example-robot-data`` (the ``[robots]`` extra) installs its URDF files under
``<prefix>/cmeel.prefix/share/example-robot-data/robots/``, where ``<prefix>`` is one of the
``site-packages`` folders on ``sys.path`` (its 6.0.0 wheel has no Python module). The meshes are
not needed: predik reads the kinematics only.

Each named model also carries the bounds the URDF does not hold (acceleration and jerk) and the
joints to lock. The Franka Panda values are the datasheet's ("Robot and interface specifications",
Franka Emika): q̈_max = [15, 7.5, 10, 12.5, 15, 20, 20] rad/s² and
q⃛_max = [7500, 3750, 5000, 6250, 7500, 10000, 10000] rad/s³. Universal Robots publish no joint
acceleration or jerk limits for the UR5; predik assumes 15 rad/s² and 5000 rad/s³ on every joint
(a conservative choice, not a datasheet value: set your own for a real cell).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from math import pi
from pathlib import Path

from ..exceptions import InvalidInputError

ROBOTS_SUBDIR = ("cmeel.prefix", "share", "example-robot-data", "robots")

#: Acceleration [rad/s²] and jerk [rad/s³] bounds used for a URDF that has no named model and
#: for which the user gives none.
GENERIC_ACCELERATION = 10.0
GENERIC_JERK = 5000.0


@dataclass(frozen=True)
class ModelInfo:
    """A robot model shipped by example-robot-data.

    Attributes:
        relative_path: URDF path under the ``robots`` folder.
        end_effector: Default end-effector frame name.
        locked_joints: Joints removed from the model (held at their neutral position).
        acceleration: Symmetric acceleration bound per joint [rad/s²].
        jerk: Symmetric jerk bound per joint [rad/s³].
        home: A nominal configuration of the unlocked joints [rad].
        source: Where the acceleration and jerk values come from.
    """

    relative_path: str
    end_effector: str
    locked_joints: tuple[str, ...] = ()
    acceleration: tuple[float, ...] = ()
    jerk: tuple[float, ...] = ()
    home: tuple[float, ...] = ()
    source: str = ""


MODELS: dict[str, ModelInfo] = {
    "panda": ModelInfo(
        relative_path="panda_description/urdf/panda.urdf",
        end_effector="panda_hand_tcp",
        locked_joints=("panda_finger_joint1", "panda_finger_joint2"),
        acceleration=(15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
        jerk=(7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0),
        home=(0.0, -pi / 4, 0.0, -3 * pi / 4, 0.0, pi / 2, pi / 4),
        source="Franka Emika Panda datasheet",
    ),
    "ur5": ModelInfo(
        relative_path="ur_description/urdf/ur5_joint_limited_robot.urdf",
        end_effector="tool0",
        acceleration=(15.0,) * 6,
        jerk=(5000.0,) * 6,
        home=(0.0, -pi / 2, pi / 2, -pi / 2, -pi / 2, 0.0),
        source="assumed (Universal Robots publish no joint acceleration limits)",
    ),
}


def robots_directory() -> Path:
    """The ``robots`` folder of example-robot-data.

    Raises:
        InvalidInputError: If example-robot-data is not installed on ``sys.path``.
    """
    for entry in sys.path:
        candidate = Path(entry, *ROBOTS_SUBDIR)
        if candidate.is_dir():
            return candidate
    raise InvalidInputError(
        "the example-robot-data models were not found (looked for "
        f"{'/'.join(ROBOTS_SUBDIR)} under every sys.path entry); install them with "
        "`pip install predik[robots]`"
    )


def model_info(name: str) -> ModelInfo:
    """The :class:`ModelInfo` of a named model (``"panda"``, ``"ur5"``).

    Raises:
        InvalidInputError: If the name is unknown; the message lists the known names.
    """
    if name not in MODELS:
        raise InvalidInputError(
            f"unknown robot model {name!r}; known models: {', '.join(sorted(MODELS))} "
            "(or give the path of a URDF file)"
        )
    return MODELS[name]


def model_urdf(name: str) -> Path:
    """Path of the URDF file of a named model.

    Raises:
        InvalidInputError: If the name is unknown or the file is missing from the installation.
    """
    path = robots_directory() / model_info(name).relative_path
    if not path.is_file():
        raise InvalidInputError(f"the URDF of model {name!r} is missing: {path} does not exist")
    return path
