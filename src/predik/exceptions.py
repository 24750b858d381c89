"""Exceptions raised by predik.

Every error predik raises on purpose derives from :class:`PredikError`, so a caller can catch
the library's errors without catching programming errors (``TypeError`` from a typo, say).
"""

from __future__ import annotations

from typing import Any


class PredikError(Exception):
    """Base class of every exception raised by predik."""


class InvalidInputError(PredikError, ValueError):
    """An argument has the wrong shape, a non-finite value or an inconsistent value.

    The message names the parameter, what was expected and what was received.
    """


class ScenarioError(InvalidInputError):
    """A scenario (built-in name or TOML file) is unknown, unreadable or malformed."""


class InfeasibleProblemError(PredikError):
    """A quadratic program has no solution that satisfies its hard constraints.

    Attributes:
        problem: The :class:`~predik.qp.QuadraticProgram` that was being solved, so that it can be
            saved (``problem.save(path)``) and investigated.
        solver_output: Whatever the backend returned (exit flag, iterations, …).
    """

    def __init__(self, message: str, problem: Any = None, solver_output: Any = None) -> None:
        super().__init__(message)
        self.problem = problem
        self.solver_output = solver_output


class SolverError(PredikError):
    """A QP backend failed for a reason other than infeasibility (numerics, iteration limit)."""

    def __init__(self, message: str, problem: Any = None, solver_output: Any = None) -> None:
        super().__init__(message)
        self.problem = problem
        self.solver_output = solver_output


class WorkspaceError(InvalidInputError):
    """A Cartesian reference leaves the reachable workspace of the robot."""


class RobotModelError(InvalidInputError):
    """A URDF file is missing or malformed, or names a frame or joint that does not exist.

    Raised by :class:`~predik.robots.pinocchio.PinocchioRobot` (the ``[robots]`` extra); defined
    here so that catching it needs no Pinocchio.
    """
