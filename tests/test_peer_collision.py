"""The peers' collision avoidance: pink's barrier and mink's limit on predik's obstacles.

References: predik's coal scene (:class:`~predik.collision.scene.CollisionScene`) for the same
configurations, against MuJoCo's ``mj_geomDistance`` on mink's model and Pinocchio's
``computeDistances`` on pink's collision model (a cross-check of the obstacles' and bodies'
placements and shapes); in closed loop, the clearance each peer keeps on the Panda's circle
with a sphere in the way of its forearm, against the clearance of the same peer without it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("coal")

from predik import PlanarArm
from predik.collision import Box, Capsule, CollisionScene, HalfSpace, Sphere, Waypoints
from predik.collision.avoidance import CollisionAvoidance
from predik.collision.bodies import PlanarLinks
from predik.collision.urdf import UrdfBodies
from predik.exceptions import InvalidInputError
from predik.scenarios import get_builtin
from predik.scenarios.scenario import Scenario
from predik.simulation import simulate

pytestmark = pytest.mark.robots

MARGIN = 0.02
FOREARM_SPHERE = Sphere([0.05, 0.1, 0.55], 0.05)
"""In the way of the Panda's forearm (``panda_link5``) along panda-circle: without avoidance
both peers drive the forearm 6.6 cm into it; the end effector stays > 0.16 m from it."""


def rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def obstacles_of_every_kind() -> list:
    """A sphere, a tilted capsule, a rotated box, a tilted half-space and a moving sphere."""
    yaw = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    path = Waypoints([0.0, 1.0], [[0.3, 0.0, 0.8], [0.3, 0.3, 0.8]])
    return [
        Sphere([0.05, 0.1, 0.55], 0.05),
        Capsule([0.3, -0.3, 0.3], [0.4, 0.2, 0.6], 0.04),
        Box([0.2, 0.3, 0.5], [0.1, 0.2, 0.05], rotation=yaw @ rotation_x(0.5)),
        HalfSpace([0.2, 0.0, 1.0], [0.0, 0.0, 0.05]),
        Sphere([0.3, 0.0, 0.8], 0.06, motion=path),
    ]


def panda_with(obstacles: list, self_collision: bool = False, shapes: str = "meshes") -> Scenario:
    """panda-circle with ``obstacles`` kept ``MARGIN`` away from its bodies of ``shapes``."""
    base = get_builtin("panda-circle")
    bodies = UrdfBodies(base.robot, shapes=shapes)  # type: ignore[arg-type]
    scene = CollisionScene(bodies, obstacles, self_collision=self_collision)
    return replace(base, collision=CollisionAvoidance(scene, margin=MARGIN))


def random_configurations(scenario: Scenario, count: int, seed: int) -> np.ndarray:
    """Seeded configurations within the position bounds."""
    lo, hi = scenario.bounds.of(0)
    return np.random.default_rng(seed).uniform(lo, hi, (count, lo.size))


def reference_distances(scenario: Scenario, q: np.ndarray, t: float) -> np.ndarray:
    """predik's distances of every (body, obstacle) pair at q and t, ``(bodies, obstacles)``."""
    assert scenario.collision is not None
    scene = scenario.collision.scene
    everything = CollisionScene(scene.bodies, scene.obstacles, self_collision=False, reach=np.inf)
    found = everything.distances(q, t, gradients=False).distance
    table = np.full((len(scene.bodies.names), len(scene.obstacles)), np.nan)
    for pair, distance in zip(everything.pairs, found, strict=True):
        table[pair.body, pair.obstacle] = distance
    return table


@pytest.mark.parametrize("shapes", ["meshes", "capsules"])
def test_mujoco_distances_agree_with_predik_scene(shapes: str) -> None:
    """mink's model (the obstacles as mocap geoms) measures what predik's coal scene measures.

    Meshes: both take the convex hulls of the Panda's collision meshes (MuJoCo's hull of the
    STL, coal's of the same triangles) and the same primitives; capsules: predik's bounding
    capsules added to mink's model as geoms of their links. Their GJK/EPA solvers agree within
    1e-4 m (measured: 2.3e-5 m at worst over these configurations, penetrations included), far
    below the 2 cm margin. A misplaced geom (a half-size for a size, a quaternion in the wrong
    order, a plane on the wrong side) would be off by centimetres.
    """
    mujoco = pytest.importorskip("mujoco")
    from predik.controllers.peer_collision import body_links, mujoco_body_shapes
    from predik.robots.mujoco import mujoco_model

    obstacles = obstacles_of_every_kind()
    scenario = panda_with(obstacles, shapes=shapes)
    assert scenario.collision is not None
    bodies = scenario.collision.scene.bodies
    added = mujoco_body_shapes(scenario.collision)
    assert len(added) == (0 if shapes == "meshes" else len(bodies.names))
    model = mujoco_model(scenario.robot, obstacles=obstacles, body_shapes=added)
    if shapes == "capsules":
        geoms = list(model.body_geoms)
    else:  # body i is the k-th <collision> of its link: the k-th geom of the link's body
        links = body_links(bodies)
        geoms = []
        for i, link in enumerate(links):
            of_link = [
                g
                for g in model.robot_geoms()
                if model.model.body(model.model.geom_bodyid[g]).name == link
            ]
            geoms.append(of_link[links[:i].count(link)])
    data = mujoco.MjData(model.model)
    fromto = np.zeros(6)
    checked = penetrating = 0
    for q, t in zip(
        random_configurations(scenario, 6, seed=5), (0.0, 0.2, 0.4, 0.6, 0.8, 1.0), strict=True
    ):
        data.qpos[model.qpos_index] = q
        model.place_obstacles(data, t)
        mujoco.mj_kinematics(model.model, data)
        expected = reference_distances(scenario, q, t)
        for body, geom in enumerate(geoms):
            for o, obstacle_geom in enumerate(model.obstacle_geoms):
                if expected[body, o] > 0.5:
                    continue  # far pairs: MuJoCo returns its cut-off
                found = mujoco.mj_geomDistance(model.model, data, geom, obstacle_geom, 1.0, fromto)
                assert found == pytest.approx(expected[body, o], abs=1e-4), (body, o)
                checked += 1
                penetrating += expected[body, o] < 0.0
    assert checked > 50
    assert penetrating > 0


@pytest.mark.parametrize("shapes", ["meshes", "capsules"])
def test_pink_collision_model_agrees_with_predik_scene(shapes: str) -> None:
    """pink's collision model (the obstacles fixed to the universe) holds predik's pairs.

    The same coal shapes at the same placements: the distances agree to GJK's tolerance.
    Every body that moves with q gets a pair with every obstacle (the base, fixed, none).
    """
    pink = pytest.importorskip("pink")

    obstacles = obstacles_of_every_kind()
    scenario = panda_with(obstacles, shapes=shapes)
    assert scenario.collision is not None
    bodies = scenario.collision.scene.bodies
    controller = scenario.make_controller("pink")
    geometry = controller._geometry
    at_q0 = np.concatenate(
        [a.reshape(len(bodies.names), -1) for a in bodies.placements(scenario.q0)], axis=1
    )
    moved = np.concatenate(
        [a.reshape(len(bodies.names), -1) for a in bodies.placements(scenario.q0 + 0.3)], axis=1
    )
    moving = {b for b in range(len(bodies.names)) if not np.allclose(at_q0[b], moved[b])}
    assert len(moving) == len(bodies.names) - 1  # all but panda_link0
    pairs = {(int(p.first), int(p.second)) for p in geometry.collisionPairs}
    n_bodies = len(bodies.names)
    assert pairs == {(b, n_bodies + o) for b in moving for o in range(len(obstacles))}
    for q, t in zip(random_configurations(scenario, 4, seed=7), (0.0, 0.3, 0.6, 1.0), strict=True):
        controller._place_obstacles(t)
        configuration = pink.Configuration(
            controller._model,
            controller._model.createData(),
            scenario.robot.to_configuration(q),
            collision_model=geometry,
        )
        expected = reference_distances(scenario, q, t)
        for k, pair in enumerate(geometry.collisionPairs):
            obstacle = int(pair.second) - n_bodies
            found = configuration.collision_data.distanceResults[k].min_distance
            assert found == pytest.approx(expected[int(pair.first), obstacle], abs=1e-6)


def test_moving_obstacles_follow_their_trajectory_in_both_peers() -> None:
    """The moving sphere is where ``placement(t)`` puts it, in mink's data and pink's model."""
    pytest.importorskip("mink")
    pytest.importorskip("pink")
    path = Waypoints([0.0, 1.0], [[0.6, -0.4, 0.9], [0.6, 0.4, 0.9]])
    scenario = panda_with([Sphere([0.6, -0.4, 0.9], 0.05, motion=path)])
    xi = scenario.initial_state(1)
    mink, pink = scenario.make_controller("mink"), scenario.make_controller("pink")
    mink.reset(xi)
    pink.reset(xi)
    geom = mink._mujoco.obstacle_geoms[0]
    obstacle_index = len(scenario.collision.scene.bodies.names)
    for t in (0.0, 0.25, 0.5):
        mink.step(xi, t)
        pink.step(xi, t)
        expected = np.array([0.6, -0.4 + 0.8 * t, 0.9])
        np.testing.assert_allclose(mink._configuration.data.geom_xpos[geom], expected, atol=1e-12)
        placed = pink._configuration.collision_data.oMg[obstacle_index]
        np.testing.assert_allclose(placed.translation, expected, atol=1e-12)


def test_self_collision_pairs_are_predik_pairs() -> None:
    """With self-collision, both peers check the link pairs of ``UrdfBodies.self_pairs``."""
    pytest.importorskip("mink")
    pytest.importorskip("pink")
    from predik.controllers.peer_collision import body_links

    scenario = panda_with([FOREARM_SPHERE], self_collision=True)
    assert scenario.collision is not None
    bodies = scenario.collision.scene.bodies
    links = body_links(bodies)
    expected = {frozenset((links[i], links[j])) for i, j in bodies.self_pairs}
    assert frozenset(("panda_link1", "panda_link2")) not in expected  # adjacent
    assert frozenset(("panda_link0", "panda_link5")) in expected
    pink = scenario.make_controller("pink")
    pink_pairs = [(int(p.first), int(p.second)) for p in pink._geometry.collisionPairs]
    assert pink_pairs[16:] == list(bodies.self_pairs)
    mink = scenario.make_controller("mink")
    limit = mink._limits[-1]
    model = mink._model
    obstacle = mink._mujoco.obstacle_geoms[0]

    def link(geom: int) -> str:
        return str(model.body(model.geom_bodyid[geom]).name)

    found = {
        frozenset((link(a), link(b))) for a, b in limit.geom_id_pairs if obstacle not in (a, b)
    }
    assert found == expected
    with_obstacle = {
        link(a if b == obstacle else b) for a, b in limit.geom_id_pairs if obstacle in (a, b)
    }
    assert with_obstacle == set(links) - {"panda_link0"}  # mink drops the base, welded to the world
    assert limit.minimum_distance_from_collisions == MARGIN
    assert limit.collision_detection_distance == pytest.approx(MARGIN + 0.1)


def test_peers_refuse_a_scene_they_cannot_model() -> None:
    pytest.importorskip("mink")
    pytest.importorskip("pink")
    from predik.controllers.mink_ik import MinkController
    from predik.controllers.pink_ik import PinkController
    from predik.robots.mujoco import mujoco_model

    scenario = panda_with([FOREARM_SPHERE])
    with pytest.raises(InvalidInputError, match=r"holds 0 obstacles, the collision scene 1 others"):
        MinkController(
            mujoco_model(scenario.robot),
            scenario.task,
            scenario.bounds,
            1e-3,
            collision=scenario.collision,
        )
    capsules = PlanarLinks(PlanarArm([0.1] * 7))  # the Panda's 7 joints, but no URDF geometry
    links = CollisionAvoidance(CollisionScene(capsules, [FOREARM_SPHERE]))
    with pytest.raises(
        InvalidInputError, match=r"the pink baseline avoids collisions with the URDF"
    ):
        replace(scenario, collision=links).make_controller("pink")
    ur5 = get_builtin("ur5-line")
    with pytest.raises(InvalidInputError, match=r"the scene's bodies are those of .*'panda'"):
        PinkController(ur5.robot, ur5.task, ur5.bounds, 1e-3, collision=scenario.collision)


@pytest.mark.slow
@pytest.mark.parametrize("shapes", ["meshes", "capsules"])
@pytest.mark.parametrize("peer", ["pink", "mink"])
def test_peer_keeps_clear_of_the_forearm_sphere(peer: str, shapes: str) -> None:
    """Without its limit the peer drives the forearm into the sphere; with it, it keeps clear.

    Measured (every sample, predik's scene, the margin 20 mm), meshes / capsules: without,
    −65.6 / −89.2 mm for both (panda_link5, t ≈ 2.6 s); with, pink 20.15 / 20.00 mm (task
    error ≤ 2.2 / 1.3 mm: its AccelerationLimit slows the elbow's swing; q̈ at its 20 rad/s²
    bound, jerk up to 4·10⁴ rad/s³) and mink 19.91 / 19.80 mm (0.1 / 0.2 mm inside the margin:
    its rows are linear in Δq about the measured q; task error ≤ 0.03 / 1.0 mm, through a
    one-cycle velocity jump of 1.3·10³ / 3.1·10³ rad/s², having no acceleration limit). A
    barrier is no hard guarantee, so the bound asserted is the margin less 0.5 mm.
    """
    pytest.importorskip(peer)
    scenario = panda_with([FOREARM_SPHERE], shapes=shapes)
    assert scenario.collision is not None
    clearance = {}
    for name, run in (("without", replace(scenario, collision=None)), ("with", scenario)):
        result = simulate(run.make_controller(peer), run.initial_state(1))
        log = result.log
        closest = scenario.collision.clearance(log.positions, log.time[: len(log.positions)])
        clearance[name] = closest.distance
        assert closest.pair.startswith("panda_link5"), (name, closest)  # the forearm
        assert (log.level == 0).all(), name  # no cycle failed
        assert result.metrics["violation"]["velocity"] <= 1e-9
        assert result.metrics["task_error_max"] < 5e-3
    assert clearance["without"] < -0.06
    assert clearance["with"] >= MARGIN - 5e-4


@pytest.mark.slow
@pytest.mark.parametrize("peer", ["pink", "mink"])
def test_peer_against_a_sphere_moving_into_the_forearm(peer: str) -> None:
    """A sphere slides 0.3 m into the forearm's way (0.5 s to 2 s, 0.2 m/s): the peers follow it.

    Their one-step rows know the sphere where it is, not where it goes: measured (capsules),
    without −89.2 mm for both; with, pink −3.0 mm (its QP turns infeasible once inside the
    margin: 2159 braking cycles) and mink −4.5 mm (tracking within 0.05 mm), both at t = 2.0 s,
    when the sphere stops. Asserted: the limit moves the closest approach to the sphere's
    arrival and improves it by more than 8 cm; not that it keeps the margin, which it does not.
    """
    pytest.importorskip(peer)
    path = Waypoints([0.0, 0.5, 2.0], [[0.05, 0.4, 0.55], [0.05, 0.4, 0.55], [0.05, 0.1, 0.55]])
    scenario = panda_with([Sphere([0.05, 0.4, 0.55], 0.05, motion=path)], shapes="capsules")
    assert scenario.collision is not None
    found = {}
    for name, run in (("without", replace(scenario, collision=None)), ("with", scenario)):
        log = simulate(run.make_controller(peer), run.initial_state(1)).log
        found[name] = scenario.collision.clearance(log.positions, log.time[: len(log.positions)])
    assert found["without"].distance < -0.08
    assert found["with"].distance > found["without"].distance + 0.08
    assert found["with"].time == pytest.approx(2.0, abs=0.05)
