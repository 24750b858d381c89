r"""The commands executed by MuJoCo: a physics plant behind :class:`RobotInterface`.

Each :meth:`MujocoRobot.write` runs a joint-level controller over the MuJoCo substeps of one
period, tracking the command's q, q̇, q̈ (:class:`~predik.simulation.realtime.JointCommand`):

- the reference inside the period is the command's polynomial, integrated back from its end
  state with the input held: at τ = T − s before the end, q_r = q_T − q̇_T τ + q̈_T τ²/2 −
  u₃ τ³/6, q̇_r = q̇_T − q̈_T τ + u₃ τ²/2, q̈_r = q̈_T − u₃ τ (u₃ the jerk for k = 3, else 0;
  for k = 1 q̈_T = 0: a velocity servo on the piecewise-constant velocity);
- **computed torque** with MuJoCo's inverse dynamics (``mj_inverse``: M(q) a + c(q, q̇) + g(q)):
  τ = ID(q, q̇, q̈_r + K_d (q̇_r − q̇) + K_p (q_r − q)), K_p = ω², K_d = 2 ζ ω
  (:class:`ServoGains`: ω = 60 rad/s for k ≥ 2, 1000 rad/s for the velocity servo of k = 1),
  gravity compensation included;
- τ clipped to the URDF's effort limits (:attr:`MujocoModel.effort_limit`), written as
  ``qfrc_applied``, one ``mj_step`` (RK4) per substep.

:meth:`MujocoRobot.read` returns the measured state: q, q̇ (and for k = 3 MuJoCo's q̈), with
seeded Gaussian noise when asked; with ``command_delay`` each command is executed one period
late (the first period holds the initial state). The servo itself runs on MuJoCo's true state,
as a drive's own loop at a rate far above predik's would. The plant keeps what the metrics need
(:meth:`~MujocoRobot.executed_states`, :meth:`~MujocoRobot.plant_metrics`).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..robots.base import Robot
from ..robots.mujoco import MujocoModel, mujoco_model, require_mujoco
from ..validation import FloatArray, as_float_array, as_order, as_positive_float
from .metrics import PlantMetrics, plant_metrics
from .physics import PlantOptions
from .realtime import JointCommand

with contextlib.suppress(ImportError):  # require_mujoco() says how to install it
    import mujoco

DEFAULT_SUBSTEP = 2.5e-4
"""Longest MuJoCo step h [s]: a 1 kHz period is run in 4 substeps."""


@dataclass(frozen=True)
class ServoGains:
    """The joint-level controller's error dynamics ë + 2 ζ ω ė + ω² e = 0.

    Attributes:
        bandwidth: ω for k ≥ 2 [rad/s]. With the exact model (MuJoCo's own inverse dynamics)
            the feed-forward q̈_r does the tracking and the feedback only removes what the
            discretisation, the clipping and the noise leave: ω = 60 rad/s (about 10 Hz) damps
            an error within ~50 ms, keeps ω h ≪ 1 for the 0.25 ms substeps, and turns a
            measured-position noise of 10⁻⁴ rad into a torque of only M ω² 10⁻⁴.
        velocity_bandwidth: ω for k = 1 [rad/s], the velocity servo: a velocity command
            steps at every period and has no feed-forward acceleration, so the servo must
            reach it within a fraction of T: 1000 rad/s (a time constant 1 / (2 ζ ω) of
            0.5 ms, ω h = 0.25 at the 0.25 ms substeps, stable with RK4).
        damping: ζ [-] (1: critically damped).
    """

    bandwidth: float = 60.0
    velocity_bandwidth: float = 1000.0
    damping: float = 1.0

    def __post_init__(self) -> None:
        as_positive_float("bandwidth", self.bandwidth)
        as_positive_float("velocity_bandwidth", self.velocity_bandwidth)
        as_positive_float("damping", self.damping)

    def gains(self, order: int) -> tuple[float, float]:
        """(K_p, K_d) = (ω², 2 ζ ω) [1/s², 1/s] of the servo for commands of order k."""
        omega = self.velocity_bandwidth if order == 1 else self.bandwidth
        return omega**2, 2.0 * self.damping * omega


class MujocoRobot:
    """A robot's MuJoCo model under a joint-level controller, lock-stepped with predik's loop.

    Args:
        model: The MuJoCo model (:func:`~predik.robots.mujoco.mujoco_model`).
        order: k of the commands.
        initial_state: ξ0, joint-major ``(n k,)``; the arm starts there.
        sample_time: T [s].
        options: Noise, delay and seed (:class:`~predik.simulation.physics.PlantOptions`).
        gains: The servo (:class:`ServoGains`).
        substep: Longest MuJoCo step [s]; the period is split into ⌈T / substep⌉ equal steps.

    Raises:
        InvalidInputError: A shape, order or sample time that does not fit.
    """

    def __init__(
        self,
        model: MujocoModel,
        order: int,
        initial_state: ArrayLike,
        sample_time: float,
        options: PlantOptions | None = None,
        gains: ServoGains | None = None,
        substep: float = DEFAULT_SUBSTEP,
    ) -> None:
        require_mujoco()
        self.order = as_order(order)
        self.sample_time = as_positive_float("sample_time", sample_time)
        self.n_joints = model.n_joints
        self.options = options or PlantOptions(kind="mujoco")
        self.gains = gains or ServoGains()
        n, k = self.n_joints, self.order
        state = as_float_array("initial_state", initial_state, (n * k,)).reshape(n, k)
        self.mujoco = model
        self.substeps = int(np.ceil(self.sample_time / as_positive_float("substep", substep)))
        self._model = model.model
        self._model.opt.timestep = self.sample_time / self.substeps
        self._model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
        self._data = mujoco.MjData(self._model)
        self._inverse = mujoco.MjData(self._model)
        self._qpos, self._dof = model.qpos_index, model.dof_index
        self._data.qpos[self._qpos] = state[:, 0]
        if k > 1:
            self._data.qvel[self._dof] = state[:, 1]
        mujoco.mj_forward(self._model, self._data)
        self._rng = np.random.default_rng(self.options.seed)
        # The command in flight with a delay: the first period holds ξ0 at rest.
        zeros = np.zeros(n)
        self._pending = JointCommand(zeros, state[:, 0].copy(), zeros, zeros)
        self._states = [self._true_state()]
        self._torque_peak = np.zeros(n)
        self._tracking: list[FloatArray] = []
        # (s_j): the substeps' times from the start of the period, and τ_j = T - s_j.
        self._before_end = self.sample_time - np.arange(self.substeps) * self._model.opt.timestep

    @classmethod
    def for_robot(
        cls,
        robot: Robot,
        order: int,
        initial_state: ArrayLike,
        sample_time: float,
        options: PlantOptions | None = None,
    ) -> MujocoRobot:
        """The plant of ``robot`` (its MuJoCo model built here)."""
        return cls(mujoco_model(robot), order, initial_state, sample_time, options)

    def __repr__(self) -> str:
        return (
            f"MujocoRobot(n_joints={self.n_joints}, order={self.order}, "
            f"substeps={self.substeps}, options={self.options!r})"
        )

    @property
    def data(self) -> object:
        """MuJoCo's ``MjData`` of the plant (its true state)."""
        return self._data

    def _true_state(self) -> FloatArray:
        """ξ from MuJoCo, ``(n, k)``: q, q̇ and for k = 3 q̈ (of the last step)."""
        columns = [self._data.qpos[self._qpos], self._data.qvel[self._dof], self._data.qacc]
        if self.order == 3:
            columns[2] = self._data.qacc[self._dof]
        return np.stack(columns[: self.order], axis=1).copy()

    def read(self) -> FloatArray:
        """The measured state ξ, joint-major ``(n k,)``, noisy if asked."""
        state = self._true_state()
        sigma = (self.options.position_noise, self.options.velocity_noise)
        for d in range(min(self.order, 2)):
            if sigma[d]:
                state[:, d] += self._rng.normal(0.0, sigma[d], self.n_joints)
        return state.ravel()

    def write(self, command: JointCommand) -> None:
        """Run the servo over one period toward ``command`` (or the previous one, delayed)."""
        if command.input.shape != (self.n_joints,):
            raise InvalidInputError(
                f"command.input must have shape ({self.n_joints},), got {command.input.shape}"
            )
        executed = command
        if self.options.command_delay:
            executed, self._pending = self._pending, command
        for tau in self._before_end:
            torque = self._servo_torque(executed, tau, self._model.opt.timestep)
            np.maximum(self._torque_peak, np.abs(torque), out=self._torque_peak)
            self._data.qfrc_applied[self._dof] = torque
            mujoco.mj_step(self._model, self._data)
        if self.order == 3:  # q̈ at the period's end, under the servo's torque there
            self._data.qfrc_applied[self._dof] = self._servo_torque(executed, 0.0)
            mujoco.mj_forward(self._model, self._data)
        self._states.append(self._true_state())
        self._tracking.append(np.abs(self._data.qpos[self._qpos] - executed.position))

    def _servo_torque(self, command: JointCommand, tau: float, held: float = 0.0) -> FloatArray:
        """The computed torque toward ``command``'s reference τ seconds before its end, clipped.

        The feed-forward q̈_r is taken ``held / 2`` later: the mean of a ramp (k = 3) over the
        ``held`` seconds the torque is held.
        """
        jerk = command.input if self.order == 3 else 0.0
        q_r = (
            command.position
            - command.velocity * tau
            + command.acceleration * (tau * tau / 2.0)
            - jerk * (tau**3 / 6.0)
        )
        qd_r = command.velocity - command.acceleration * tau + jerk * (tau * tau / 2.0)
        qdd_r = command.acceleration - jerk * (tau - held / 2.0)
        data, inverse = self._data, self._inverse
        kp, kd = self.gains.gains(self.order)
        inverse.qpos[:] = data.qpos
        inverse.qvel[:] = data.qvel
        inverse.qacc[self._dof] = (
            qdd_r + kd * (qd_r - data.qvel[self._dof]) + kp * (q_r - data.qpos[self._qpos])
        )
        mujoco.mj_inverse(self._model, inverse)
        effort = self.mujoco.effort_limit
        torque: FloatArray = np.clip(inverse.qfrc_inverse[self._dof], -effort, effort)
        return torque

    def executed_states(self) -> FloatArray:
        """MuJoCo's states after each period, ξ0 first, ``(periods + 1, n, k)`` (no noise)."""
        return np.array(self._states)

    def plant_metrics(self) -> PlantMetrics:
        """``torque_peak_ratio`` and ``command_tracking_error_max`` of the periods run."""
        tracking = np.array(self._tracking).reshape(-1, self.n_joints)
        return plant_metrics(self._torque_peak, self.mujoco.effort_limit, tracking)
