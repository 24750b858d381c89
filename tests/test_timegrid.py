"""TimeGrid: Table 1 preset, weights of (38), validation."""

from __future__ import annotations

import re

import numpy as np
import pytest

from predik import InvalidInputError, PredictionModel, TimeGrid

T = 1e-3


def test_table1_instants_are_the_papers() -> None:
    grid = TimeGrid.table1(T)
    # Table 1: τ = T, …, 5T, 10T, …, 30T, 40T, …, 80T, 105T, …, 705T (spelled out).
    taus = (
        [1, 2, 3, 4, 5]
        + [10, 15, 20, 25, 30]
        + [40, 50, 60, 70, 80]
        + [105 + 25 * i for i in range(25)]
    )
    assert grid.n_prediction == 40
    assert grid.n_control == 10
    assert taus[-1] == 705
    np.testing.assert_allclose(grid.prediction_times, np.array(taus) * T, rtol=1e-15)
    # t̄ = 0, T, …, 5T, 10T, …, 25T are step starts; the ends are the first 10 τ.
    starts = np.array([0, 1, 2, 3, 4, 5, 10, 15, 20, 25]) * T
    ends = np.array([1, 2, 3, 4, 5, 10, 15, 20, 25, 30]) * T
    np.testing.assert_allclose(grid.control_ends, ends, rtol=1e-15)
    np.testing.assert_allclose(grid.control_ends[:-1], starts[1:], rtol=1e-15)
    np.testing.assert_array_equal(grid.control_ends, grid.prediction_times[:10])
    assert grid.sample_time == T
    assert grid.tail == "zero"
    assert grid.control_horizon == pytest.approx(30 * T)
    assert grid.prediction_horizon == pytest.approx(705 * T)


def test_table1_weights() -> None:
    grid = TimeGrid.table1(T)
    # Δτ̄ = diag(τ_1, τ_2 - τ_1, …) of (38)
    expected_dtau = np.array([1] * 5 + [5] * 5 + [10] * 5 + [25] * 25) * T
    expected_dtau[5] = 5 * T  # 10T - 5T
    expected_dtau[10] = 10 * T  # 40T - 30T
    expected_dtau[15] = 25 * T  # 105T - 80T
    np.testing.assert_allclose(grid.prediction_weights, expected_dtau, rtol=1e-12)
    assert grid.prediction_weights.sum() == pytest.approx(705 * T)
    # Δt̄ = durations of the steps
    np.testing.assert_allclose(
        grid.control_durations, np.array([1, 1, 1, 1, 1, 5, 5, 5, 5, 5]) * T, rtol=1e-12
    )


def test_table1_hold_tail_and_other_sample_time() -> None:
    grid = TimeGrid.table1(2e-3, tail="hold")
    assert grid.tail == "hold"
    np.testing.assert_allclose(grid.prediction_times[-1], 705 * 2e-3)


def test_from_step_starts_repeats_last_spacing() -> None:
    grid = TimeGrid.from_step_starts([0.0, 0.1, 0.3], [0.1, 0.3, 0.5, 1.0], 0.1)
    np.testing.assert_allclose(grid.control_ends, [0.1, 0.3, 0.5])


def test_uniform_grid() -> None:
    grid = TimeGrid.uniform(0.01, 3, 5)
    np.testing.assert_allclose(grid.control_ends, [0.01, 0.02, 0.03])
    np.testing.assert_allclose(grid.prediction_times, 0.01 * np.arange(1, 6))


def test_geometric_grid_spans_horizon() -> None:
    grid = TimeGrid.geometric(1e-3, 6, 30, 0.7)
    assert grid.prediction_times[0] == pytest.approx(1e-3)
    assert grid.prediction_times[-1] == pytest.approx(0.7)
    assert (np.diff(grid.prediction_times) > 0).all()
    assert (np.diff(grid.prediction_times, 2) > -1e-15).all()  # spacing grows


def test_grid_arrays_are_copies() -> None:
    ends = np.array([1e-3, 2e-3])
    grid = TimeGrid(1e-3, ends, [1e-3, 5e-3])
    ends[0] = 5.0
    assert grid.control_ends[0] == 1e-3


def test_non_increasing_prediction_times() -> None:
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            "prediction_times must be strictly increasing, got prediction_times[1] = 0.003 "
            ">= prediction_times[2] = 0.003"
        ),
    ):
        TimeGrid(1e-3, [1e-3, 2e-3], [1e-3, 3e-3, 3e-3, 4e-3])


def test_non_increasing_control_ends() -> None:
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            "control_ends must be strictly increasing, got control_ends[0] = 0.002 "
            ">= control_ends[1] = 0.001"
        ),
    ):
        TimeGrid(1e-3, [2e-3, 1e-3], [1e-3, 3e-3])


def test_non_positive_prediction_time() -> None:
    with pytest.raises(
        InvalidInputError,
        match=re.escape("prediction_times must be positive, got prediction_times[0] = 0.0"),
    ):
        TimeGrid(1e-3, [1e-3], [0.0, 1e-3])


def test_first_step_shorter_than_sample_time() -> None:
    with pytest.raises(
        InvalidInputError,
        match=re.escape("control_ends[0] = 0.0005 s is shorter than sample_time = 0.001 s"),
    ):
        TimeGrid(1e-3, [5e-4, 2e-3], [1e-3, 2e-3])


def test_bad_tail() -> None:
    with pytest.raises(
        InvalidInputError,
        match=re.escape("tail must be one of ('zero', 'hold', 'viable'), got 'last'"),
    ):
        TimeGrid(1e-3, [1e-3], [1e-3], "last")  # type: ignore[arg-type]


def test_bad_sample_time() -> None:
    with pytest.raises(
        InvalidInputError, match=re.escape("sample_time must be a finite positive number, got -1")
    ):
        TimeGrid.table1(-1)


def test_step_starts_must_begin_at_zero() -> None:
    with pytest.raises(InvalidInputError, match=re.escape("step_starts[0] must be 0, got 0.001")):
        TimeGrid.from_step_starts([1e-3, 2e-3], [1e-3], 1e-3)


def test_empty_and_nan_instants() -> None:
    with pytest.raises(InvalidInputError, match=re.escape("control_ends must not be empty")):
        TimeGrid(1e-3, [], [1e-3])
    with pytest.raises(
        InvalidInputError, match=re.escape("prediction_times contains NaN at index (1,)")
    ):
        TimeGrid(1e-3, [1e-3], [1e-3, np.nan])


@pytest.mark.parametrize("T", [1e-3, 7e-4, 2e-3, 5e-4, 1.3e-3])
def test_table1_step_ends_are_bitwise_prediction_instants(T: float) -> None:
    """b_i == τ_i exactly, so the left limit at τ_10 = b_10 reads u_10 for any T."""
    grid = TimeGrid.table1(T)
    np.testing.assert_array_equal(grid.control_ends, grid.prediction_times[:10])
    model = PredictionModel(1, 1, grid)
    # k = 1, d = k: q̇(τ_10) is u_10 (left limit), not the zero tail.
    np.testing.assert_array_equal(model.F(1)[9], np.eye(10)[9])
