"""Timing laws, paths, references and tasks against closed forms and finite differences."""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import trapezoidal_progress
from predik import (
    CartesianReference,
    Circle,
    InvalidInputError,
    Line,
    PlanarArm,
    PositionTask,
    Quintic,
    Trapezoidal,
    Waypoints,
    WorkspaceError,
)
from predik.tasks import check_initial_error

EPS = 1e-6


def central(f, t: np.ndarray, eps: float = EPS) -> np.ndarray:  # type: ignore[no-untyped-def]
    return (f(t + eps) - f(t - eps)) / (2 * eps)


def test_trapezoidal_closed_form() -> None:
    law = Trapezoidal(3.0, 0.5)
    t = np.linspace(-0.5, 3.5, 4001)
    s, sd, sdd = law(t)
    np.testing.assert_allclose(s, trapezoidal_progress(t, 3.0, 0.5), atol=1e-15)
    assert s[0] == 0.0
    assert s[-1] == pytest.approx(1.0, abs=1e-15)
    assert law(np.array(3.0))[0] == pytest.approx(1.0, abs=1e-15)
    # Peak rate 1/(T - ta) = 0.4 /s; on the paper's circle: 2π r · 0.4 = 2.513 m/s.
    assert sd.max() == pytest.approx(1 / 2.5)
    assert 2 * np.pi * 1.0 * sd.max() == pytest.approx(2.5132741228718345)
    assert sdd.max() == pytest.approx(0.4 / 0.5)
    assert sdd.min() == pytest.approx(-0.4 / 0.5)
    # Outside [0, T]: at rest.
    assert (sd[(t < 0) | (t > 3)] == 0).all()
    assert (sdd[(t < 0) | (t > 3)] == 0).all()


@pytest.mark.parametrize("law", [Trapezoidal(3.0, 0.5), Trapezoidal(2.0, 1.0), Quintic(1.7)])
def test_timing_law_derivatives_vs_finite_differences(law) -> None:  # type: ignore[no-untyped-def]
    T = law.duration
    t = np.linspace(0.013, T - 0.013, 300)
    # Skip the instants near the trapezoid's corners, where s̈ jumps.
    if isinstance(law, Trapezoidal):
        ta = law.acceleration_time
        t = t[(np.abs(t - ta) > 1e-3) & (np.abs(t - (T - ta)) > 1e-3)]
    _s, sd, sdd = law(t)
    np.testing.assert_allclose(sd, central(lambda x: law(x)[0], t), atol=1e-8)
    np.testing.assert_allclose(sdd, central(lambda x: law(x)[1], t), atol=1e-6)


def test_quintic_closed_form_peaks() -> None:
    T = 2.0
    law = Quintic(T)
    t = np.linspace(0.0, T, 200001)
    s, sd, sdd = law(t)
    assert s[0] == 0.0
    assert s[-1] == pytest.approx(1.0, abs=1e-15)
    # Peak rate 30/16 / T at σ = 1/2; peak acceleration 10√3/3 / T² at σ = (3 - √3)/6.
    assert sd.max() == pytest.approx(1.875 / T, rel=1e-9)
    assert law(np.array(T / 2))[1] == pytest.approx(1.875 / T, rel=1e-14)
    assert sdd.max() == pytest.approx(10 * np.sqrt(3) / 3 / T**2, rel=1e-8)
    sigma = (3 - np.sqrt(3)) / 6
    assert law(np.array(sigma * T))[2] == pytest.approx(10 * np.sqrt(3) / 3 / T**2, rel=1e-12)
    assert sd[0] == sd[-1] == 0.0


@pytest.mark.parametrize(
    "path",
    [
        Circle([0.0, 2.0], 1.0),
        Circle([0.5, -0.2], 0.3, start_angle=1.1, turns=-2.0),
        Circle([0.0, 0.0, 1.0], 0.4, basis=[[1.0, 0.0, 0.0], [0.3, 1.0, 1.0]]),
        Line([0.0, 1.0], [2.0, -1.0]),
        Line([0.0, 1.0, 2.0], [1.0, 1.0, 1.0]),
        Waypoints([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [3.0, 3.0]]),
    ],
)
def test_path_derivatives_vs_finite_differences(path) -> None:  # type: ignore[no-untyped-def]
    s = np.linspace(0.01, 0.99, 97)
    if isinstance(path, Waypoints):
        breaks = path._breaks
        s = s[np.min(np.abs(s[:, None] - breaks[None, :]), axis=1) > 1e-3]
    p, dp, ddp = path.evaluate(s)
    assert p.shape == dp.shape == ddp.shape == (s.size, path.dim)
    np.testing.assert_allclose(dp, central(lambda x: path.evaluate(x)[0], s), atol=1e-7)
    np.testing.assert_allclose(ddp, central(lambda x: path.evaluate(x)[1], s), atol=1e-6)
    if not isinstance(path, Waypoints):
        # Arc length by summing chords (smooth paths only: chords cut a polyline's corners).
        fine = path.evaluate(np.linspace(0.0, 1.0, 200001))[0]
        chords = np.linalg.norm(np.diff(fine, axis=0), axis=1).sum()
        assert path.length == pytest.approx(chords, rel=1e-8)
    else:
        assert path.length == pytest.approx(1.0 + 2.0 + np.sqrt(5.0), rel=1e-15)


def test_circle_closed_form() -> None:
    circle = Circle([0.0, 2.0], 1.0)
    s = np.linspace(0.0, 1.0, 11)
    p = circle.evaluate(s)[0]
    np.testing.assert_allclose(
        p, np.stack((np.cos(2 * np.pi * s), 2 + np.sin(2 * np.pi * s)), axis=1), atol=1e-15
    )
    np.testing.assert_allclose(p[0], [1.0, 2.0])
    np.testing.assert_allclose(p[-1], [1.0, 2.0], atol=1e-15)
    # 3-D circle: points at distance r from the centre, in the plane of the basis.
    c3 = Circle([0.0, 0.0, 1.0], 0.4, basis=[[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]])
    p3 = c3.evaluate(np.linspace(0, 1, 50))[0]
    np.testing.assert_allclose(np.linalg.norm(p3 - [0, 0, 1], axis=1), 0.4)
    np.testing.assert_allclose((p3 - [0, 0, 1]) @ np.array([0.0, 1.0, -1.0]), 0.0, atol=1e-15)


def test_waypoints_pass_through_points() -> None:
    points = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])
    path = Waypoints(points)
    assert path.length == pytest.approx(7.0)
    np.testing.assert_allclose(path.evaluate(np.array([0.0, 3 / 7, 1.0]))[0], points, atol=1e-15)


@pytest.mark.parametrize(
    "reference",
    [
        CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5)),
        CartesianReference(Circle([0.2, 0.1, 0.5], 0.3, basis=np.eye(3)[:2]), Quintic(2.0)),
        CartesianReference(Line([0.0, 1.0], [1.0, 3.0]), Quintic(1.5)),
    ],
)
def test_reference_derivatives_vs_finite_differences(reference) -> None:  # type: ignore[no-untyped-def]
    T = reference.duration
    t = np.linspace(0.01, T - 0.01, 211)
    t = t[(np.abs(t - 0.5) > 1e-3) & (np.abs(t - (T - 0.5)) > 1e-3)]
    _x, xd, xdd = reference.evaluate(t)
    np.testing.assert_allclose(xd, central(lambda s: reference.evaluate(s)[0], t), atol=1e-7)
    np.testing.assert_allclose(xdd, central(lambda s: reference.evaluate(s)[1], t), atol=1e-5)


def test_paper_reference_closed_form_and_peak_speed() -> None:
    reference = CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5))
    t = np.linspace(0.0, 3.0, 30001)
    x, xd, _ = reference.evaluate(t)
    theta = 2 * np.pi * trapezoidal_progress(t, 3.0, 0.5)
    np.testing.assert_allclose(x, np.stack((np.cos(theta), 2 + np.sin(theta)), 1), atol=1e-14)
    assert np.linalg.norm(xd, axis=1).max() == pytest.approx(2 * np.pi / 2.5)
    assert np.linalg.norm(xd, axis=1).max() == pytest.approx(2.513, abs=5e-4)
    np.testing.assert_allclose(x[-1], [1.0, 2.0], atol=1e-14)
    np.testing.assert_allclose(xd[[0, -1]], 0.0)


def test_position_task_rows(rng: np.random.Generator) -> None:
    arm = PlanarArm([1.0, 1.0, 1.0, 1.0])
    reference = CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5))
    task = PositionTask(arm, reference)
    q = rng.uniform(-1, 1, (5, 4))
    t = np.linspace(0.1, 2.9, 5)
    np.testing.assert_allclose(task.error(q, t), reference.evaluate(t)[0] - arm.position(q))
    np.testing.assert_allclose(task.jacobian(q), arm.position_jacobian(q))
    np.testing.assert_allclose(task.desired_velocity(t), reference.evaluate(t)[1])
    np.testing.assert_allclose(task.desired_acceleration(t), reference.evaluate(t)[2])
    only_y = PositionTask(arm, reference, axes="y")
    assert only_y.dim == 1
    np.testing.assert_allclose(only_y.jacobian(q), arm.position_jacobian(q)[:, 1:, :])


def test_check_workspace_raises_for_circle_out_of_reach() -> None:
    arm = PlanarArm([1.0, 1.0, 1.0, 1.0])
    far = PositionTask(arm, CartesianReference(Circle([0.0, 3.5], 1.0), Trapezoidal(3.0, 0.5)))
    with pytest.raises(WorkspaceError, match=re.escape("the reference leaves the workspace of")):
        far.check_workspace()
    # The paper's circle is inside: no error.
    near = PositionTask(arm, CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5)))
    near.check_workspace()
    # The first sampled point beyond the reach 4 m is reported: |p(θ)|² = 1 + 3.5² + 7 sin θ
    # = 16 at sin θ = 2.75/7; s = θ/2π = 0.4 t² on the trapezoid's acceleration phase.
    theta = np.arcsin(2.75 / 7.0)
    t_exit = np.sqrt(theta / (2 * np.pi) / 0.4)
    samples = np.linspace(0.0, 3.0, 2001)
    first = samples[np.argmax(samples > t_exit)]
    with pytest.raises(WorkspaceError, match=re.escape(f"at t = {first:.4g} s")):
        far.check_workspace()


def test_check_initial_error() -> None:
    arm = PlanarArm([1.0, 1.0])
    task = PositionTask(arm, CartesianReference(Line([2.0, 0.0], [1.0, 1.0]), Quintic(1.0)))
    check_initial_error(task, np.zeros(2))
    with pytest.raises(WorkspaceError, match=re.escape("misses the task's start by")):
        check_initial_error(task, np.array([0.1, 0.0]))


def test_bad_task_inputs() -> None:
    with pytest.raises(
        InvalidInputError, match=re.escape("acceleration_time must be at most duration / 2")
    ):
        Trapezoidal(3.0, 2.0)
    with pytest.raises(InvalidInputError, match=re.escape("radius must be a finite positive")):
        Circle([0.0, 0.0], -1.0)
    with pytest.raises(InvalidInputError, match=re.escape("end must have shape (2,), got (3,)")):
        Line([0.0, 0.0], [1.0, 1.0, 1.0])
    with pytest.raises(InvalidInputError, match=re.escape("points[1] and points[2] coincide")):
        Waypoints([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    with pytest.raises(InvalidInputError, match=re.escape("t contains NaN at index (1,)")):
        Quintic(1.0)(np.array([0.0, np.nan]))
    arm = PlanarArm([1.0, 1.0])
    reference3d = CartesianReference(Line([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]), Quintic(1.0))
    with pytest.raises(InvalidInputError, match=re.escape("reference has dimension 3 but")):
        PositionTask(arm, reference3d)
