"""Build a scenario from scratch: a 5-link arm tracing a line, velocity-level control (k = 1)."""

import tempfile
from pathlib import Path

import numpy as np

import predik
from predik.robots.initial import closest_configuration

robot = predik.PlanarArm([0.4, 0.4, 0.3, 0.3, 0.2])
bounds = predik.JointBounds.symmetric(
    position_min=np.full(5, -2.0), position_max=np.full(5, 2.0), velocity=2.0, acceleration=50.0
)
reference = predik.CartesianReference(predik.Line([1.2, 0.3], [0.4, 0.9]), predik.Quintic(2.0))
task = predik.PositionTask(robot, reference)
task.check_workspace()  # raises WorkspaceError if the line leaves the reach of the arm

config = predik.PredictiveConfig(order=1, grid=predik.TimeGrid.table1(sample_time=1e-3))
controller = predik.PredictiveController(task, bounds, config)
q0 = closest_configuration(robot, [1.2, 0.3], bounds)  # on the start point, near mid-range
result = predik.simulate(controller, q0)

qp = controller.problem.copy()  # the QP of the last cycle: inspect it or save it
qp.save(Path(tempfile.gettempdir()) / "last_cycle_qp.npz")
print(result.metrics["task_error_max"], result.metrics["peak"], qp.n_variables)
