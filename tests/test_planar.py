"""Planar arm kinematics against closed forms and finite differences."""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import planar_fk
from predik import InvalidInputError, PlanarArm


def test_one_link_closed_form(rng: np.random.Generator) -> None:
    arm = PlanarArm([0.7])
    for q in rng.uniform(-np.pi, np.pi, 5):
        np.testing.assert_allclose(
            arm.position(np.array([q])), [0.7 * np.cos(q), 0.7 * np.sin(q)], atol=1e-15
        )
        np.testing.assert_allclose(
            arm.position_jacobian(np.array([q])), [[-0.7 * np.sin(q)], [0.7 * np.cos(q)]]
        )


def test_two_link_closed_form(rng: np.random.Generator) -> None:
    l1, l2 = 1.3, 0.6
    arm = PlanarArm([l1, l2])
    for q1, q2 in rng.uniform(-np.pi, np.pi, (5, 2)):
        x = l1 * np.cos(q1) + l2 * np.cos(q1 + q2)
        y = l1 * np.sin(q1) + l2 * np.sin(q1 + q2)
        np.testing.assert_allclose(arm.position(np.array([q1, q2])), [x, y], atol=1e-14)
        J = [
            [-l1 * np.sin(q1) - l2 * np.sin(q1 + q2), -l2 * np.sin(q1 + q2)],
            [l1 * np.cos(q1) + l2 * np.cos(q1 + q2), l2 * np.cos(q1 + q2)],
        ]
        np.testing.assert_allclose(arm.position_jacobian(np.array([q1, q2])), J, atol=1e-14)


def test_known_configurations() -> None:
    arm = PlanarArm([1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(arm.position(np.zeros(4)), [4.0, 0.0])
    np.testing.assert_allclose(arm.position(np.array([np.pi / 2, 0, 0, 0])), [0, 4.0], atol=1e-15)
    np.testing.assert_allclose(
        arm.position(np.array([0, np.pi / 2, np.pi / 2, np.pi / 2])), [0.0, 0.0], atol=1e-15
    )


def central_difference_jacobian(arm: PlanarArm, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    columns = []
    for i in range(q.size):
        dq = np.zeros(q.size)
        dq[i] = eps
        columns.append(planar_fk(q + dq, arm.link_lengths) - planar_fk(q - dq, arm.link_lengths))
    return np.stack(columns, axis=1) / (2 * eps)


@pytest.mark.parametrize("n", range(2, 9))
def test_position_and_jacobian_vs_finite_differences(n: int, rng: np.random.Generator) -> None:
    lengths = rng.uniform(0.2, 1.5, n)
    arm = PlanarArm(lengths)
    for q in rng.uniform(-np.pi, np.pi, (6, n)):
        np.testing.assert_allclose(arm.position(q), planar_fk(q, lengths), atol=1e-13)
        np.testing.assert_allclose(
            arm.position_jacobian(q), central_difference_jacobian(arm, q), atol=1e-8
        )


@pytest.mark.parametrize("n", [2, 5])
def test_batched_shapes(n: int, rng: np.random.Generator) -> None:
    arm = PlanarArm(rng.uniform(0.5, 1.0, n))
    qs = rng.uniform(-np.pi, np.pi, (7, n))
    qd = rng.standard_normal((7, n))
    P, J, bias = arm.position(qs), arm.position_jacobian(qs), arm.position_bias_acceleration(qs, qd)
    assert P.shape == (7, 2)
    assert J.shape == (7, 2, n)
    assert bias.shape == (7, 2)
    for i in range(7):
        np.testing.assert_allclose(P[i], arm.position(qs[i]), atol=1e-15)
        np.testing.assert_allclose(J[i], arm.position_jacobian(qs[i]), atol=1e-15)
        np.testing.assert_allclose(bias[i], arm.position_bias_acceleration(qs[i], qd[i]))
    grid = rng.uniform(-np.pi, np.pi, (3, 4, n))
    assert arm.position_jacobian(grid).shape == (3, 4, 2, n)
    # The fused pass of the controllers: the same numbers, to the last bit (the CLIK error of a
    # task met exactly must be exactly zero), for every batch shape.
    for batch in (qs[0], qs, grid):
        position, jacobian = arm.position_and_jacobian(batch)
        np.testing.assert_array_equal(position, arm.position(batch))
        np.testing.assert_array_equal(jacobian, arm.position_jacobian(batch))
    position, jacobian = arm.position_and_jacobian(qs)
    np.testing.assert_array_equal(position[3], arm.position(qs[3]))  # batch row = single
    np.testing.assert_allclose(position[3], planar_fk(qs[3], arm.link_lengths), atol=1e-13)
    assert arm.joint_positions(grid).shape == (3, 4, n + 1, 2)
    np.testing.assert_allclose(arm.joint_positions(grid)[..., -1, :], arm.position(grid))


@pytest.mark.parametrize("n", [2, 4, 7])
def test_bias_acceleration_vs_finite_difference(n: int, rng: np.random.Generator) -> None:
    """J̇q̇ = d/dt [J(q + t q̇)] q̇ at t = 0, by central differences along q̇."""
    arm = PlanarArm(rng.uniform(0.3, 1.2, n))
    eps = 1e-6
    for _ in range(5):
        q, qd = rng.uniform(-np.pi, np.pi, n), rng.standard_normal(n)
        dJ = (arm.position_jacobian(q + eps * qd) - arm.position_jacobian(q - eps * qd)) / (2 * eps)
        np.testing.assert_allclose(arm.position_bias_acceleration(q, qd), dJ @ qd, atol=1e-7)
        # Second derivative of f along the straight line q + t q̇ (same quantity).
        f2 = (planar_fk(q + 1e-4 * qd, arm.link_lengths) - 2 * planar_fk(q, arm.link_lengths)
              + planar_fk(q - 1e-4 * qd, arm.link_lengths)) / 1e-8  # fmt: skip
        np.testing.assert_allclose(arm.position_bias_acceleration(q, qd), f2, atol=1e-5)


def test_workspace_contains() -> None:
    arm = PlanarArm([1.0, 1.0, 1.0, 1.0])
    points = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.999], [3.0, 3.0], [0.0, 4.0 + 1e-6]])
    np.testing.assert_array_equal(arm.workspace_contains(points), [True, True, True, False, False])
    # An arm with a long first link cannot reach its base: inner radius 3 - 1.5 = 1.5... here
    # lengths (3, 1, 0.5): inner reach 2*3 - 4.5 = 1.5.
    long_first = PlanarArm([3.0, 1.0, 0.5])
    assert long_first.inner_reach() == pytest.approx(1.5)
    assert long_first.reach() == pytest.approx(4.5)
    np.testing.assert_array_equal(
        long_first.workspace_contains(np.array([[1.0, 0.0], [0.0, 1.6], [4.4, 0.1], [4.6, 0]])),
        [False, True, True, False],
    )
    # Points on the boundaries are reachable: check with an actual configuration.
    assert planar_fk(np.array([0.0, np.pi, 0.0]), long_first.link_lengths)[0] == pytest.approx(1.5)


def test_link_lengths_are_copied_and_read_only() -> None:
    lengths = np.array([1.0, 2.0])
    arm = PlanarArm(lengths)
    lengths[0] = 10.0
    assert arm.link_lengths[0] == 1.0
    assert not arm.link_lengths.flags.writeable


def test_bad_link_lengths() -> None:
    with pytest.raises(
        InvalidInputError,
        match=re.escape("link_lengths must be positive, got link_lengths[1] = -1.0"),
    ):
        PlanarArm([1.0, -1.0])
    with pytest.raises(InvalidInputError, match=re.escape("link_lengths must have at least one")):
        PlanarArm([])


def test_wrong_number_of_joints() -> None:
    arm = PlanarArm([1.0, 1.0, 1.0])
    with pytest.raises(
        InvalidInputError,
        match=re.escape("q must have 3 entries in its last axis, got shape (2, 4)"),
    ):
        arm.position_jacobian(np.zeros((2, 4)))
