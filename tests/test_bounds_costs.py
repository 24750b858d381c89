"""Costs (38)-(41) against a direct evaluation of their sums; bound rows (36)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import expm_prediction
from predik import (
    InputEffort,
    JointBounds,
    JointRangeAvailability,
    MinimumEffort,
    PredictionModel,
    StateTracking,
    TimeGrid,
    paper_cost,
)
from predik.limits import input_box, stack_rows, state_bound_rows
from predik.limits.horizon import implied_instants


def make_bounds(n: int) -> JointBounds:
    lo = -1.0 - 0.1 * np.arange(n)
    hi = 2.0 + 0.3 * np.arange(n)
    return JointBounds.symmetric(lo, hi, velocity=4.0, acceleration=100.0, jerk=1e4)


def grids() -> list[TimeGrid]:
    return [
        TimeGrid.table1(1e-3),
        TimeGrid(2e-3, [2e-3, 5e-3, 1.1e-2], [1e-3, 2e-3, 4e-3, 1.1e-2, 3e-2, 0.1], "hold"),
    ]


def quadratic(cost, u: np.ndarray, z: np.ndarray) -> float:  # type: ignore[no-untyped-def]
    """½ uᵀHu + (g0 + N z)ᵀ u, without the constant."""
    return float(0.5 * u @ cost.H @ u + (cost.g0 + cost.N @ z) @ u)


def free_positions(model: PredictionModel, xi0: np.ndarray, d: int) -> np.ndarray:
    """q^(d)(τ_j) with u = 0 from the expm reference, shape (p, n)."""
    g = model.grid
    L, _ = expm_prediction(
        model.order, model.n_joints, d, g.prediction_times, g.control_ends, g.tail
    )
    return (L @ xi0).reshape(g.n_prediction, model.n_joints)


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("g", [0, 1])
def test_paper_cost_equals_direct_sum(k: int, g: int, rng: np.random.Generator) -> None:
    """(38) with (41): Σ Δτ_j ‖W(q(τ_j) - q̄)‖² + λ Σ Δt̄_i ‖u_i‖²."""
    n, lam = 4, 5e-3
    grid = grids()[g]
    model = PredictionModel(k, n, grid)
    bounds = make_bounds(n)
    cost = paper_cost(lam).build(model, bounds)
    q_bar = 0.5 * (bounds.position_min + bounds.position_max)
    dtau, dt = grid.prediction_weights, grid.control_durations
    for _ in range(4):
        xi0 = rng.standard_normal(n * k)
        z = np.concatenate((xi0, rng.standard_normal(n)))  # u_prev must not matter
        u = rng.standard_normal(n * grid.n_control)
        q = model.predict(xi0, u, 0)  # (p, n)
        direct = np.sum(dtau * np.sum((q - q_bar) ** 2, axis=1))
        direct += lam * np.sum(dt * np.sum(u.reshape(-1, n) ** 2, axis=1))
        const = np.sum(dtau * np.sum((free_positions(model, xi0, 0) - q_bar) ** 2, axis=1))
        assert quadratic(cost, u, z) + const == pytest.approx(direct, rel=1e-10, abs=1e-12)
    np.testing.assert_allclose(cost.H, cost.H.T, atol=0)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_weighted_joint_range_with_reference(k: int, rng: np.random.Generator) -> None:
    n = 3
    grid = grids()[1]
    model = PredictionModel(k, n, grid)
    W = rng.standard_normal((n, n))
    q_ref = rng.standard_normal(n)
    cost = JointRangeAvailability(W=W, reference=q_ref, weight=2.5).build(model, make_bounds(n))
    xi0, u = rng.standard_normal(n * k), rng.standard_normal(n * grid.n_control)
    z = np.concatenate((xi0, np.zeros(n)))
    e = (model.predict(xi0, u, 0) - q_ref) @ W.T  # rows W(q(τ_j) - r)
    direct = 2.5 * np.sum(grid.prediction_weights * np.sum(e**2, axis=1))
    e0 = (free_positions(model, xi0, 0) - q_ref) @ W.T
    const = 2.5 * np.sum(grid.prediction_weights * np.sum(e0**2, axis=1))
    assert quadratic(cost, u, z) + const == pytest.approx(direct, rel=1e-10)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_minimum_effort_equals_direct_sum(k: int, rng: np.random.Generator) -> None:
    """(40): Σ_{d=1}^{k-1} Σ_j Δτ_j ‖q^(d)(τ_j)‖² + Σ_i Δt̄_i ‖u_i‖² (k = 1: (39))."""
    n = 2
    grid = grids()[0]
    model = PredictionModel(k, n, grid)
    cost = MinimumEffort().build(model, make_bounds(n))
    dtau, dt = grid.prediction_weights, grid.control_durations
    xi0, u = rng.standard_normal(n * k), rng.standard_normal(n * grid.n_control)
    z = np.concatenate((xi0, rng.standard_normal(n)))
    direct = np.sum(dt * np.sum(u.reshape(-1, n) ** 2, axis=1))
    const = 0.0
    for d in range(1, k):
        direct += np.sum(dtau * np.sum(model.predict(xi0, u, d) ** 2, axis=1))
        const += np.sum(dtau * np.sum(free_positions(model, xi0, d) ** 2, axis=1))
    assert quadratic(cost, u, z) + const == pytest.approx(direct, rel=1e-10)


def test_costs_add_and_input_effort_alone(rng: np.random.Generator) -> None:
    model = PredictionModel(2, 2, grids()[0])
    bounds = make_bounds(2)
    total = (JointRangeAvailability() + InputEffort(0.3) + StateTracking(1, weight=0.7)).build(
        model, bounds
    )
    parts = [
        JointRangeAvailability().build(model, bounds),
        InputEffort(0.3).build(model, bounds),
        StateTracking(1, weight=0.7).build(model, bounds),
    ]
    np.testing.assert_allclose(total.H, sum(p.H for p in parts), atol=1e-14)
    np.testing.assert_allclose(total.N, sum(p.N for p in parts), atol=1e-14)
    effort = parts[1]
    u = rng.standard_normal(model.n_input)
    dt = model.grid.control_durations
    assert 0.5 * u @ effort.H @ u == pytest.approx(0.3 * np.sum(np.repeat(dt, 2) * u**2))


@pytest.mark.parametrize("k", [1, 2, 3])
def test_state_bound_rows_evaluate_predictions(k: int, rng: np.random.Generator) -> None:
    """Rows of (36): G u + M z is q^(d)(τ_j) (time-major) at the instants kept, bounds tiled."""
    n = 3
    grid = grids()[0]
    model = PredictionModel(k, n, grid)
    bounds = make_bounds(n)
    blocks = state_bound_rows(model, bounds)
    assert [int(b.derivative[0]) for b in blocks] == list(range(k))
    xi0, u = rng.standard_normal(n * k), rng.standard_normal(n * grid.n_control)
    z = np.concatenate((xi0, rng.standard_normal(n)))
    for d, block in enumerate(blocks):
        beyond = grid.prediction_times > grid.control_horizon + 1e-12  # soft rows, all kept
        kept = ~implied_instants(model, d) | beyond
        taus = grid.prediction_times[kept]
        np.testing.assert_array_equal(block.time, np.repeat(taus, n))
        np.testing.assert_allclose(
            block.G @ u + block.M @ z, model.predict(xi0, u, d)[kept].ravel(), atol=1e-12
        )
        lo, hi = bounds.of(d)
        np.testing.assert_array_equal(block.lower, np.tile(lo, taus.size))
        np.testing.assert_array_equal(block.upper, np.tile(hi, taus.size))
        # Soft exactly beyond the control horizon b_c = 30T.
        np.testing.assert_array_equal(block.soft, np.repeat(taus > 0.030 + 1e-12, n))
    lb, ub = input_box(model, bounds)
    np.testing.assert_array_equal(lb, np.tile(bounds.of(k)[0], grid.n_control))
    np.testing.assert_array_equal(ub, np.tile(bounds.of(k)[1], grid.n_control))


@pytest.mark.parametrize("tail", ["zero", "hold"])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_dropped_instants_are_implied_by_their_neighbours(
    k: int, tail: str, rng: np.random.Generator
) -> None:
    """A dropped row's q^(d)(τ_j) is the linear interpolation of the kept neighbours' values,
    for any state and input: so a bound met at the neighbours is met at τ_j (convexity)."""
    n = 2
    T = 1e-3
    grid = TimeGrid(T, np.array([1, 2, 5, 12, 30]) * T, np.arange(1, 121) * 2.5 * T, tail)
    model = PredictionModel(k, n, grid)
    taus = grid.prediction_times
    dropped_any = False
    for d in range(k):
        implied = implied_instants(model, d)
        kept = np.flatnonzero(~implied)
        for _ in range(3):
            xi0, u = rng.standard_normal(n * k), rng.standard_normal(n * grid.n_control)
            q = model.predict(xi0, u, d)  # (p, n)
            for j in np.flatnonzero(implied):
                dropped_any = True
                a, b = kept[kept < j].max(), kept[kept > j].min()
                w = (taus[b] - taus[j]) / (taus[b] - taus[a])
                np.testing.assert_allclose(q[j], w * q[a] + (1 - w) * q[b], atol=1e-9)
    assert dropped_any


def test_stack_rows_drops_duplicates_for_k1() -> None:
    """k = 1, zero tail: the position is constant after b_c, so the rows after b_c repeat."""
    n = 2
    model = PredictionModel(1, n, TimeGrid.table1())
    rows = stack_rows(state_bound_rows(model, make_bounds(n)), model.n_input, model.n_state + n)
    # 10 distinct instants up to b_c (the later ones equal the one at b_c) per joint.
    assert rows.n_rows == 10 * n
    assert not rows.soft.any()  # the hard copy at b_c is the one kept
