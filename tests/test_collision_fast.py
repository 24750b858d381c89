"""The closed-form fast path against coal (the reference path), closed forms and finite
differences; the batched point Jacobians; the URDF bounding capsules."""

from __future__ import annotations

import numpy as np
import pytest

from predik import PlanarArm, compiled
from predik.collision import (
    Box,
    Capsule,
    CollisionScene,
    HalfSpace,
    PlanarLinks,
    Sphere,
    Waypoints,
    primitives,
)

pytest.importorskip("coal")

# Each closed-form test runs the compiled kernel (where numba is installed) and the NumPy code.
PATHS = pytest.mark.parametrize(
    "kernel",
    [
        pytest.param(
            True,
            id="compiled",
            marks=pytest.mark.skipif(not compiled.AVAILABLE, reason="needs numba ([fast])"),
        ),
        pytest.param(False, id="numpy"),
    ],
)

ARM = PlanarArm([1.0, 1.0, 1.0, 1.0])
RADIUS = 0.05


def planar_obstacles() -> list:
    """A sphere, a tilted capsule (out of the plane too), a floor, and moving ones."""
    path = Waypoints([0.0, 1.0], [[-1.0, 1.0], [1.0, 2.0]])
    return [
        Sphere([0.4, 1.1], 0.3),
        Capsule([2.5, -1.0, -0.2], [2.9, 1.0, 0.3], 0.1),
        HalfSpace([0.2, 1.0, 0.0], [0.0, -2.5, 0.0]),
        Sphere([0.0, 0.0], 0.2, motion=path),
        Capsule([-2.0, -1.0], [-1.5, 1.0], 0.1, motion=path),
        HalfSpace([-1.0, 0.3, 0.0], [3.0, 0.0, 0.0], motion=path),
    ]


def axes_cross(scene: CollisionScene, distance: np.ndarray) -> np.ndarray:
    """Pairs whose axes meet (d = −r₁ − r₂): no normal, coal and the fast path may differ."""
    radii = np.zeros(scene.n_pairs)
    for index, pair in enumerate(scene.pairs):
        first = scene._body_shapes[pair.body]
        other = (
            scene._body_shapes[pair.other]
            if pair.other is not None
            else scene._obstacle_shapes[pair.obstacle]
        )
        radii[index] = first.radius + getattr(other, "radius", np.nan)
    return np.abs(distance + radii) < 1e-9


@PATHS
def test_the_planar_fast_path_equals_coal_distances_and_gradients(kernel: bool) -> None:
    """Links against spheres, a capsule, a half-space, a moving sphere and each other, at 200
    random configurations and times: distances to 1e-9 m, gradients to 1e-8."""
    bodies = PlanarLinks(ARM, RADIUS, self_collision=True)
    fast = CollisionScene(bodies, planar_obstacles(), reach=np.inf, compiled=kernel)
    reference = CollisionScene(bodies, planar_obstacles(), reach=np.inf, fast=False)
    assert fast.fast_path
    assert fast.compiled_path == kernel
    assert not reference.fast_path
    rng = np.random.default_rng(10)
    q = rng.uniform(-2.0, 2.0, size=(200, 4))
    t = rng.uniform(-0.5, 1.5, size=200)
    found, expected = fast.distances(q, t), reference.distances(q, t)
    assert (found.distance < 0).any()  # overlaps
    assert (found.distance > 0).any()  # and gaps
    np.testing.assert_allclose(found.distance, expected.distance, atol=1e-9)
    keep = ~axes_cross(fast, expected.distance)
    np.testing.assert_allclose(found.gradient[keep], expected.gradient[keep], atol=1e-8)
    assert any(pair.other is not None for pair in fast.pairs)


@PATHS
def test_fast_gradients_are_the_finite_differences_of_fast_distances(kernel: bool) -> None:
    bodies = PlanarLinks(ARM, RADIUS, self_collision=True)
    scene = CollisionScene(bodies, planar_obstacles(), reach=np.inf, compiled=kernel)
    assert scene.compiled_path == kernel
    rng = np.random.default_rng(11)
    h = 1e-6
    for q in rng.uniform(-2.0, 2.0, size=(20, 4)):
        found = scene.distances(q, 0.3)
        numeric = np.column_stack(
            [
                (
                    scene.distances(q + h * e, 0.3, gradients=False).distance
                    - scene.distances(q - h * e, 0.3, gradients=False).distance
                )
                / (2 * h)
                for e in np.eye(4)
            ]
        )
        np.testing.assert_allclose(found.gradient, numeric, atol=1e-6)


@PATHS
def test_box_pairs_go_to_coal_and_the_rest_stays_closed_form(kernel: bool) -> None:
    """A box among the obstacles: its pairs by coal (as the reference), the others fast."""
    obstacles = [*planar_obstacles(), Box([0.0, 2.5, 0.0], [0.4, 0.4, 0.4])]
    bodies = PlanarLinks(ARM, RADIUS)
    fast = CollisionScene(bodies, obstacles, reach=np.inf, compiled=kernel)
    reference = CollisionScene(bodies, obstacles, reach=np.inf, fast=False)
    assert fast.fast_path
    assert fast.compiled_path == kernel
    q = np.random.default_rng(12).uniform(-2.0, 2.0, size=(50, 4))
    found, expected = fast.distances(q, 0.5), reference.distances(q, 0.5)
    np.testing.assert_allclose(found.distance, expected.distance, atol=1e-9)
    keep = ~axes_cross(fast, expected.distance)
    np.testing.assert_allclose(found.gradient[keep], expected.gradient[keep], atol=1e-8)


def test_the_fast_broad_phase_reads_inf_exactly_beyond_reach() -> None:
    obstacles = planar_obstacles()
    bodies = PlanarLinks(ARM, RADIUS, self_collision=True)
    near = CollisionScene(bodies, obstacles, reach=0.3)
    every = CollisionScene(bodies, obstacles, reach=np.inf)
    q = np.random.default_rng(13).uniform(-2.0, 2.0, size=(60, 4))
    a, b = near.distances(q, 0.2), every.distances(q, 0.2)
    beyond = b.distance > 0.3
    assert beyond.any()
    assert (~beyond).any()
    assert np.isinf(a.distance[beyond]).all()
    assert (a.gradient[beyond] == 0.0).all()
    np.testing.assert_array_equal(a.distance[~beyond], b.distance[~beyond])
    np.testing.assert_array_equal(a.gradient[~beyond], b.gradient[~beyond])


def test_one_configuration_reads_as_before() -> None:
    scene = CollisionScene(PlanarLinks(ARM, RADIUS), planar_obstacles(), reach=np.inf)
    q = np.array([0.3, -0.2, 0.5, 0.1])
    one, many = scene.distances(q, 0.4), scene.distances(q[None], [0.4])
    assert one.distance.shape == (scene.n_pairs,)
    assert one.gradient.shape == (scene.n_pairs, 4)
    np.testing.assert_array_equal(one.distance, many.distance[0])


def brute_force(p0, p1, q0, q1) -> float:
    """The segments' distance by a fine grid of both parameters."""
    s = np.linspace(0.0, 1.0, 2001)
    a = p0 + s[:, None] * (p1 - p0)
    b = q0 + s[:, None] * (q1 - q0)
    best = np.inf
    for point in a[::10]:
        best = min(best, float(np.min(np.linalg.norm(b - point, axis=1))))
    return best


@pytest.mark.parametrize(
    ("p0", "p1", "q0", "q1"),
    [
        ([0, 0, 0], [1, 0, 0], [0.5, 1, 0], [1.5, 1, 0]),  # parallel, overlapping span
        ([0, 0, 0], [1, 0, 0], [2, 0.5, 0], [3, 0.5, 0]),  # parallel, disjoint span
        ([0, 0, 0], [1, 0, 0], [0.3, 0.2, 1], [0.3, 0.2, 1]),  # a point above
        ([0, 0, 0], [0, 0, 0], [1, 1, 0], [1, 1, 0]),  # two points
        ([0, 0, 0], [1, 1, 0], [0, 1, 0.5], [1, 0, 0.5]),  # skew, interior points
        ([0, 0, 0], [1, 0, 0], [1.5, -1, 0.2], [1.5, 1, 0.2]),  # an end against an interior
    ],
)
def test_segment_segment_is_the_true_distance_also_when_parallel(p0, p1, q0, q1) -> None:
    p0, p1, q0, q1 = (np.asarray(x, dtype=float) for x in (p0, p1, q0, q1))
    found = primitives.segment_segment(p0, p1, np.array(0.1), q0, q1, np.array(0.05))
    np.testing.assert_allclose(found.distance + 0.15, brute_force(p0, p1, q0, q1), atol=1e-6)
    # The witness points lie on the surfaces, d apart along n.
    np.testing.assert_allclose(found.second - found.first, found.distance * found.normal)


@PATHS
def test_degenerate_normals_are_the_documented_ones(kernel: bool) -> None:
    """A disc centred on a link's axis: the in-plane perpendicular of the link; two links
    crossing in the plane: their common perpendicular z (d is locally constant there)."""
    q = np.array([0.0, 0.0, 0.0, 0.0])  # the arm along x
    scene = CollisionScene(
        PlanarLinks(ARM, RADIUS), [Sphere([0.5, 0.0], 0.1)], reach=np.inf, compiled=kernel
    )
    assert scene.compiled_path == kernel
    found = scene.distances(q)
    np.testing.assert_allclose(found.distance[0], -0.15)
    # u₁ = x: the least aligned world axes are y and z, the highest (z) is taken: n = x × z.
    np.testing.assert_allclose(
        found.gradient[0],
        -np.array([0.0, -1.0, 0.0]) @ np.array(scene.bodies.point_jacobian(q, 0, [0.5, 0.0, 0.0])),
    )
    closest = primitives.segment_point(
        np.zeros(3),
        np.array([1.0, 0.0, 0.0]),
        np.array(1.0),
        np.array(0.05),
        np.array([0.5, 0.0, 0.0]),
        np.array(0.1),
    )
    np.testing.assert_allclose(closest.normal, [0.0, -1.0, 0.0])
    crossing = primitives.segment_segment(
        np.array([0.0, -1.0, 0.0]),
        np.array([0.0, 1.0, 0.0]),
        np.array(0.05),
        np.array([-1.0, 0.0, 0.0]),
        np.array([1.0, 0.0, 0.0]),
        np.array(0.05),
    )
    np.testing.assert_allclose(crossing.normal, [0.0, 0.0, -1.0])  # y × x
    np.testing.assert_allclose(crossing.distance, -0.1)


def test_planar_point_jacobians_batch_the_single_ones_and_are_derivatives() -> None:
    bodies = PlanarLinks(ARM, RADIUS)
    rng = np.random.default_rng(14)
    q = rng.uniform(-2.0, 2.0, size=(5, 4))
    which = rng.integers(0, 4, size=(5, 3))
    points = rng.normal(size=(5, 3, 3))
    batched = bodies.point_jacobians(q, which, points)
    for i in range(5):
        for k in range(3):
            np.testing.assert_allclose(
                batched[i, k], bodies.point_jacobian(q[i], which[i, k], points[i, k])
            )
    # A point fixed on a body moves with it: finite differences of its world position.
    rotations, positions = bodies.placements(q[0])
    local = rotations[2].T @ (points[0, 0] - positions[2])
    h = 1e-6
    numeric = np.column_stack(
        [
            (
                bodies.placements(q[0] + h * e)[0][2] @ local
                + bodies.placements(q[0] + h * e)[1][2]
                - bodies.placements(q[0] - h * e)[0][2] @ local
                - bodies.placements(q[0] - h * e)[1][2]
            )
            / (2 * h)
            for e in np.eye(4)
        ]
    )
    np.testing.assert_allclose(
        bodies.point_jacobians(q[:1], np.array([2]), points[:1, :1])[0, 0], numeric, atol=1e-8
    )


@pytest.fixture(scope="module")
def panda():
    pytest.importorskip("pinocchio")
    from predik.robots.pinocchio import PinocchioRobot

    return PinocchioRobot.from_model("panda")


def panda_configurations(robot, count: int, seed: int) -> np.ndarray:
    lower, upper = robot.bounds.position_min, robot.bounds.position_max
    return np.random.default_rng(seed).uniform(lower, upper, size=(count, robot.n_joints))


def test_every_hull_vertex_lies_in_its_links_capsule(panda) -> None:
    """Each link's capsule, in the joint's frame, contains the vertices of all its objects
    (convex hulls' points, boxes' corners): distance to the axis ≤ r."""
    from predik.collision.urdf import UrdfBodies, _balls

    capsules = UrdfBodies(panda, shapes="capsules")
    meshes = UrdfBodies(panda)
    objects = list(meshes._geometry.geometryObjects)
    assert capsules.names == tuple(dict.fromkeys(meshes._links))
    for b, link in enumerate(capsules.names):
        shape, frame = capsules.geometries()[b], capsules._local[b]
        half = float(getattr(shape, "halfLength", 0.0))
        a = frame[:3, :3] @ [0.0, 0.0, -half] + frame[:3, 3]
        u = frame[:3, :3] @ [0.0, 0.0, 2 * half]
        vertices = np.concatenate(
            [
                _balls(link, item)[0]
                for item, name in zip(objects, meshes._links, strict=True)
                if name == link
            ]
        )
        s = np.clip((vertices - a) @ u / max(u @ u, 1e-300), 0.0, 1.0)
        gap = np.linalg.norm(vertices - (a + s[:, None] * u), axis=1)
        assert gap.max() <= shape.radius + 1e-12, link
        assert gap.max() >= shape.radius - 1e-9, link  # and the radius is not loose


def test_capsule_distances_never_exceed_the_mesh_distances(panda) -> None:
    """Conservative: at random configurations against random spheres, each link's capsule
    distance ≤ the smallest of its objects' (convex hull) distances; self pairs alike."""
    from predik.collision.urdf import UrdfBodies

    capsules = UrdfBodies(panda, shapes="capsules")
    meshes = UrdfBodies(panda)
    rng = np.random.default_rng(20)
    q = panda_configurations(panda, 30, 21)
    for centre in rng.uniform([-0.6, -0.6, 0.0], [0.6, 0.6, 1.0], size=(6, 3)):
        obstacles = [Sphere(centre, 0.05)]
        a = CollisionScene(capsules, obstacles, self_collision=False, reach=np.inf)
        b = CollisionScene(meshes, obstacles, self_collision=False, reach=np.inf)
        fine, coarse = (
            b.distances(q, gradients=False).distance,
            a.distances(q, gradients=False).distance,
        )
        for index, link in enumerate(capsules.names):
            mine = [i for i, name in enumerate(meshes._links) if name == link]
            assert (coarse[:, index] <= fine[:, mine].min(axis=1) + 1e-9).all(), link
    a = CollisionScene(capsules, [], reach=np.inf)
    b = CollisionScene(meshes, [], reach=np.inf)
    coarse, fine = (
        a.distances(q, gradients=False).distance,
        b.distances(q, gradients=False).distance,
    )
    for index, (i, j) in enumerate(capsules.self_pairs):
        mine = [
            k
            for k, (x, y) in enumerate(meshes.self_pairs)
            if {meshes._links[x], meshes._links[y]} == {capsules.names[i], capsules.names[j]}
        ]
        assert (coarse[:, index] <= fine[:, mine].min(axis=1) + 1e-9).all()


def test_capsules_check_the_same_link_pairs_as_the_meshes(panda) -> None:
    """The SRDF's disabled pairs and the adjacent links stay out with either shape."""
    from predik.collision.urdf import UrdfBodies, _disabled_links

    capsules = UrdfBodies(panda, shapes="capsules")
    meshes = UrdfBodies(panda)

    def links(bodies) -> set:
        return {frozenset((bodies._links[i], bodies._links[j])) for i, j in bodies.self_pairs}

    assert links(capsules) == links(meshes)
    assert len(capsules.self_pairs) == len(links(capsules))  # one body per link
    assert capsules.srdf is not None
    assert not links(capsules) & _disabled_links(capsules.srdf)


@PATHS
def test_urdf_capsules_fast_path_equals_coal(panda, kernel: bool) -> None:
    """Capsule links against a sphere, a capsule, a table and each other (self pairs), the
    sphere moving: the fast path equals coal's capsule distances and gradients, and the
    gradients are finite differences."""
    from predik.collision.urdf import UrdfBodies

    capsules = UrdfBodies(panda, shapes="capsules", compiled=kernel)
    obstacles = [
        Sphere([0.3, 0.0, 0.6], 0.1, motion=Waypoints([0.0, 1.0], [[0.3, 0, 0.6], [0, 0.3, 0.5]])),
        Capsule([0.4, -0.3, 0.2], [0.4, 0.3, 0.5], 0.05),
        HalfSpace([0.0, 0.0, 1.0], [0.0, 0.0, 0.1]),
    ]
    fast = CollisionScene(capsules, obstacles, reach=np.inf, compiled=kernel)
    reference = CollisionScene(capsules, obstacles, reach=np.inf, fast=False)
    assert fast.fast_path
    assert fast.compiled_path == kernel
    assert capsules._chain.compiled == kernel  # the joints' frames: NumPy on the reference
    assert not CollisionScene(UrdfBodies(panda), obstacles).fast_path  # meshes: coal
    q = panda_configurations(panda, 40, 22)
    t = np.linspace(0.0, 1.0, 40)
    found, expected = fast.distances(q, t), reference.distances(q, t)
    np.testing.assert_allclose(found.distance, expected.distance, atol=1e-9)
    keep = ~axes_cross(fast, expected.distance)
    np.testing.assert_allclose(found.gradient[keep], expected.gradient[keep], atol=1e-8)
    # The base (fixed to the world) and the two fixed obstacles: never reported, both paths.
    constant = [
        index
        for index, pair in enumerate(fast.pairs)
        if pair.body in capsules.fixed_bodies and pair.obstacle in (1, 2)
    ]
    assert constant
    assert np.isinf(found.distance[:, constant]).all()
    assert np.isinf(expected.distance[:, constant]).all()
    reported = np.isfinite(found.distance[0])
    h = 1e-6
    for i in range(5):
        numeric = np.column_stack(
            [
                (
                    fast.distances(q[i] + h * e, t[i], gradients=False).distance[reported]
                    - fast.distances(q[i] - h * e, t[i], gradients=False).distance[reported]
                )
                / (2 * h)
                for e in np.eye(panda.n_joints)
            ]
        )
        np.testing.assert_allclose(found.gradient[i][reported], numeric, atol=1e-6)


@pytest.mark.parametrize("shapes", ["meshes", "capsules"])
def test_urdf_point_jacobians_batch_the_single_ones(panda, shapes: str) -> None:
    """Batched from the world-frame joint twists, masked by the supporting joints, against
    the per-point LOCAL_WORLD_ALIGNED Jacobian and finite differences of placements."""
    from predik.collision.urdf import UrdfBodies

    bodies = UrdfBodies(panda, shapes=shapes)
    rng = np.random.default_rng(23)
    q = panda_configurations(panda, 4, 24)
    which = rng.integers(0, len(bodies.names), size=(4, 6))
    points = rng.normal(scale=0.5, size=(4, 6, 3))
    batched = bodies.point_jacobians(q, which, points)
    normals = rng.normal(size=(4, 6, 3))
    projected = bodies.normal_jacobians(q, which, points, normals)
    for i in range(4):
        for k in range(6):
            single = bodies.point_jacobian(q[i], which[i, k], points[i, k])
            np.testing.assert_allclose(batched[i, k], single, atol=1e-12)
            np.testing.assert_allclose(projected[i, k], normals[i, k] @ single, atol=1e-12)
    body = len(bodies.names) - 1
    rotations, positions = bodies.placements(q[0])
    local = rotations[body].T @ (points[0, 0] - positions[body])
    h = 1e-6

    def world(x: np.ndarray) -> np.ndarray:
        R, p = bodies.placements(x)
        return R[body] @ local + p[body]

    numeric = np.column_stack(
        [(world(q[0] + h * e) - world(q[0] - h * e)) / (2 * h) for e in np.eye(panda.n_joints)]
    )
    np.testing.assert_allclose(
        bodies.point_jacobians(q[:1], np.array([body]), points[:1, :1])[0, 0],
        numeric,
        atol=1e-7,
    )


@PATHS
@pytest.mark.parametrize("self_collision", [False, True])
def test_the_bounding_sphere_prefilter_keeps_the_exact_broad_phase(
    self_collision: bool, kernel: bool
) -> None:
    """Spheres and capsules only (the prefilter's case): configurations where every
    obstacle pair is beyond reach (the prefilter skips them all) and ones where some are
    near read exactly what the all-pairs scene reads within reach, inf beyond."""
    obstacles = [Sphere([0.4, 1.1], 0.3), Capsule([2.5, -1.0, -0.2], [2.9, 1.0, 0.3], 0.1)]
    bodies = PlanarLinks(ARM, RADIUS, self_collision=self_collision)
    near = CollisionScene(bodies, obstacles, reach=0.2, compiled=kernel)
    every = CollisionScene(bodies, obstacles, reach=np.inf, compiled=kernel)
    q = np.random.default_rng(15).uniform(-3.0, 3.0, size=(300, 4))
    a, b = near.distances(q), every.distances(q)
    beyond = b.distance > 0.2
    obstacle_pairs = np.array([pair.obstacle is not None for pair in near.pairs])
    assert beyond[:, obstacle_pairs].all(axis=1).any()  # the prefilter's early exit
    assert (~beyond[:, obstacle_pairs]).any()
    assert np.isinf(a.distance[beyond]).all()
    assert (a.gradient[beyond] == 0.0).all()
    np.testing.assert_array_equal(a.distance[~beyond], b.distance[~beyond])
    np.testing.assert_array_equal(a.gradient[~beyond], b.gradient[~beyond])
    np.testing.assert_array_equal(
        near.distances(q, gradients=False).distance, a.distance
    )  # and without gradients


def test_urdf_geometry_of_spheres_takes_the_fast_path_as_meshes() -> None:
    """A URDF whose collision objects are spheres: shapes="meshes" keeps them as they are,
    the closed-form path (NumPy: its joints' motions are for capsules) equals coal."""
    from pathlib import Path

    from predik.collision.urdf import UrdfBodies
    from predik.robots.pinocchio import PinocchioRobot

    robot = PinocchioRobot(Path(__file__).parent / "data" / "spheres_arm.urdf", "tool")
    bodies = UrdfBodies(robot)
    obstacles = [Sphere([0.3, 0.0, 0.1], 0.05), HalfSpace([0.0, 0.0, 1.0], [0.0, 0.0, -0.2])]
    fast = CollisionScene(bodies, obstacles, reach=np.inf)
    reference = CollisionScene(bodies, obstacles, reach=np.inf, fast=False)
    assert fast.fast_path
    assert not fast.compiled_path
    q = np.random.default_rng(16).uniform(-3.0, 3.0, size=(30, 2))
    found, expected = fast.distances(q), reference.distances(q)
    assert np.isfinite(found.distance).any()
    np.testing.assert_allclose(found.distance, expected.distance, atol=1e-9)
    np.testing.assert_allclose(found.gradient, expected.gradient, atol=1e-8)


@pytest.mark.parametrize("shapes", ["meshes", "capsules"])
def test_urdf_bodies_with_mimic_joints_give_distances_and_their_derivatives(shapes: str) -> None:
    """A URDF with mimic joints (a coupled elbow, a mirrored finger) and collision geometry:
    no compiled path (the joints' motions are not the coordinates'), the closed form equals
    coal, and the gradients are the finite differences of the distances in predik's
    coordinates (the mimic joints' chain rule)."""
    from pathlib import Path

    from predik.collision.urdf import UrdfBodies
    from predik.robots.pinocchio import PinocchioRobot

    robot = PinocchioRobot(Path(__file__).parent / "data" / "mimic_bodies.urdf", "tool")
    bodies = UrdfBodies(robot, shapes=shapes)
    assert bodies.joint_support() is None
    obstacles = [Sphere([0.3, 0.0, 0.3], 0.05), Capsule([0.2, -0.2, 0.1], [0.2, 0.2, 0.1], 0.02)]
    scene = CollisionScene(bodies, obstacles, reach=np.inf)
    assert scene.fast_path == (shapes == "capsules")
    assert not scene.compiled_path
    rng = np.random.default_rng(17)
    bounds = robot.bounds
    q = rng.uniform(bounds.position_min, bounds.position_max, size=(6, robot.n_joints))
    found = scene.distances(q)
    reported = np.isfinite(found.distance)
    assert reported.sum() > 10
    if shapes == "capsules":
        expected = CollisionScene(bodies, obstacles, reach=np.inf, fast=False).distances(q)
        np.testing.assert_allclose(found.distance, expected.distance, atol=1e-9)
    smooth = np.ones(scene.n_pairs, dtype=bool)
    if shapes == "meshes":
        # coal's normals on its cylinders are off by up to 3e-4 (GJK), whatever the step: the
        # pairs of spheres (the hand and the fingers, which the mimic joints move) only.
        import coal

        sphere = [isinstance(shape, coal.Sphere) for shape in scene._body_shapes]
        smooth = np.array(
            [
                sphere[pair.body] and (pair.other is None or sphere[pair.other])
                for pair in scene.pairs
            ]
        )
    assert (reported & smooth).sum() >= 2 * len(q)
    h = 1e-6
    for i in range(len(q)):
        keep = reported[i] & smooth & ~axes_cross(scene, found.distance[i : i + 1])[0]
        numeric = np.column_stack(
            [
                (
                    scene.distances(q[i] + h * e, gradients=False).distance[keep]
                    - scene.distances(q[i] - h * e, gradients=False).distance[keep]
                )
                / (2 * h)
                for e in np.eye(robot.n_joints)
            ]
        )
        np.testing.assert_allclose(found.gradient[i][keep], numeric, atol=2e-6)
