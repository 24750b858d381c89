"""Obstacles in scenarios: the file format, the built-ins, the comparison and the clearance
metrics, checked against closed-form distances and in closed loop."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomllib
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from predik import get_builtin, simulate
from predik.collision import Box, CollisionScene, PlanarLinks, Sphere, Waypoints
from predik.collision.avoidance import CollisionAvoidance
from predik.comparison import IGNORING_OBSTACLES, default_runs
from predik.controllers.base import Level
from predik.exceptions import ScenarioError
from predik.scenarios.loader import load_scenario, scenario_from_dict

pytest.importorskip("coal")

EXAMPLE = Path(__file__).parents[1] / "examples" / "scenarios" / "planar4_obstacles.toml"
LINK_RADIUS = 0.05


def segment_distance(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from a point to the segment ab (closed form)."""
    s = np.clip((point - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(point - (a + s * (b - a))))


def disc_clearance(robot, positions: np.ndarray, centre, radius: float) -> np.ndarray:
    """Each sample's smallest link-capsule to disc distance, from the joint positions."""
    centre = np.asarray(centre, dtype=float)
    out = np.empty(len(positions))
    for i, q in enumerate(positions):
        joints = robot.joint_positions(q)
        out[i] = min(segment_distance(centre, joints[j], joints[j + 1]) for j in range(len(q))) - (
            LINK_RADIUS + radius
        )
    return out


def planar_table(**collision) -> dict:
    """A scenario file's tables: the paper's arm and circle, with ``collision`` tables."""
    return {
        "robot": {"type": "planar", "link_lengths": [1.0, 1.0, 1.0, 1.0]},
        "bounds": {
            "position_min": [0.0, -1.5708, -1.5708, -1.5708],
            "position_max": [3.1416, 1.5708, 1.5708, 1.5708],
            "velocity": 4.0,
            "acceleration": 100.0,
        },
        "task": {
            "type": "position",
            "path": "circle",
            "center": [0.0, 2.0],
            "radius": 1.0,
            "duration": 3.0,
            "acceleration_time": 0.5,
        },
        **collision,
    }


def test_the_example_file_reads_every_obstacle_type_and_its_motion() -> None:
    """The file's disc, wall and moving ball, at their places and times: distances of a
    configuration against the closed forms (segment to disc; lowest x of a link to the wall)."""
    scenario = load_scenario(EXAMPLE)
    avoidance = scenario.collision
    assert avoidance is not None
    assert avoidance.margin == 0.02
    scene = avoidance.scene
    names = [obstacle.name for obstacle in scene.obstacles]
    assert names == ["disc", "wall", "ball"]
    scene = replace(scene, reach=np.inf)  # every pair computed
    ball_at = np.array([1.8, 1.0])  # halfway along its trajectory at 1.5 s
    for q in np.random.default_rng(1).uniform(-1.5, 1.5, size=(10, 4)):
        joints = scenario.robot.joint_positions(q)
        found = scene.distances(q, 1.5, gradients=False).distance.reshape(4, 3)
        expected = [
            [
                segment_distance(np.array([-1.6, 0.2]), a, b) - 0.15,
                min(a[0], b[0]) + 2.2 - LINK_RADIUS,  # the wall x = -2.2, free side +x
                segment_distance(ball_at, a, b) - 0.13,
            ]
            for a, b in itertools.pairwise(joints)
        ]
        np.testing.assert_allclose(found, expected, atol=1e-9)


def test_the_file_and_the_builtin_give_the_same_scene() -> None:
    """``planar4-obstacle`` written as a file: the same distances at random configurations."""
    builtin = get_builtin("planar4-obstacle")
    data = planar_table(
        obstacles=[{"type": "sphere", "center": [-1.6, 0.2], "radius": 0.1}],
        collision={"margin": 0.02, "pairs_per_instant": 2},
    )
    loaded = scenario_from_dict(data)
    assert loaded.collision is not None
    assert builtin.collision is not None
    configurations = np.random.default_rng(0).uniform(-1.5, 1.5, size=(20, 4))
    np.testing.assert_allclose(
        loaded.collision.scene.distances(configurations, 0.0, gradients=False).distance,
        builtin.collision.scene.distances(configurations, 0.0, gradients=False).distance,
    )
    assert loaded.collision.pairs_per_instant == builtin.collision.pairs_per_instant == 2


@pytest.mark.parametrize(
    ("tables", "message"),
    [
        ({"obstacles": [{"type": "cone", "center": [0, 0]}]}, "needs type = one of"),
        ({"obstacles": [{"type": "sphere", "center": [1, 1]}]}, "needs the key 'radius'"),
        (
            {"obstacles": [{"type": "sphere", "center": [1, 1], "radius": 0.1, "size": 1}]},
            "unknown key 'size'",
        ),
        (
            {"obstacles": [{"type": "sphere", "center": [1, 1], "radius": -0.1}]},
            "radius must be a positive number",
        ),
        (
            {"obstacles": [{"type": "box", "center": [1, 1], "size": [1, 1]}]},
            "size must be 3 positive side lengths",
        ),
        ({"obstacles": {"type": "sphere"}}, "array of tables"),
        ({"collision": {"margin": -0.01}}, "margin must be a non-negative distance"),
        ({"collision": {"margins": 0.01}}, "unknown key 'margins' in \\[collision\\]"),
        ({"collision": {"srdf": "x.srdf"}}, "srdf applies to URDF robots"),
        ({"collision": {"self_collision": "yes"}}, "self_collision"),
        (
            {
                "obstacles": [
                    {
                        "type": "sphere",
                        "center": [1, 1],
                        "radius": 0.1,
                        "trajectory": {"times": [1.0, 0.5], "positions": [[1, 1], [2, 2]]},
                    }
                ]
            },
            "trajectory times must increase",
        ),
        ({"collision": {}, "duration": 0.0}, "duration"),
    ],
)
def test_bad_obstacle_tables_are_refused_naming_the_key(tables: dict, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(planar_table(**tables))


def test_a_planar_arm_without_obstacles_needs_self_pairs_to_check() -> None:
    """``[collision]`` alone on a planar arm checks the links' self pairs (if asked)."""
    with pytest.raises(ScenarioError, match="needs obstacles or self-collision pairs"):
        scenario_from_dict(planar_table(collision={"margin": 0.02}))
    scenario = scenario_from_dict(planar_table(collision={"self_collision": True}))
    assert scenario.collision is not None
    assert scenario.collision.scene.n_pairs == 3  # links (1, 3), (1, 4), (2, 4)


def test_compare_adds_the_controller_ignoring_obstacles_at_each_order() -> None:
    runs = default_runs(get_builtin("planar4-obstacle"))
    predictive = [k for kind, k in runs if kind == "predictive"]
    assert [k for kind, k in runs if kind == IGNORING_OBSTACLES] == predictive == [1, 2]
    assert IGNORING_OBSTACLES not in {
        kind for kind, _ in default_runs(get_builtin("paper-planar4"))
    }


def test_clearance_metrics_equal_the_closed_form_over_every_sample() -> None:
    """A short run among the disc: ``clearance_min`` is the smallest segment-to-disc distance
    over the logged samples (closed form), with its pair and time; runs without obstacles have
    no such key."""
    scenario = get_builtin("planar4-obstacle")
    controller = scenario.make_controller(IGNORING_OBSTACLES, 2)
    result = simulate(controller, scenario.initial_state(2), 0.4, collision=scenario.collision)
    m = result.metrics
    expected = disc_clearance(scenario.robot, result.log.positions, [-1.6, 0.2], 0.1)
    assert m["clearance_min"] == pytest.approx(expected.min(), abs=1e-9)
    assert m["clearance_margin"] == 0.02
    assert m["clearance_time_s"] == pytest.approx(float(np.argmin(expected)) * 1e-3)
    assert m["clearance_pair"].endswith("– disc")
    plain = simulate(controller, scenario.initial_state(2), 0.05)
    assert "clearance_min" not in plain.metrics


@pytest.mark.slow
@pytest.mark.parametrize("order", [1, 2])
def test_planar4_obstacle_keeps_the_margin_and_the_ignoring_run_collides(order: int) -> None:
    """The built-in: every sample keeps 2 cm from the disc (closed form), the task within
    1e-4 m, every cycle nominal, no bound exceeded; the same controller without rows collides."""
    scenario = get_builtin("planar4-obstacle")
    result = simulate(
        scenario.make_controller("predictive", order),
        scenario.initial_state(order),
        collision=scenario.collision,
    )
    m = result.metrics
    clearance = disc_clearance(scenario.robot, result.log.positions, [-1.6, 0.2], 0.1)
    assert clearance.min() >= 0.02 - 1e-6  # measured 0.0200
    assert m["clearance_min"] == pytest.approx(clearance.min(), abs=1e-9)
    assert m["task_error_max"] < 1e-4
    assert (result.log.level == Level.NOMINAL).all()
    assert max(m["violation"].values()) < 1e-9
    ignoring = simulate(
        scenario.make_controller(IGNORING_OBSTACLES, order),
        scenario.initial_state(order),
        collision=scenario.collision,
    )
    assert ignoring.metrics["clearance_min"] < 0.0  # measured -0.037 m (k = 2)


@pytest.mark.slow
def test_a_disc_standing_on_the_path_makes_the_task_wait_then_it_completes() -> None:
    """``planar4-crossing`` (k = 2): the end effector waits before the disc (task scaling),
    keeps 2 cm from it where it is at every sample, and finishes the circle once it has gone,
    within every bound; without rows the arm runs through the disc."""
    scenario = get_builtin("planar4-crossing")
    avoidance = scenario.collision
    assert avoidance is not None
    result = simulate(
        scenario.make_controller("predictive", 2),
        scenario.initial_state(2),
        scenario.run_duration,
        collision=avoidance,
    )
    m = result.metrics
    log = result.log
    disc = avoidance.scene.obstacles[0]
    times = log.time[: len(log.positions)]
    clearance = [
        disc_clearance(scenario.robot, q[None], disc.placement(t)[1][:2], 0.1)[0]
        for q, t in zip(log.positions[::5], times[::5], strict=True)
    ]
    assert min(clearance) >= 0.02 - 1e-6
    assert m["levels"]["scaled"] > 100  # measured 950: the task waited
    assert m["time_scaling"]["min"] < 0.01  # it stood still
    assert m["task_progress"] == pytest.approx(1.0)  # and finished, 0.87 s late
    assert m["task_error_max"] < 1e-4
    assert max(m["violation"].values()) < 1e-9
    ignoring = simulate(
        scenario.make_controller(IGNORING_OBSTACLES, 2),
        scenario.initial_state(2),
        scenario.run_duration,
        collision=avoidance,
    )
    assert ignoring.metrics["clearance_min"] < 0.0


def crossing_disc_centre(t: float) -> np.ndarray:
    """``planar4-crossing``'s disc from its description: on the paper's circle (centre (0, 2),
    radius 1) 30° ahead of the start until 1.2 s, then 0.5 m radially outward by 1.5 s at a
    constant speed."""
    radial = np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])
    return np.array([0.0, 2.0]) + radial * (1.0 + 0.5 * np.clip((t - 1.2) / 0.3, 0.0, 1.0))


@pytest.mark.slow
def test_at_k1_the_task_waits_before_the_disc_by_task_scaling() -> None:
    """``planar4-crossing`` at k = 1: the k = 1 plan may leave the previous prediction by
    0.08 rad within the horizon, and the clock may lead the held end effector; the cycles that
    cannot wait start again from the measurement (predik.controllers.predictive). Every sample
    keeps 2 cm from the disc where it is, every cycle is nominal or scaled, the end effector
    stands at the margin while the disc is on the path and finishes the circle once it has gone.
    Without the restart 151 cycles relaxed the state bounds and the arm entered the disc."""
    scenario = get_builtin("planar4-crossing")
    result = simulate(
        scenario.make_controller("predictive", 1),
        scenario.initial_state(1),
        scenario.run_duration,
        collision=scenario.collision,
    )
    m, log = result.metrics, result.log
    times = log.time[: len(log.positions)]
    clearance = np.array(
        [
            disc_clearance(scenario.robot, q[None], crossing_disc_centre(t), 0.1)[0]
            for q, t in zip(log.positions, times, strict=True)
        ]
    )
    assert clearance.min() >= 0.02 - 1e-9  # measured 0.02 + 5e-10
    assert m["clearance_min"] == pytest.approx(clearance.min(), abs=1e-9)
    levels = m["levels"]
    assert levels["soft_state"] == levels["task_relaxed"] == levels["fault"] == 0
    assert levels["scaled"] > 500  # measured 947
    # While the disc stands on the path the end effector waits at the margin: its tip 0.17 m
    # (disc 0.1 + link 0.05 + margin 0.02) from the disc's centre, the task clock stopped.
    standing = (times > 0.6) & (times < 1.2)
    tips = np.array([scenario.robot.position(q) for q in log.positions[standing]])
    gap = np.linalg.norm(tips - crossing_disc_centre(0.0), axis=1)
    assert gap.min() >= 0.17 - 1e-9
    assert gap.max() < 0.1701  # measured 0.17 + 1.2e-5 … 4.0e-5 (the link, not its tip, nearest)
    clock = log.task_time[: len(log.positions)][standing]
    assert np.ptp(clock) < 1e-4  # measured 1.4e-5 s over 0.6 s, at σ = 0.375 s
    # The clock is set back only by first-order offsets and never before the last cycle's
    # (tests/test_restart.py): the rates stay in [0, 1], and the delay is the lost progress
    # Σ (1 - rate) T; the circle is finished, 0.87 s late.
    rates = log.time_scaling
    assert rates.min() >= 0.0  # measured 0 (691 samples)
    assert (rates <= 1.0).all()
    delay = float(np.sum(1.0 - rates) * log.sample_time)
    assert m["time_scaling"]["final_delay_s"] == pytest.approx(delay, abs=1e-9)
    assert 0.8 < delay < 1.0
    assert m["task_progress"] == pytest.approx(1.0)
    assert m["task_error_max"] < 1e-4  # measured 8.0e-5 (k = 1 drift, docs/design.md)
    # k = 1 bounds q and q̇ (the finite-difference q̈ is not bounded at k = 1).
    assert m["violation"]["position"] < 1e-9
    assert m["violation"]["velocity"] < 1e-9


def _wait_commands(input_weight: float | None) -> tuple[np.ndarray, dict[str, float]]:
    """``planar4-crossing`` at k = 1 (λ of the predictive cost replaced when given): the
    commands of cycles 600-1100, while the disc stands on the path, and the metrics."""
    from predik.costs.terms import paper_cost

    scenario = get_builtin("planar4-crossing")
    if input_weight is not None:
        predictive = replace(scenario.predictive, cost=paper_cost(input_weight))
        scenario = replace(scenario, predictive=predictive)
    result = simulate(
        scenario.make_controller("predictive", 1),
        scenario.initial_state(1),
        scenario.run_duration,
        collision=scenario.collision,
    )
    return result.log.command[600:1100], result.metrics


def _sign_flips(commands: np.ndarray) -> int:
    """Consecutive commands of a joint of opposite signs, the later one above 0.5 rad/s."""
    flips = np.sign(commands[1:]) != np.sign(commands[:-1])
    return int((flips & (np.abs(commands[1:]) > 0.5)).sum())


@pytest.mark.slow
def test_the_k1_wait_chatters_with_table1_lambda_and_not_with_a_larger_one() -> None:
    """docs/obstacles.md: with λ = 5e-3 the waiting joints flip between the velocity bounds
    (±4 rad/s for joints 2 and 4) almost every cycle; with λ = 0.05 they do not, and the disc
    is kept clear all the same."""
    paper, _ = _wait_commands(None)
    assert _sign_flips(paper) > 1000  # measured 1857 over 4 joints × 499 pairs
    assert np.abs(paper).max() == pytest.approx(4.0)  # the velocity bound
    larger, metrics = _wait_commands(0.05)
    assert _sign_flips(larger) == 0
    assert np.abs(larger).max() < 2.0  # measured 1.79 rad/s
    assert metrics["clearance_min"] >= 0.02 - 1e-9
    assert metrics["levels"]["soft_state"] == 0


def _placements() -> st.SearchStrategy[tuple[float, float, float]]:
    """A disc somewhere left of the arm's base, where the paper's run moves its links."""
    return st.tuples(st.floats(-2.0, -0.6), st.floats(-0.2, 1.6), st.floats(0.05, 0.15))


@pytest.mark.slow
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_placements())
def test_random_disc_placements_are_kept_clear_or_the_fallback_is_reported(
    placement: tuple[float, float, float],
) -> None:
    """For a random disc clear of the start: every sample keeps the margin (closed form), or
    the cycles before a closer sample are reported as fallbacks, never as nominal ones."""
    x, y, radius = placement
    base = get_builtin("planar4-obstacle")
    start = disc_clearance(base.robot, base.q0[None], [x, y], radius)[0]
    if start < 0.1:
        return  # the disc covers the start (or nearly): nothing to keep clear from
    scene = CollisionScene(
        PlanarLinks(base.robot, LINK_RADIUS), [Sphere([x, y], radius)], self_collision=False
    )
    scenario = replace(base, collision=CollisionAvoidance(scene, 0.02, pairs_per_instant=2))
    result = simulate(scenario.make_controller("predictive", 2), scenario.initial_state(2), 1.5)
    clearance = disc_clearance(base.robot, result.log.positions, [x, y], radius)
    closer = np.nonzero(clearance < 0.02 - 1e-6)[0]
    levels = result.log.level
    for i in closer:  # sample i follows cycle i - 1
        assert levels[i - 1] != Level.NOMINAL, (x, y, radius, i, clearance[i])


def _on_the_path() -> st.SearchStrategy[tuple[float, float]]:
    """A disc on the paper's circle 20-160° from the start, where the end effector passes
    within the first 1.5 s, of radius 0.05-0.12 m: the task must wait for good."""
    return st.tuples(st.floats(20.0, 160.0), st.floats(0.05, 0.12))


@pytest.mark.slow
@settings(
    max_examples=5, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(_on_the_path())
def test_a_disc_standing_on_the_path_is_waited_for_at_both_orders(
    placement: tuple[float, float],
) -> None:
    """The end effector waits before a fixed disc on its path, at both orders. A sample comes
    inside the margin only after cycles flagged as fallbacks, and by little: the soft-state
    rung slows the task rather than relax the rows. Measured (docs/obstacles.md): over 14
    random placements k = 2 kept 0.02 m or more at every sample, k = 1 had soft-state cycles in
    3, at worst 3.2 mm inside; this search found a disc 20° ahead (0.2 m from the start) where
    k = 2 has 99 soft-state cycles, 0.6 mm inside."""
    degrees, radius = placement
    base = get_builtin("planar4-obstacle")
    start = base.robot.position(base.q0) - np.array([0.0, 2.0])  # the circle: (0, 2), 1 m
    angle = np.arctan2(start[1], start[0]) + np.radians(degrees)
    centre = np.array([np.cos(angle), 2.0 + np.sin(angle)])
    scene = CollisionScene(
        PlanarLinks(base.robot, LINK_RADIUS), [Sphere(centre, radius)], self_collision=False
    )
    scenario = replace(base, collision=CollisionAvoidance(scene, 0.02, pairs_per_instant=2))
    for order in (2, 1):
        result = simulate(
            scenario.make_controller("predictive", order), scenario.initial_state(order), 1.5
        )
        clearance = disc_clearance(base.robot, result.log.positions, centre, radius)
        levels = result.log.level
        assert result.metrics["levels"]["scaled"] > 100  # the task waited (measured 336-1276)
        for i in np.nonzero(clearance < 0.02 - 1e-6)[0]:  # sample i follows cycle i - 1
            assert levels[i - 1] != Level.NOMINAL, (order, degrees, radius, i, clearance[i])
        assert clearance.min() > 0.02 - 5e-3, (order, degrees, radius, clearance.min())


def test_a_moving_obstacle_is_read_at_the_rows_instants() -> None:
    """The scene places a moving disc where its trajectory is at each row's time t + b_i."""
    path = Waypoints([0.0, 1.0], [[-2.0, 0.0], [-1.0, 0.0]])
    disc = Sphere([-2.0, 0.0], 0.1, motion=path)
    scene = CollisionScene(PlanarLinks(get_builtin("paper-planar4").robot), [disc], reach=np.inf)
    q = np.array([np.pi, 0.0, 0.0, 0.0])  # the arm along −x: link 1 from 0 to (−1, 0)
    found = scene.distances(np.tile(q, (3, 1)), np.array([0.0, 0.5, 1.0]), gradients=False)
    # link 1 ends at x = −1: the disc's centre is 1.0, 0.5 and 0 beyond it, minus radii
    np.testing.assert_allclose(found.distance[:, 0], [0.85, 0.35, -0.15], atol=1e-9)


@pytest.mark.slow
def test_skipping_clear_instants_gives_the_same_run_as_evaluating_every_instant() -> None:
    """The certificate that skips instants which cannot have come within reach is exact: the
    run equals, command for command, the run that asks the scene at every instant."""
    scenario = get_builtin("planar4-obstacle")
    assert scenario.collision is not None
    scene = scenario.collision.scene
    asked = []  # configurations the scene was asked about, per run
    original = type(scene).distances

    def counting(self, q, t=0.0, gradients=True):
        asked[-1] += len(np.atleast_2d(q))
        return original(self, q, t, gradients)

    runs = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(type(scene), "distances", counting)
        for skipping in (True, False):
            controller = scenario.make_controller("predictive", 2)
            if not skipping:
                for term in controller.builder.cycle_rows:
                    if hasattr(term, "_levers"):
                        term._levers = None  # no lever bounds: every instant asked every cycle
            asked.append(0)
            runs.append(simulate(controller, scenario.initial_state(2), 2.2))
    np.testing.assert_array_equal(runs[0].log.command, runs[1].log.command)
    assert asked[1] == 2200 * 10  # every control instant of every cycle
    assert asked[0] < 0.5 * asked[1]  # measured 0.20: most instants skipped


@pytest.mark.parametrize("name", ["planar4-obstacle", "panda-obstacle"])
def test_lever_bounds_bound_every_body_point_s_velocity_per_joint(name: str) -> None:
    """|∂p/∂q_l| ≤ R_bl for points on every body b (10 cm off its frame), at random
    configurations: the Jacobians by finite differences of the bodies' placements; a joint
    that does not move a body has R_bl = 0."""
    if name.startswith("panda"):
        pytest.importorskip("pinocchio")
    scenario = get_builtin(name)
    assert scenario.collision is not None
    bodies = scenario.collision.scene.bodies
    levers = bodies.lever_bounds()
    rng = np.random.default_rng(3)
    lo, hi = scenario.bounds.of(0)
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    local = rng.normal(size=(len(bodies.names), 3))
    local *= 0.1 / np.linalg.norm(local, axis=1, keepdims=True)  # points 10 cm off each frame
    for q in rng.uniform(lo, hi, size=(10, len(lo))):
        for joint in range(len(q)):
            step = np.zeros_like(q)
            step[joint] = 1e-6
            (R1, x1), (R2, x2) = bodies.placements(q), bodies.placements(q + step)
            p1 = np.einsum("bij,bj->bi", R1, local) + x1
            p2 = np.einsum("bij,bj->bi", R2, local) + x2
            speed = np.linalg.norm(p2 - p1, axis=1) / 1e-6
            assert (speed <= levers[:, joint] + 1e-6).all(), (name, joint, speed - levers[:, joint])
            assert (speed[levers[:, joint] == 0.0] < 1e-6).all()


def test_separations_are_lower_bounds_of_every_pair_s_distance() -> None:
    """The scene's ``separations`` never exceed the smallest distance over its pairs, nor
    the per-pair ``separation`` of its distances each pair's distance."""
    scenario = load_scenario(EXAMPLE)  # a disc, a wall, a moving ball
    assert scenario.collision is not None
    scene = replace(scenario.collision.scene, reach=np.inf)
    coal_scene = replace(scene, fast=False)
    configurations = np.random.default_rng(5).uniform(-1.5, 1.5, size=(30, 4))
    times = np.linspace(0.0, 3.0, 30)
    every = scene.distances(configurations, times, gradients=False).distance  # (m, P)
    exact = every.min(axis=1)
    assert (scene.separations(configurations, times) <= exact + 1e-12).all()
    assert (coal_scene.separations(configurations, times) <= exact + 1e-12).all()
    # Per pair, what the broad phase compares with the reach: a lower bound of each distance,
    # the distance itself on the fast path; beyond the reach exactly where the pair reads inf.
    for reach in (0.05, 0.3):
        for near in (replace(scene, reach=reach), replace(coal_scene, reach=reach)):
            found = near.distances(configurations, times)
            assert (found.separation <= every + 1e-12).all()
            assert (np.isinf(found.distance) == (found.separation > reach)).all()
        fast = replace(scene, reach=reach).distances(configurations, times).separation
        inside = np.isfinite(replace(scene, reach=reach).distances(configurations, times).distance)
        np.testing.assert_allclose(fast[inside], every[inside], atol=1e-12)


@pytest.mark.slow
@pytest.mark.robots
@pytest.mark.parametrize("order", [1, 2])
def test_panda_obstacle_keeps_the_margin_and_the_ignoring_run_collides(order: int) -> None:
    """The built-in: the forearm keeps 2 cm from the ball at every sample, measured on the
    bounding capsules the rows use and on coal's meshes (which the capsules contain), every
    cycle nominal, the pose tracked, no bound exceeded that the order can bound (the jerk is not
    bounded at k = 1); without rows the forearm enters the ball."""
    pytest.importorskip("pinocchio")
    from predik.collision.urdf import UrdfBodies

    scenario = get_builtin("panda-obstacle")
    avoidance = scenario.collision
    assert avoidance is not None
    result = simulate(
        scenario.make_controller("predictive", order),
        scenario.initial_state(order),
        collision=avoidance,
    )
    m = result.metrics
    assert m["clearance_min"] >= 0.02 - 1e-6  # measured 0.0200 (k = 1 and 2)
    assert m["clearance_pair"] == "panda_link5 – ball"
    meshes = CollisionScene(
        UrdfBodies(scenario.robot), avoidance.scene.obstacles, self_collision=False, reach=0.1
    )
    positions = result.log.positions[2500:3300:5]  # around the closest approach (2.86 s)
    assert meshes.distances(positions, 0.0, gradients=False).distance.min() >= m["clearance_min"]
    assert (result.log.level == Level.NOMINAL).all()
    assert m["task_error_max"] < 1e-4  # measured 7.9e-6 m (k = 1), 4.1e-9 m (k = 2)
    kept = [key for key in m["violation"] if not (order == 1 and key == "jerk")]
    assert max(m["violation"][key] for key in kept) < 1e-9
    ignoring = simulate(
        scenario.make_controller(IGNORING_OBSTACLES, order),
        scenario.initial_state(order),
        collision=avoidance,
    )
    assert ignoring.metrics["clearance_min"] < -0.01  # measured -0.0199 (k = 1), -0.0196 (k = 2)


# --- bad input found by hand (regressions) ------------------------------------------------


@pytest.mark.parametrize(
    ("collision", "message"),
    [
        ({"link_radius": [0.05, 0.05]}, "link_radius must be one number or a list of 4"),
        ({"link_radius": [[0.05, 0.05], [0.05, 0.05]]}, "link_radius must be one number"),
        ({"margin": 0.6, "reach": 0.5}, "margin 0.6 m must be smaller than the scene's reach"),
    ],
)
def test_bad_collision_tables_name_the_key(collision: dict, message: str) -> None:
    """A link radius per link of the wrong count was a NumPy broadcast error; a margin beyond
    the reach was accepted though pairs beyond the reach get no rows (never enforced)."""
    obstacles = [{"type": "sphere", "center": [-1.6, 0.2], "radius": 0.1}]
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(planar_table(obstacles=obstacles, collision=collision))


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Sphere("ab", 0.1), "center must be 2 or 3 finite numbers"),
        (lambda: Sphere([0.0, 0.0], "0.1"), "radius must be a positive number"),
        (lambda: Sphere([0.0, 0.0], True), "radius must be a positive number"),
        (lambda: Sphere([0.0, 0.0], [0.1, 0.2]), "radius must be a positive number"),
        (lambda: Waypoints("ab", [[0, 0], [1, 1]]), "trajectory times must hold numbers"),
        (lambda: Box([0, 0, 0], [1, 1, 1], np.diag([1.0, 1.0, -1.0])), "a reflection"),
        (lambda: Box([0, 0, 0], ["a", 1, 1]), "size must hold numbers"),
    ],
)
def test_bad_shapes_raise_input_errors(make, message: str) -> None:
    """Strings were a raw ValueError, "0.1" and True were read as radii, a reflection as a
    rotation (coal would place a mirrored box)."""
    from predik.exceptions import InvalidInputError

    with pytest.raises(InvalidInputError, match=message):
        make()


def test_clearance_of_a_diverged_run_is_nan_not_inf() -> None:
    """A NaN configuration read as beyond reach: its clearance was inf (clear), silently."""
    from predik.robots.planar import PlanarArm

    arm = PlanarArm([1.0, 1.0])
    avoidance = CollisionAvoidance(CollisionScene(PlanarLinks(arm, 0.05), [Sphere([0, 1.5], 0.1)]))
    found = avoidance.clearance(np.array([[0.0, 0.0], [np.nan, 0.0]]), np.array([0.0, 0.001]))
    assert np.isnan(found.distance)
    # the finite case against the closed form: the arm along x, the disc 1.5 m above link 1
    found = avoidance.clearance(np.zeros((1, 2)), np.zeros(1))
    assert found.distance == pytest.approx(1.5 - 0.05 - 0.1, abs=1e-12)


def test_urdf_obstacles_need_three_coordinates() -> None:
    """A 2-D centre on a URDF robot was read as z = 0 silently (a slip, not the plane)."""
    pytest.importorskip("pinocchio")
    from predik.sweep.bases import load_base

    data = load_base("panda-circle", None).data
    data = {
        **data,
        "obstacles": [{"type": "sphere", "center": [0.115, 0.288], "radius": 0.05}],
        "collision": {"self_collision": False},
    }
    with pytest.raises(ScenarioError, match=r"\[\[obstacles\]\] 1 center must have 3 coordinates"):
        scenario_from_dict(data)


@pytest.mark.robots
def test_an_empty_collision_table_checks_self_collision_and_a_floor_under_the_base_is_no_pair() -> (
    None
):
    """On the Panda, ``[collision]`` alone turns self-collision on; a floor at z = 0 under the
    base (fixed to the world, like the floor) is not reported: the run stays nominal."""
    pytest.importorskip("pinocchio")
    path = Path(__file__).parents[1] / "examples" / "scenarios" / "panda_circle.toml"
    tables = tomllib.loads(path.read_text(encoding="utf-8"))
    tables["robot"]["base_dir"] = str(path.parent)
    alone = scenario_from_dict({**tables, "collision": {}})
    assert alone.collision is not None
    assert alone.collision.scene.self_collision
    assert alone.collision.scene.n_pairs > 0
    floor = {"type": "plane", "normal": [0.0, 0.0, 1.0], "point": [0.0, 0.0, 0.0]}
    scenario = scenario_from_dict(
        {**tables, "obstacles": [floor], "collision": {"self_collision": False}}
    )
    result = simulate(
        scenario.make_controller("predictive", 2),
        scenario.initial_state(2),
        0.05,
        collision=scenario.collision,
    )
    assert (result.log.level == Level.NOMINAL).all()
    assert not result.metrics["clearance_pair"].startswith("panda_link0")


@pytest.mark.parametrize(
    ("fast", "kernel"),
    [(True, True), (True, False), (False, False)],
    ids=["compiled", "numpy", "coal"],
)
def test_distances_at_a_nan_configuration_or_time_are_nan(fast: bool, kernel: bool) -> None:
    """They read inf (beyond reach, clear); the finite configurations keep their numbers."""
    from predik.robots.planar import PlanarArm

    arm = PlanarArm([1.0, 1.0])
    scene = CollisionScene(
        PlanarLinks(arm, 0.05), [Sphere([0, 1.5], 0.1)], reach=2.0, fast=fast, compiled=kernel
    )
    q = np.array([[0.0, 0.0], [np.nan, 0.0], [0.0, 0.0]])
    found = scene.distances(q, np.array([0.0, 0.0, np.inf]))
    assert np.isnan(found.distance[1:]).all()
    assert np.isnan(found.gradient[1:]).all()
    assert np.isnan(found.separation[1:]).all()
    assert found.distance[0, 0] == pytest.approx(1.5 - 0.05 - 0.1, abs=1e-9)


def test_lever_bounds_of_the_wrong_shape_are_refused() -> None:
    """Bodies whose lever bounds are one number per joint (not per body and joint) would
    certify instants with the wrong levers, silently."""
    from predik.cycle.distance import DistanceRows
    from predik.exceptions import InvalidInputError
    from predik.robots.planar import PlanarArm

    class PerJoint(PlanarLinks):
        def lever_bounds(self) -> np.ndarray:
            return super().lever_bounds().max(axis=0)

    scene = CollisionScene(PerJoint(PlanarArm([1.0, 1.0]), 0.05), [Sphere([0, 1.5], 0.1)])
    with pytest.raises(InvalidInputError, match=r"one row per body .* \(2, 2\), got shape \(2,\)"):
        DistanceRows(scene, 0.02)
