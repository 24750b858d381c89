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

Every other robot the package ships is available by name too (:func:`model_names`): the names
of example-robot-data's own loader registry (``ur10``, ``talos_arm``, ``tiago``, …; its Python
loader is not installed by the 6.0.0 wheel, so predik keeps the name → file table) and the file
name of every URDF found in the installed folder (``xarm7``, ``z1``, ``so101``, …), or its path
under that folder (``"iris_description/robots/iris.urdf"``, for a file name a loader name
shadows). A few arms
carry a default end-effector frame and the joints to keep (:data:`MODELS`); the others need
``end_effector``. Floating-base robots (quadrupeds, humanoids) load fixed at their root link.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import cache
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
        active_joints: The joints kept (the others locked), instead of ``locked_joints``.
        frame_type: Type of the end-effector frame where its name is shared (``"body"``).
        acceleration: Symmetric acceleration bound per joint [rad/s²].
        jerk: Symmetric jerk bound per joint [rad/s³].
        home: A nominal configuration of the unlocked joints [rad].
        source: Where the acceleration and jerk values come from.
    """

    relative_path: str
    end_effector: str = ""
    locked_joints: tuple[str, ...] = ()
    active_joints: tuple[str, ...] = ()
    frame_type: str | None = None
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
    "ur3": ModelInfo("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur10": ModelInfo("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "z1": ModelInfo(
        "z1_description/urdf/z1.urdf",
        "gripperStator",
        locked_joints=("jointGripper",),
        frame_type="body",  # a link and a joint are both named gripperStator
    ),
    "xarm7": ModelInfo("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "kinova": ModelInfo("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "so101": ModelInfo(
        "so_arm_description/urdf/so101.urdf", "gripper_frame_link", locked_joints=("gripper",)
    ),
    "talos_arm": ModelInfo(
        "talos_data/robots/talos_left_arm.urdf",
        "gripper_left_base_link",
        locked_joints=("gripper_left_joint",),
    ),
    "baxter": ModelInfo(
        "baxter_description/urdf/baxter.urdf",
        "right_gripper",
        active_joints=tuple(f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")),
    ),
    "tiago": ModelInfo(
        "tiago_description/robots/tiago.urdf",
        "arm_tool_link",
        active_joints=("torso_lift_joint", *(f"arm_{i}_joint" for i in range(1, 8))),
    ),
    "tiago_no_hand": ModelInfo(
        "tiago_description/robots/tiago_no_hand.urdf",
        "arm_tool_link",
        active_joints=("torso_lift_joint", *(f"arm_{i}_joint" for i in range(1, 8))),
    ),
}
"""Models with a default end-effector frame and joint selection: arms, and the arm of a mobile
or two-armed robot (Baxter's right arm, TIAGo's torso and arm)."""

LOADER_NAMES: dict[str, str] = {
    "a1": "a1_description/urdf/a1.urdf",
    "anymal": "anymal_b_simple_description/robots/anymal.urdf",
    "anymal_c": "anymal_c_simple_description/urdf/anymal.urdf",
    "anymal_kinova": "anymal_b_simple_description/robots/anymal-kinova.urdf",
    "asr_twodof": "asr_twodof_description/urdf/TwoDofs.urdf",
    "b1": "b1_description/urdf/b1.urdf",
    "bolt": "bolt_description/robots/bolt.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_continuous": (
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf"
    ),
    "double_pendulum_simple": "double_pendulum_description/urdf/double_pendulum_simple.urdf",
    "finger_edu": "finger_edu_description/robots/finger_edu.urdf",
    "go1": "go1_description/urdf/go1.urdf",
    "hector": "hector_description/robots/quadrotor_base.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "icub": "icub_description/robots/icub.urdf",
    "icub_reduced": "icub_description/robots/icub_reduced.urdf",
    "iris": "iris_description/robots/iris_simple.urdf",
    "laikago": "laikago_description/urdf/laikago.urdf",
    "allegro_right_hand": "allegro_hand_description/urdf/allegro_right_hand.urdf",
    "allegro_left_hand": "allegro_hand_description/urdf/allegro_left_hand.urdf",
    "romeo": "romeo_description/urdf/romeo.urdf",
    "simple_humanoid": "simple_humanoid_description/urdf/simple_humanoid.urdf",
    "simple_humanoid_classical": "simple_humanoid_description/urdf/simple_humanoid_classical.urdf",
    "solo8": "solo_description/robots/solo.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "talos": "talos_data/robots/talos_reduced.urdf",
    "talos_box": "talos_data/robots/talos_reduced_box.urdf",
    "talos_full": "talos_data/robots/talos_full_v2.urdf",
    "talos_full_box": "talos_data/robots/talos_full_v2_box.urdf",
    "tiago_dual": "tiago_description/robots/tiago_dual.urdf",
    "ur3_gripper": "ur_description/urdf/ur3_gripper.urdf",
    "ur3_limited": "ur_description/urdf/ur3_joint_limited_robot.urdf",
    "ur5_gripper": "ur_description/urdf/ur5_gripper.urdf",
    "ur5_limited": "ur_description/urdf/ur5_joint_limited_robot.urdf",
    "ur10_limited": "ur_description/urdf/ur10_joint_limited_robot.urdf",
}
"""The names of example-robot-data's loader registry (``example_robot_data.load(name)``) not in
:data:`MODELS`, with their URDF files (its loaders add a free-flyer root to legged robots;
predik keeps every robot fixed at its root link)."""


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


@cache
def _installed() -> dict[str, str]:
    """Name → URDF path under the ``robots`` folder of every installed model, by file name."""
    root = robots_directory()
    found: dict[str, list[str]] = {}
    for path in sorted(root.glob("*/*/*.urdf")):
        name = path.stem.lower().replace("-", "_")
        found.setdefault(name, []).append(path.relative_to(root).as_posix())
    # A file name shared by two packages (anymal.urdf) names neither: the loader names do.
    return {name: paths[0] for name, paths in found.items() if len(paths) == 1}


def _registry() -> dict[str, str]:
    """Every model name → its URDF path under the ``robots`` folder (files that exist)."""
    root = robots_directory()
    named = {name: info.relative_path for name, info in MODELS.items()} | LOADER_NAMES
    registry = {name: path for name, path in named.items() if (root / path).is_file()}
    for name, path in _installed().items():
        registry.setdefault(name, path)
    return registry


def model_names() -> list[str]:
    """The names ``model = NAME`` accepts, sorted: :data:`MODELS`, the loader names, the files.

    Raises:
        InvalidInputError: If example-robot-data is not installed.
    """
    return sorted(_registry())


def model_info(name: str) -> ModelInfo:
    """The :class:`ModelInfo` of a named model (``"panda"``, ``"ur10"``, ``"xarm7"``, …).

    A name outside :data:`MODELS` has no default end-effector frame or bounds.

    Raises:
        InvalidInputError: If the name is unknown; the message lists the known names.
    """
    if name in MODELS:
        return MODELS[name]
    registry = _registry() if isinstance(name, str) else {}
    if isinstance(name, str) and name.endswith(".urdf") and (robots_directory() / name).is_file():
        return ModelInfo(name)  # a path under the robots folder names any file, even shadowed
    if name not in registry:
        raise InvalidInputError(
            f"unknown robot model {name!r}; known models: {', '.join(sorted(registry))} "
            f"(or a file under {robots_directory()}, or the path of a URDF file)"
        )
    return ModelInfo(registry[name])


def model_urdf(name: str) -> Path:
    """Path of the URDF file of a named model.

    Raises:
        InvalidInputError: If the name is unknown or the file is missing from the installation.
    """
    path = robots_directory() / model_info(name).relative_path
    if not path.is_file():
        raise InvalidInputError(f"the URDF of model {name!r} is missing: {path} does not exist")
    return path
