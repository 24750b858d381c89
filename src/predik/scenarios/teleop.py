"""The built-in ``panda-teleop``: the Panda at k = 3 following a recorded-like target stream.

This module imports Pinocchio (through :mod:`predik.scenarios.robots`) and needs Ruckig (the
``[servo]`` extra); :mod:`predik.scenarios.builtin` imports it when the scenario is built.

The stream (:func:`teleop_stream`) is what a teleoperation device at 90 Hz would have sent: a
seeded smooth random walk of the hand's position and orientation, stamped with the jitter of a
real link, with sudden jumps of 5–10 cm (the operator's hand re-grabbing the device) and a stop
(the operator holds still). The streaming reference (:mod:`predik.tasks.streaming`) turns it
into a jerk-limited reference within Cartesian bounds chosen by :func:`cartesian_limits`.
"""

from __future__ import annotations

import numpy as np

from ..controllers.predictive import PredictiveConfig
from ..exceptions import ScenarioError
from ..limits.bounds import JointBounds
from ..robots.pinocchio import PinocchioRobot
from ..tasks.orientation import so3_exp
from ..tasks.streaming import (
    RUCKIG_AVAILABLE,
    MotionLimits,
    StreamingPoseTask,
    StreamingReference,
    TargetStream,
)
from ..tasks.task import check_initial_error
from ..timegrid import TimeGrid
from ..validation import FloatArray, as_float_array
from .robots import robot_home, urdf_tuning
from .scenario import Scenario, assumed_bounds

TELEOP_DURATION = 10.0  # [s]
TELEOP_RATE = 90.0  # [Hz]: a VR controller's rate
TELEOP_SEED = 14
TELEOP_JUMPS = (2.0, 4.5, 8.0)  # [s]: stamps of the sudden jumps
TELEOP_STOP = (6.0, 7.0)  # [s]: the operator holds still
TELEOP_BUDGET = (1.0, 1.0, 0.25)  # shares of the joint velocity, acceleration, jerk bounds


def teleop_stream(
    position: FloatArray,
    rotation: FloatArray,
    duration: float = TELEOP_DURATION,
    rate: float = TELEOP_RATE,
    seed: int = TELEOP_SEED,
    box: float = 0.12,
) -> TargetStream:
    """A deterministic, recorded-like stream of hand poses from ``(position, rotation)``.

    - Stamps: ``k / rate`` plus a uniform jitter of 0–2 ms (the first stamp 0), as a device's
      packets arrive.
    - Position: a smooth random walk, its velocity an Ornstein–Uhlenbeck process per axis
      (time constant 0.5 s, 0.06 m/s rms), kept within ``±box`` m of the start by reflecting
      the velocity; plus a jump of 5–10 cm in a random direction at each of
      :data:`TELEOP_JUMPS` (kept: the walk goes on from the jumped position, the jump's sign
      chosen to stay inside the box).
    - Orientation: ``Exp(φ) R0`` with φ a random walk of the same kind (0.7 s, 0.15 rad/s rms)
      within ±0.3 rad per axis.
    - A stop: the target holds still over :data:`TELEOP_STOP`.

    Args:
        position: The hand's start position [m], ``(3,)``; the first target.
        rotation: The hand's start orientation, ``(3, 3)``.
        duration: Length of the stream [s].
        rate: Nominal sample rate [Hz].
        seed: Seed of NumPy's ``default_rng``.
        box: Half side of the box around the start the walk stays in [m].
    """
    p0 = as_float_array("position", position, (3,))
    R0 = as_float_array("rotation", rotation, (3, 3))
    rng = np.random.default_rng(seed)
    n = round(duration * rate) + 1
    dt = 1.0 / rate
    times = np.arange(n) * dt + rng.uniform(0.0, 2e-3, n)
    times[0] = 0.0
    times = np.minimum(times, duration)

    def walk(tau: float, rms: float, limit: float) -> FloatArray:
        decay = np.exp(-dt / tau)
        kick = rms * np.sqrt(1.0 - decay**2)
        noise = rng.standard_normal((n, 3))
        velocity, value = np.zeros(3), np.zeros(3)
        values = np.empty((n, 3))
        for k in range(n):
            values[k] = value
            velocity = decay * velocity + kick * noise[k]
            if TELEOP_STOP[0] <= times[k] < TELEOP_STOP[1]:
                continue  # the operator holds still (the device still sends the pose)
            value = value + velocity * dt
            out = np.abs(value) > limit
            velocity[out] = -velocity[out]  # reflect at the box
            value = np.clip(value, -limit, limit)
        return values

    offsets = walk(0.5, 0.06, box)
    angles = walk(0.7, 0.15, 0.3)
    for stamp in TELEOP_JUMPS:
        direction = rng.standard_normal(3)
        direction /= np.linalg.norm(direction)
        jump = rng.uniform(0.05, 0.10) * direction
        after = times >= stamp
        first = int(np.argmax(after))
        if np.abs(offsets[first] + jump).max() > box + 0.05:
            jump = -jump
        offsets[after] += jump
    rotations = so3_exp(angles) @ R0
    return TargetStream(times, p0 + offsets, rotations)


def cartesian_limits(
    robot: PinocchioRobot,
    q0: FloatArray,
    bounds: JointBounds,
    budget: tuple[float, float, float] = TELEOP_BUDGET,
) -> tuple[MotionLimits, MotionLimits]:
    r"""Per-axis Cartesian bounds of the generator from the joint bounds at ``q0``.

    A twist ẋ of the hand needs the joint velocity ``J⁺ ẋ``, at most ``‖J⁺(q0)‖₂ ‖ẋ‖``; with
    every one of the six axes at its bound b, ``‖ẋ‖ = √6 b``. The bound of each derivative d
    (velocity, acceleration, jerk; m and rad alike) is

    .. math::
        b_d = \text{budget}_d \cdot \frac{\min_j \bar q^{(d)}_j}{\sqrt 6\,\|J^+(q_0)\|_2},

    rounded down to two significant digits: the reference's worst case needs at most
    ``budget_d`` of the tightest joint bound near q0. The jerk gets a quarter: the joints'
    jerk also carries the rates of the Jacobian (J̇, J̈ times q̇ and q̈) and the CLIK feedback,
    and with the full jerk budget the Panda's run on :func:`teleop_stream` relaxes its task in
    96 % of the cycles (docs/servo.md); what is left far from q0 is task scaling's.

    Returns:
        ``(linear, angular)`` limits, equal (m and rad alike).
    """
    J = robot.frame_jacobian(q0)
    gain = float(np.sqrt(6.0) / np.linalg.svd(J, compute_uv=False)[-1])  # √6 ‖J⁺‖
    values = []
    for derivative, share in zip((1, 2, 3), budget, strict=True):
        lo, hi = bounds.of(derivative)
        tightest = float(np.min(np.minimum(-lo, hi)))
        value = share * tightest / gain
        scale = 10.0 ** (np.floor(np.log10(value)) - 1)
        values.append(float(np.floor(value / scale) * scale))
    limits = MotionLimits(*values)
    return limits, limits


def panda_teleop(tail: str = "viable") -> Scenario:
    """Franka Panda at k = 3 servoing to a 90 Hz stream of hand poses for 10 s.

    The stream is :func:`teleop_stream` from the "ready" pose; the reference is generated by a
    :class:`~predik.tasks.streaming.StreamingReference` within :func:`cartesian_limits`
    (the joint velocity and acceleration bounds at q0, a quarter of the jerk's: 0.19 m/s,
    0.67 m/s², 84 m/s³ and the same in rad); the task is the full pose. The datasheet's velocity,
    acceleration and jerk bounds (k = 3 bounds all of them over the horizon), 1 kHz, four input
    steps ending at 1, 8, 64 and 512 ms (:meth:`TimeGrid.growing`) with the viable tail
    (docs/servo.md compares it with the zero tail and with Table 1's grid). ``predik compare``
    runs the predictive controller at k = 3 and pink at velocity level on the same stream
    (pink with its position and velocity limits, servoing to the raw targets).

    Args:
        tail: The input after the control horizon (``"viable"`` or ``"zero"``).

    Raises:
        ScenarioError: If Ruckig is not installed.
    """
    if not RUCKIG_AVAILABLE:
        raise ScenarioError(
            'scenario "panda-teleop" needs the [servo] extra: pip install "predik[servo]"'
        )
    robot = PinocchioRobot.from_model("panda")
    q0 = as_float_array("home", robot_home("panda"), (robot.n_joints,))
    p0, R0 = robot.frame_pose(q0)
    linear, angular = cartesian_limits(robot, q0, robot.bounds)
    reference = StreamingReference(p0, linear, R0, angular, duration=TELEOP_DURATION)
    reference.replay(teleop_stream(p0, R0))
    task = StreamingPoseTask(robot, reference)
    task.check_workspace()
    check_initial_error(task, q0, 1e-9)
    tuning = urdf_tuning(robot, q0)
    grid = TimeGrid.four_step(1e-3, tail=tail)  # type: ignore[arg-type]
    return Scenario(
        name="panda-teleop",
        description="Franka Panda at k = 3, 90 Hz teleoperation stream with jumps, pose, 10 s",
        robot=robot,
        task=task,
        bounds=robot.bounds,
        q0=q0,
        tuning=tuning,
        predictive=PredictiveConfig.from_tuning(tuning, order=3, grid=grid),
        # pink as its users servo with it: position and velocity limits, no AccelerationLimit
        # (with it, pink overshoots the jumps and 166 of its QPs fail: docs/servo.md).
        velocity_rate_limit=False,
        assumed_bounds=assumed_bounds(robot, robot.bounds),
        comparison_runs=(("predictive", 3), ("pink", 1)),
    )
