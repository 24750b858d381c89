"""The compiled kernels (:mod:`predik.compiled`, numba) against the NumPy code they replace.

The pair distances and the chain's frames are also checked against coal and Pinocchio with
both paths (tests/test_collision_fast.py, tests/test_chain.py); here: the bodies' capsule
axes and joint motions, the distance rows of whole closed-loop runs, and the fallback without
numba.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from predik import PlanarArm, compiled, simulate
from predik.collision import CollisionScene, PlanarLinks, Sphere
from predik.cycle.distance import DistanceRows
from predik.exceptions import InvalidInputError
from predik.scenarios import get_builtin

pytest.importorskip("coal")
pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="needs numba (the [fast] extra)")


def test_planar_capsule_motions_equal_the_closed_form() -> None:
    """Link l from joint l to l + 1, every joint about z at its own origin."""
    arm = PlanarArm([1.0, 0.7, 0.5, 0.3])
    bodies = PlanarLinks(arm, 0.05)
    q = np.random.default_rng(30).uniform(-3.0, 3.0, size=(7, 4))
    for kernel in (True, False):
        start, end, axes, origins = bodies.capsule_motions(q, compiled=kernel)
        joints = np.zeros((7, 5, 3))  # the arm's joint positions, then its end
        angles = np.cumsum(q, axis=1)
        steps = np.array(arm.link_lengths)[:, None] * np.stack(
            (np.cos(angles), np.sin(angles)), axis=-1
        )
        joints[:, 1:, :2] = np.cumsum(steps, axis=1)
        np.testing.assert_allclose(start, joints[:, :4], atol=1e-14)
        np.testing.assert_allclose(end, joints[:, 1:], atol=1e-14)
        np.testing.assert_allclose(origins, joints[:, :4], atol=1e-14)
        np.testing.assert_array_equal(axes, np.broadcast_to([0.0, 0.0, 1.0], (7, 4, 3)))
        for array in (start, end, axes, origins):
            assert array.flags.c_contiguous


def test_urdf_capsule_motions_equal_the_numpy_path_and_pinocchio() -> None:
    """The Panda's capsules: the kernel's axes equal the NumPy path's; its joints' world axes
    and origins equal Pinocchio's placements."""
    pin = pytest.importorskip("pinocchio")
    from predik.collision.urdf import UrdfBodies
    from predik.robots.pinocchio import PinocchioRobot

    robot = PinocchioRobot.from_model("panda")
    bodies = UrdfBodies(robot, shapes="capsules")
    q = np.random.default_rng(31).uniform(-2.0, 2.0, size=(6, robot.n_joints))
    found = bodies.capsule_motions(q)
    expected = bodies.capsule_motions(q, compiled=False)
    for a, b in zip(found, expected, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-13)
    np.testing.assert_allclose(found[0], bodies.axes(q)[0], atol=1e-13)
    model, data = robot.model, robot.model.createData()
    for i, configuration in enumerate(q):
        pin.forwardKinematics(model, data, configuration)
        for j in range(1, model.njoints):
            column = model.joints[j].idx_v
            rotation = data.oMi[j].rotation
            np.testing.assert_allclose(found[3][i, column], data.oMi[j].translation, atol=1e-13)
            np.testing.assert_allclose(found[2][i, column], rotation[:, 2], atol=1e-13)  # RZ


def test_mesh_bodies_have_no_capsule_motions() -> None:
    pytest.importorskip("pinocchio")
    from predik.collision.urdf import UrdfBodies
    from predik.robots.pinocchio import PinocchioRobot

    bodies = UrdfBodies(PinocchioRobot.from_model("panda"))
    with pytest.raises(InvalidInputError, match="shapes='capsules'"):
        bodies.capsule_motions(np.zeros((1, 7)))


def _numpy_scenario(name: str):
    """The built-in scenario with its scene on the NumPy path."""
    scenario = get_builtin(name)
    assert scenario.collision is not None
    scene = replace(scenario.collision.scene, compiled=False)
    return scenario, replace(scenario, collision=replace(scenario.collision, scene=scene))


def _distance_rows(controller) -> DistanceRows:
    (rows,) = [term for term in controller.builder.cycle_rows if isinstance(term, DistanceRows)]
    return rows


def _assert_same_runs(name: str, order: int, duration: float | None) -> None:
    """The closed loop with compiled rows equals the NumPy one, command for command, and the
    rows were written (the arm came within reach) in the run."""
    runs, written = [], []
    for scenario in _numpy_scenario(name):
        controller = scenario.make_controller("predictive", order)
        rows = _distance_rows(controller)
        assert rows.compiled == scenario.collision.scene.compiled
        assert scenario.collision.scene.compiled_path == scenario.collision.scene.compiled
        original = rows.write
        count = [0]

        def counting(cycle, model, out, original=original, count=count) -> None:
            original(cycle, model, out)
            count[0] += bool(np.isfinite(out.lower).any())

        rows.write = counting  # type: ignore[method-assign]
        runs.append(simulate(controller, scenario.initial_state(order), duration))
        written.append(count[0])
    assert written[0] == written[1] > 0
    np.testing.assert_array_equal(runs[0].log.level, runs[1].log.level)
    # The kernels sum in another order than NumPy: rounding, which the QPs carry on
    # (measured: states apart by at most 1.7e-9 rad, at k = 3; commands by 5e-10 of their
    # largest).
    np.testing.assert_allclose(runs[0].log.state, runs[1].log.state, rtol=0, atol=1e-8)
    scale = np.abs(runs[1].log.command).max()
    np.testing.assert_allclose(runs[0].log.command, runs[1].log.command, rtol=0, atol=1e-8 * scale)


@pytest.mark.parametrize("order", [1, 2, 3])
def test_compiled_rows_give_the_numpy_run_near_a_disc(order: int) -> None:
    """planar4-obstacle past the disc (its near stretch is 1.5–2.0 s)."""
    _assert_same_runs("planar4-obstacle", order, 2.2)


def test_compiled_rows_give_the_numpy_run_with_a_moving_disc() -> None:
    """planar4-crossing: the disc on the path, then leaving (the rows read it moving)."""
    _assert_same_runs("planar4-crossing", 2, None)


@pytest.mark.slow
@pytest.mark.robots
def test_compiled_rows_give_the_numpy_run_on_the_panda() -> None:
    pytest.importorskip("pinocchio")
    _assert_same_runs("panda-obstacle", 2, None)


def test_without_numba_every_path_is_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """compiled.AVAILABLE False (numba not installed): the scene, the rows and the chain keep
    their NumPy code, and the numbers are those of the compiled path."""
    arm = PlanarArm([1.0, 1.0, 1.0])
    q = np.random.default_rng(32).uniform(-2.0, 2.0, size=(5, 3))
    with_numba = CollisionScene(PlanarLinks(arm, 0.05), [Sphere([0.5, 1.5], 0.2)], reach=1.0)
    monkeypatch.setattr(compiled, "AVAILABLE", False)
    without = CollisionScene(PlanarLinks(arm, 0.05), [Sphere([0.5, 1.5], 0.2)], reach=1.0)
    assert with_numba.compiled_path
    assert without.fast_path
    assert not without.compiled_path
    a, b = with_numba.distances(q), without.distances(q)
    np.testing.assert_allclose(a.distance, b.distance, atol=1e-14)
    np.testing.assert_allclose(a.gradient, b.gradient, atol=1e-14)
    scenario = get_builtin("planar4-obstacle")
    assert not _distance_rows(scenario.make_controller("predictive", 2)).compiled
    pytest.importorskip("pinocchio")
    from predik.robots.chain import JointChain
    from predik.robots.pinocchio import PinocchioRobot

    assert not JointChain(PinocchioRobot.from_model("panda").model).compiled


def test_the_rows_take_the_nearest_pairs_in_argsort_s_order() -> None:
    """Ties keep the scene's order, inf and NaN come last (as the NumPy rows' stable
    ``np.argsort``): pair p's gradient is p + 1 in every column, so A names the pair."""
    rng = np.random.default_rng(33)
    count, per = 7, 4
    for _ in range(200):
        distance = rng.choice([0.1, 0.2, 0.3, np.inf, np.nan], size=(1, count))
        if not np.isfinite(distance).any():
            continue
        gradient = np.broadcast_to(np.arange(1.0, count + 1)[None, :, None], (1, count, 2))
        A, lower = np.empty((1, per, 1, 2)), np.empty((1, per))
        written = compiled.distance_rows(
            distance,
            np.ascontiguousarray(gradient),
            np.zeros((1, count)),
            0.5,
            np.zeros((1, 3)),
            np.zeros((1, 3)),
            np.zeros((1, count)),
            np.ones((1, 1)),
            np.zeros((1, 1)),
            np.zeros((2, 1)),
            0.0,
            A,
            lower,
        )
        assert written
        expected = np.argsort(distance[0], kind="stable")[:per]
        np.testing.assert_array_equal(A[0, :, 0, 0] - 1, expected)
        np.testing.assert_array_equal(lower[0], -distance[0, expected])


def test_the_compiled_pairs_refuse_shapes_they_cannot_read() -> None:
    """The kernel does not check its indices: the wrong width of q, or times that are not
    one per configuration, are refused before it runs."""
    from predik.collision import Waypoints

    arm = PlanarArm([1.0, 1.0, 1.0])
    moving = Sphere([0.0, 1.0], 0.1, motion=Waypoints([0.0, 1.0], [[0.0, 1.0], [1.0, 1.0]]))
    scene = CollisionScene(PlanarLinks(arm, 0.05), [moving], reach=1.0)
    assert scene.compiled_path
    with pytest.raises(InvalidInputError, match="q must be"):
        scene.distances(np.zeros((2, 4)))
    with pytest.raises(InvalidInputError, match="one time per configuration"):
        scene._fast_pairs.distances(np.zeros((3, 3)), np.zeros(2), True, 1.0)


def test_a_half_space_at_a_nan_configuration_has_no_separation() -> None:
    """NaN, on both paths (a minimum of a NaN and a number is NaN, not the number)."""
    from predik.collision import HalfSpace

    arm = PlanarArm([1.0, 1.0, 1.0])
    q = np.array([[0.0, 0.0, np.nan], [0.1, 0.2, 0.3]])
    found = [
        CollisionScene(
            PlanarLinks(arm, 0.05), [HalfSpace([0.0, 1.0, 0.0], [0.0, -0.5, 0.0])], compiled=c
        ).separations(q, 0.0)
        for c in (True, False)
    ]
    assert np.isnan(found[0][0])
    np.testing.assert_array_equal(found[0], found[1])


def test_read_only_inputs_compile_nothing_new() -> None:
    """A read-only configuration (a broadcast, a buffer) is copied for the kernels: numba
    would otherwise compile another machine code for it in the middle of a cycle."""
    arm = PlanarArm([1.0, 1.0, 1.0])
    scene = CollisionScene(PlanarLinks(arm, 0.05), [Sphere([0.5, 1.5], 0.2)], reach=1.0)
    q = np.broadcast_to(np.array([0.1, 0.2, 0.3]), (4, 3))
    assert not q.flags.writeable
    kernels = (compiled.planar_motions, compiled.pair_distances)
    before = [len(kernel.signatures) for kernel in kernels]
    found = scene.distances(q)
    assert [len(kernel.signatures) for kernel in kernels] == before
    np.testing.assert_array_equal(found.distance, scene.distances(np.array(q)).distance)
    assert compiled.as_argument(np.zeros(3)).flags.writeable
    ints = np.arange(3)
    assert compiled.as_argument(ints).dtype == np.float64


def test_an_int_time_or_coal_s_distances_compile_nothing_in_a_cycle() -> None:
    """The rows' kernels get a float time and C-ordered distances whatever the caller and
    the scene's path (coal's come in another layout)."""
    scenario = get_builtin("planar4-obstacle")
    assert scenario.collision is not None
    coal_scene = replace(scenario.collision.scene, fast=False)
    on_coal = replace(scenario, collision=replace(scenario.collision, scene=coal_scene))
    controller = on_coal.make_controller("predictive", 2)
    rows = _distance_rows(controller)
    assert rows.compiled
    assert not coal_scene.fast_path
    kernels = (compiled.certify, compiled.distance_rows)
    before = [len(kernel.signatures) for kernel in kernels]
    controller.reset(on_coal.initial_state(2))
    controller.step(on_coal.initial_state(2), 0)  # an int time
    asked: list[bool] = []
    simulate(
        controller,
        on_coal.initial_state(2),
        1.6,
        progress=lambda done, total: asked.append(rows.asked),
        progress_every=1,
    )
    assert sum(asked) > 5  # coal's distances reached the rows
    assert [len(kernel.signatures) for kernel in kernels] == before
