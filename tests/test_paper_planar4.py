"""The paper's Section 4 (paper-planar4) in closed loop, checked against independent numbers.

Bounds of Table 2, the circle's closed form and the forward kinematics are all re-derived here;
only the run itself comes from predik.
"""

from __future__ import annotations

import numpy as np
import pytest

import predik
from conftest import planar_fk, trapezoidal_progress
from predik.scenarios import get_builtin

T = 1e-3
HALF = np.pi / 2
Q_MIN = np.array([0.0, -HALF, -HALF, -HALF])  # Table 2
Q_MAX = np.array([np.pi, HALF, HALF, HALF])
QD_MAX, QDD_MAX = 4.0, 100.0
TOL = 1e-9


def circle(t: np.ndarray) -> np.ndarray:
    """Centre (0, 2), radius 1, from (1, 2) counter-clockwise, trapezoidal speed (0.5 s)."""
    theta = 2 * np.pi * trapezoidal_progress(t, 3.0, 0.5)
    return np.stack((np.cos(theta), 2.0 + np.sin(theta)), axis=1)


def test_initial_configuration() -> None:
    scenario = get_builtin("paper-planar4")
    np.testing.assert_allclose(
        scenario.q0, [2.16681, -0.38442, -1.20168, -0.94243], rtol=0, atol=1e-5
    )
    np.testing.assert_allclose(planar_fk(scenario.q0, np.ones(4)), [1.0, 2.0], atol=1e-10)
    assert (scenario.q0 >= Q_MIN).all()
    assert (scenario.q0 <= Q_MAX).all()


@pytest.fixture(scope="module")
def runs() -> dict[int, predik.RunResult]:
    scenario = get_builtin("paper-planar4")
    results = {}
    for k in (1, 2):
        controller = scenario.make_controller("predictive", order=k)
        results[k] = predik.simulate(controller, scenario.initial_state(k), scenario=scenario.name)
    return results


@pytest.mark.slow
@pytest.mark.parametrize("k", [1, 2])
def test_bounds_hold_at_every_sample(k: int, runs: dict[int, predik.RunResult]) -> None:
    log = runs[k].log
    assert log.cycles_done == 3000
    q = log.state[:, :, 0]  # (3001, 4)
    assert (q >= Q_MIN - TOL).all()
    assert (q <= Q_MAX + TOL).all()
    qd = log.command if k == 1 else log.state[:, :, 1]
    assert np.abs(qd).max() <= QD_MAX + TOL
    if k == 2:
        assert np.abs(log.command).max() <= QDD_MAX + TOL  # q̈ is the input
        qdd = log.command
    else:
        # Finite difference of the commanded velocity, from rest.
        qdd = np.diff(log.command, axis=0, prepend=np.zeros((1, 4))) / T
    assert np.abs(qdd).max() <= QDD_MAX
    # The metrics report the same (no violation beyond the tolerance).
    violation = runs[k].metrics["violation"]
    assert violation["position"] <= TOL
    assert violation["velocity"] <= TOL
    if k == 2:
        assert violation["acceleration"] <= TOL
    assert runs[k].metrics["peak"]["acceleration"] == pytest.approx(np.abs(qdd).max())


@pytest.mark.slow
@pytest.mark.parametrize("k", [1, 2])
def test_end_effector_stays_on_the_circle(k: int, runs: dict[int, predik.RunResult]) -> None:
    log = runs[k].log
    reached = np.array([planar_fk(q, np.ones(4)) for q in log.state[:, :, 0]])
    error = np.linalg.norm(reached - circle(log.time), axis=1)
    assert error.max() <= 1e-4
    assert runs[k].metrics["task_error_max"] == pytest.approx(error.max(), rel=0, abs=1e-12)
    # The circle is closed: back at (1, 2) after 3 s.
    np.testing.assert_allclose(reached[-1], [1.0, 2.0], atol=1e-4)


@pytest.mark.slow
def test_no_fault_and_reported_levels(runs: dict[int, predik.RunResult]) -> None:
    for k in (1, 2):
        metrics = runs[k].metrics
        assert metrics["levels"]["fault"] == 0
        assert metrics["fallback_cycles"] == int(np.count_nonzero(runs[k].log.level > 0))
        assert metrics["qp"]["variables"] == 40
        assert metrics["qp"]["equalities"] == 20
