"""Prediction matrices L_d, F_d (eqs. 19-29) against expm and a fine-step RK4 rollout."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from conftest import arm_matrices, expm_prediction, integral_expm_b, rk4_prediction
from predik import PredictionModel, TimeGrid
from predik.model import zero_order_hold

TOL = 1e-10


def random_grid(seed: int, tail: str) -> TimeGrid:
    """Irregular grid: random step ends; prediction instants mixing step ends, points inside
    steps and points past the control horizon."""
    gen = np.random.default_rng(seed)
    T = 1e-3 * (1.0 + gen.random())
    ends = T + np.cumsum(np.concatenate(([0.0], gen.uniform(0.2, 3.0, 5) * T)))  # c = 6
    inside = gen.uniform(0.0, ends[-1], 6)
    beyond = ends[-1] + np.cumsum(gen.uniform(0.5, 40.0, 5) * T)
    taus = np.unique(np.concatenate((ends[[0, 2, 5]], inside, beyond)))
    taus = taus[taus > 0]
    return TimeGrid(T, ends, taus, tail)


def grids(tail: str) -> list[TimeGrid]:
    return [TimeGrid.table1(1e-3, tail), random_grid(1, tail), random_grid(2, tail)]


CASES = [
    (k, n, tail, g)
    for k in (1, 2, 3)
    for n in (1, 2, 4, 7)
    for tail in ("zero", "hold")
    for g in range(3)
]


@pytest.mark.parametrize(("k", "n", "tail", "g"), CASES)
def test_prediction_matrices_match_expm_and_rk4(k: int, n: int, tail: str, g: int) -> None:
    grid = grids(tail)[g]
    model = PredictionModel(k, n, grid)
    taus, ends = grid.prediction_times, grid.control_ends
    p, c = taus.size, ends.size
    for d in range(k + 1):
        L, F = model.L(d), model.F(d)
        assert L.shape == (n * p, n * k)
        assert F.shape == (n * p, n * c)
        L_ref, F_ref = expm_prediction(k, n, d, taus, ends, tail)
        np.testing.assert_allclose(L, L_ref, rtol=0, atol=TOL)
        np.testing.assert_allclose(F, F_ref, rtol=0, atol=TOL)
        L_sim, F_sim = rk4_prediction(k, n, d, taus, ends, tail)
        np.testing.assert_allclose(L, L_sim, rtol=0, atol=TOL)
        np.testing.assert_allclose(F, F_sim, rtol=0, atol=TOL)


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("tail", ["zero", "hold"])
def test_at_arbitrary_instants_matches_expm(k: int, tail: str, rng: np.random.Generator) -> None:
    """``at()`` at instants that are neither step ends nor prediction instants."""
    grid = TimeGrid.table1(1e-3, tail)
    model = PredictionModel(k, 1, grid)
    times = np.sort(rng.uniform(1e-5, 0.8, 13))
    for d in range(k + 1):
        L_j, F_j = model.at(times, d)
        L_ref, F_ref = expm_prediction(k, 1, d, times, grid.control_ends, tail)
        np.testing.assert_allclose(L_j, L_ref, rtol=0, atol=TOL)
        np.testing.assert_allclose(F_j, F_ref, rtol=0, atol=TOL)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_input_is_a_left_limit_at_step_ends(k: int) -> None:
    """d = k: at τ = b_i the value is u_i (docs/design.md, "Task instants"); then u_{i+1}."""
    grid = TimeGrid.table1(1e-3)
    model = PredictionModel(k, 1, grid)
    ends = grid.control_ends
    _, F_at = model.at(ends, k)
    np.testing.assert_array_equal(F_at, np.eye(ends.size))
    _, F_after = model.at(ends[:-1] + 1e-7, k)
    np.testing.assert_array_equal(F_after, np.eye(ends.size, k=1)[:-1])
    # Zero tail: nothing after b_c; hold tail: the last input.
    _, F_tail = model.at([ends[-1] + 1e-3], k)
    np.testing.assert_array_equal(F_tail, np.zeros((1, ends.size)))
    hold = PredictionModel(k, 1, TimeGrid.table1(1e-3, "hold"))
    _, F_hold = hold.at([ends[-1] + 1e-3], k)
    np.testing.assert_array_equal(F_hold, np.eye(ends.size)[-1:])


def test_table1_velocity_rows_at_step_ends_for_k1() -> None:
    """For k = 1, F_1c = I and L_1c = 0 (the paper's remark after (33))."""
    model = PredictionModel(1, 3, TimeGrid.table1())
    L1c, F1c = model.at(model.grid.control_ends, 1)
    np.testing.assert_array_equal(F1c, np.eye(10))
    np.testing.assert_array_equal(L1c, np.zeros((10, 1)))
    # ... and they are the first N_c rows of F_1 (the step ends are the first 10 τ).
    np.testing.assert_array_equal(model.F(1)[: 3 * 10], np.kron(F1c, np.eye(3)))


@pytest.mark.parametrize("k", [1, 2, 3])
def test_layout_joint_major_state_time_major_input(k: int, rng: np.random.Generator) -> None:
    """ξ joint-major (15), u and q̂ time-major: check against an index-by-index rollout."""
    n = 3
    grid = random_grid(7, "zero")
    model = PredictionModel(k, n, grid)
    xi = rng.standard_normal((n, k))  # row i = [q_i, q̇_i, …]
    u = rng.standard_normal((grid.n_control, n))  # row i = u(t̄_i) for every joint
    xi0 = xi.ravel()  # joint-major
    u_vec = u.ravel()  # time-major
    for d in range(k + 1):
        q_hat = model.L(d) @ xi0 + model.F(d) @ u_vec
        np.testing.assert_allclose(model.predict(xi0, u_vec, d).ravel(), q_hat, atol=1e-12)
        # One joint at a time with the one-joint reference, nothing stacked.
        for joint in range(n):
            L1, F1 = expm_prediction(k, 1, d, grid.prediction_times, grid.control_ends, grid.tail)
            expected = L1 @ xi[joint] + F1 @ u[:, joint]
            np.testing.assert_allclose(q_hat[joint::n], expected, atol=TOL)


def test_matrices_are_read_only() -> None:
    model = PredictionModel(2, 4, TimeGrid.table1())
    arrays = [model.L(0), model.F(0), model.L(1), model.F(1), *model.joint_matrices(2)]
    arrays += [model.grid.control_ends, model.grid.prediction_times]
    for array in arrays:
        assert not array.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            array[0, ...] = 1.0


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("h", [1e-3, 0.37, 2.0])
def test_zero_order_hold_matches_expm(k: int, h: float) -> None:
    A, B, _ = arm_matrices(k, 1)
    E, g = zero_order_hold(k, h)
    np.testing.assert_allclose(E, expm(A * h), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(g, integral_expm_b(A, B, h)[:, 0], rtol=1e-13, atol=1e-15)
