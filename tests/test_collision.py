"""Obstacles, distances and the distance rows: against closed forms, finite differences and
in closed loop (the paper's arm with a disc in the way of its elbow)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from predik import PlanarArm, get_builtin, simulate
from predik.collision import (
    Box,
    Capsule,
    CollisionScene,
    HalfSpace,
    PlanarLinks,
    Sphere,
    Waypoints,
)
from predik.controllers.base import Level
from predik.cycle import Cycle
from predik.cycle.distance import DistanceRows
from predik.exceptions import InvalidInputError
from predik.model import PredictionModel
from predik.timegrid import TimeGrid

pytest.importorskip("coal")

ARM = PlanarArm([1.0, 1.0, 1.0, 1.0])
LINK_RADIUS = 0.05


def segment_distance(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from a point to the segment ab (closed form)."""
    s = np.clip((point - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(point - (a + s * (b - a))))


def random_configurations(count: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.5, 1.5, size=(count, 4))


def test_link_to_disc_distances_are_the_segment_distance_minus_the_radii() -> None:
    """coal's signed distance of each link capsule to a disc equals the closed form, inside
    (negative) and outside."""
    centre, radius = np.array([0.4, 1.1]), 0.3
    scene = CollisionScene(PlanarLinks(ARM, LINK_RADIUS), [Sphere(centre, radius)], reach=np.inf)
    for q in random_configurations(50):
        joints = ARM.joint_positions(q)
        expected = [
            segment_distance(centre, joints[i], joints[i + 1]) - LINK_RADIUS - radius
            for i in range(4)
        ]
        np.testing.assert_allclose(scene.distances(q).distance, expected, atol=1e-9)


def test_half_space_and_capsule_obstacles_match_closed_forms() -> None:
    """A floor at y = −0.2 (normal +y): a link's distance is its lowest end's height above the
    floor minus its radius. A capsule obstacle: the segment-to-segment distance minus radii,
    checked where the nearest points are an endpoint and an interior point."""
    floor = HalfSpace([0.0, 1.0, 0.0], [0.0, -0.2, 0.0])
    scene = CollisionScene(PlanarLinks(ARM, LINK_RADIUS), [floor], reach=np.inf)
    for q in random_configurations(30, seed=1):
        joints = ARM.joint_positions(q)
        expected = [min(joints[i, 1], joints[i + 1, 1]) + 0.2 - LINK_RADIUS for i in range(4)]
        np.testing.assert_allclose(scene.distances(q).distance, expected, atol=1e-9)
    # A vertical capsule at x = 3.5 from y = −1 to 1, radius 0.1; the arm stretched along x:
    # link 4 ends at x = 4 > 3.5, so it crosses the obstacle's axis: overlap of 0.15 m.
    pole = Capsule([3.5, -1.0, 0.0], [3.5, 1.0, 0.0], 0.1)
    scene = CollisionScene(PlanarLinks(ARM, LINK_RADIUS), [pole], reach=np.inf)
    d = scene.distances(np.zeros(4)).distance
    np.testing.assert_allclose(d, [2.35, 1.35, 0.35, -0.15], atol=1e-9)


def test_a_box_obstacle_is_its_faces_distance() -> None:
    """A box centred at (0, 2.5) of sides 0.4 × 0.4 × 0.4, the arm straight up (along y): link 3
    (y from 2 to 3) passes through its middle, 0.25 m deep (half the side plus the link's
    radius, to leave sideways); links 1 and 2 end 1.3 m and 0.3 m below its lower face, link 4
    starts 0.3 m above its upper one."""
    box = Box([0.0, 2.5, 0.0], [0.4, 0.4, 0.4])
    scene = CollisionScene(PlanarLinks(ARM, LINK_RADIUS), [box], reach=np.inf)
    d = scene.distances(np.array([np.pi / 2, 0.0, 0.0, 0.0])).distance
    np.testing.assert_allclose(d, np.array([1.3, 0.3, -0.2, 0.3]) - LINK_RADIUS, atol=1e-9)


def test_gradients_are_the_finite_differences_of_the_distances() -> None:
    """∇d = −J_pᵀ n against obstacles and (J_p₂ − J_p₁)ᵀ n between links, against central
    differences of coal's distances."""
    bodies = PlanarLinks(ARM, LINK_RADIUS, self_collision=True)
    scene = CollisionScene(bodies, [Sphere([0.4, 1.1], 0.3), HalfSpace([0, 1, 0], [0, -3, 0])])
    scene.reach = np.inf
    h = 1e-6
    for q in random_configurations(20, seed=2):
        found = scene.distances(q)
        numeric = np.empty_like(found.gradient)
        for j in range(4):
            step = np.zeros(4)
            step[j] = h
            numeric[:, j] = (
                scene.distances(q + step, gradients=False).distance
                - scene.distances(q - step, gradients=False).distance
            ) / (2 * h)
        np.testing.assert_allclose(found.gradient, numeric, atol=1e-5)
    assert any(pair.other is not None for pair in scene.pairs)  # self pairs were checked


def test_the_broad_phase_skips_only_pairs_beyond_reach() -> None:
    """With a reach of 0.3 m the pairs it computes equal the all-pairs distances and the
    skipped ones are really farther than 0.3 m."""
    obstacles = [Sphere([0.4, 1.1], 0.3), Sphere([-2.0, -2.0], 0.2), Sphere([1.0, 3.0], 0.1)]
    near = CollisionScene(PlanarLinks(ARM, LINK_RADIUS), obstacles, reach=0.3)
    every = CollisionScene(PlanarLinks(ARM, LINK_RADIUS), obstacles, reach=np.inf)
    skipped = 0
    for q in random_configurations(40, seed=3):
        a, b = near.distances(q).distance, every.distances(q).distance
        computed = np.isfinite(a)
        np.testing.assert_allclose(a[computed], b[computed])
        assert (b[~computed] > 0.3).all()
        skipped += int((~computed).sum())
    assert skipped > 0


def test_a_moving_obstacle_follows_its_waypoints() -> None:
    """Linear between waypoints, held outside them."""
    path = Waypoints([1.0, 2.0, 4.0], [[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    ball = Sphere([0.0, 0.0], 0.1, motion=path)
    for t, expected in ((0.0, [0, 0, 0]), (1.5, [0.5, 0, 0]), (3.0, [1, 1, 0]), (9.0, [1, 2, 0])):
        np.testing.assert_allclose(ball.placement(t)[1], expected)
    scene = CollisionScene(PlanarLinks(ARM, LINK_RADIUS), [ball], reach=np.inf)
    q = np.zeros(4)  # the arm along x, link 1 from 0 to 1: the ball on it at t ≤ 2
    assert scene.distances(q, 1.5).distance[0] < 0.0
    np.testing.assert_allclose(scene.distances(q, 4.0).distance[0], 2.0 - 0.15, atol=1e-9)


def test_bad_obstacles_and_rows_are_refused() -> None:
    with pytest.raises(InvalidInputError, match="radius must be a positive number"):
        Sphere([0.0, 0.0], -0.1)
    with pytest.raises(InvalidInputError, match="center must be 2 or 3 finite numbers"):
        Sphere([0.0, np.nan], 0.1)
    with pytest.raises(InvalidInputError, match="size must be 3 positive side lengths"):
        Box([0, 0, 0], [1, 0, 1])
    with pytest.raises(InvalidInputError, match="trajectory times must increase"):
        Waypoints([0.0, 0.0], [[0, 0], [1, 1]])
    with pytest.raises(InvalidInputError, match="normal must not be zero"):
        HalfSpace([0, 0, 0], [0, 0, 0])
    scene = CollisionScene(PlanarLinks(ARM), [Sphere([1.0, 1.0], 0.1)])
    with pytest.raises(InvalidInputError, match="margin must be a non-negative distance"):
        DistanceRows(scene, -0.01)
    with pytest.raises(InvalidInputError, match="pairs_per_instant must be a positive integer"):
        DistanceRows(scene, 0.02, 0)


def test_rows_are_the_distances_linearised_at_the_predicted_configurations() -> None:
    """For any input u, row i's slack A u − lower + margin equals
    d(q̂_i) + ∇d(q̂_i)ᵀ (q(b_i) − q̂_i), with q(b_i) predicted by the model (k = 2)."""
    grid = TimeGrid.table1(1e-3)
    model = PredictionModel(2, 4, grid)
    scene = CollisionScene(PlanarLinks(ARM, LINK_RADIUS), [Sphere([0.4, 1.1], 0.3)], reach=np.inf)
    term = DistanceRows(scene, 0.02, pairs_per_instant=2)
    rng = np.random.default_rng(4)
    q_hat = rng.uniform(-1.0, 1.0, size=(grid.n_control, 4))
    state = np.column_stack((rng.uniform(-1, 1, 4), rng.uniform(-0.5, 0.5, 4)))
    cycle = Cycle(state, np.zeros(4), q_hat, 0.0)
    block = term.rows(cycle, model)
    assert block.A.shape == (term.count(model), model.n_input)
    u = rng.normal(size=model.n_input)
    q_at = (model.at(grid.control_ends, 0)[0] @ state.T) + model.at(grid.control_ends, 0)[1] @ (
        u.reshape(grid.n_control, 4)
    )  # (c, n): q(b_i)
    for i in range(grid.n_control):
        found = scene.distances(q_hat[i])
        nearest = np.argsort(found.distance)[:2]
        for r, pair in enumerate(nearest):
            row = i * 2 + r
            linear = found.distance[pair] + found.gradient[pair] @ (q_at[i] - q_hat[i])
            np.testing.assert_allclose(block.A[row] @ u - block.lower[row] + 0.02, linear)


OBSTACLE = Sphere([-1.6, 0.2], 0.1)
"""In the way of link 2 on the paper's circle: the run without distance rows passes 3.7 cm
into it (measured), the end effector stays 0.9 m away."""


def obstacle_scenario(rows: bool, margin: float = 0.02):
    scenario = get_builtin("paper-planar4")
    scene = CollisionScene(PlanarLinks(scenario.robot, LINK_RADIUS), [OBSTACLE], reach=0.5)
    grid = TimeGrid.table1(1e-3, tail="viable")
    config = replace(scenario.predictive, grid=grid)
    if rows:
        config = replace(config, constraints=(*config.constraints, DistanceRows(scene, margin, 2)))
    return replace(scenario, predictive=config), scene


@pytest.mark.slow
@pytest.mark.parametrize("order", [1, 2])
def test_the_arm_keeps_clear_of_a_disc_in_the_way_of_its_elbow(order: int) -> None:
    """The paper's task with a disc in the way of link 2: with the distance rows every sample
    keeps the 2 cm margin (to the solver's tolerance), the task is tracked within 1e-4 m and
    no bound is exceeded; the same controller without them drives link 2 into the disc."""
    scenario, scene = obstacle_scenario(rows=True)
    result = simulate(scenario.make_controller("predictive", order), scenario.initial_state(order))
    m = result.metrics
    clearance = scene.distances(result.log.positions, 0.0, gradients=False).distance.min()
    assert clearance >= 0.02 - 1e-6  # measured 0.0200
    assert (result.log.level == Level.NOMINAL).all()
    assert m["task_error_max"] < 1e-4  # measured 1.4e-7 m (k = 2), 7.9e-5 m (k = 1)
    assert max(m["violation"].values()) < 1e-9
    ignoring, _ = obstacle_scenario(rows=False)
    free = simulate(ignoring.make_controller("predictive", order), ignoring.initial_state(order))
    assert scene.distances(free.log.positions, 0.0, gradients=False).distance.min() < 0.0


@pytest.mark.slow
def test_a_ball_moving_across_the_arm_is_kept_clear_at_its_time() -> None:
    """A disc sweeping from the left into link 2's way and up along it (waypoints in time):
    the rows read it where it is at t + b_i, so the arm keeps the margin at every sample
    against the disc's position at that sample (measured 0.0200 m; −0.10 m without the rows)."""
    from predik.collision import Waypoints

    scenario = get_builtin("paper-planar4")
    path = Waypoints([0.0, 1.0, 2.0, 3.0], [[-2.6, 0.2], [-2.2, 0.2], [-1.4, 0.3], [-1.4, 1.5]])
    scene = CollisionScene(
        PlanarLinks(scenario.robot, LINK_RADIUS), [Sphere([-2.6, 0.2], 0.1, motion=path)]
    )
    grid = TimeGrid.table1(1e-3, tail="viable")

    def clearance(rows: bool) -> float:
        config = replace(scenario.predictive, grid=grid)
        if rows:
            config = replace(config, constraints=(DistanceRows(scene, 0.02, 2),))
        run = replace(scenario, predictive=config)
        log = simulate(run.make_controller("predictive", 2), run.initial_state(2)).log
        times = log.time[: len(log.positions)]
        return min(
            scene.distances(q, t, gradients=False).distance.min()
            for q, t in zip(log.positions[::2], times[::2], strict=True)
        )

    assert clearance(rows=True) >= 0.02 - 1e-6
    assert clearance(rows=False) < 0.0
