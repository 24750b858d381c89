"""The local QPs (3)-(4) with one-step distance rows, on planar4-obstacle.

The rows against the scene's distances and finite differences, the braking rate a_n against
its definition, the in-place workspace against build(), and the closed-loop runs at k = 1 and
k = 2 with what they keep of the margin (and at what price).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from predik.controllers.base import Level
from predik.controllers.local import (
    LocalQPConfig,
    LocalQPController,
    null_space_deceleration,
)
from predik.exceptions import InvalidInputError, ScenarioError
from predik.scenarios import get_builtin
from predik.simulation import IntegratorPlant, simulate

T = 1e-3
MARGIN = 0.02


@pytest.fixture(scope="module")
def scenario():
    return get_builtin("planar4-obstacle")


def clearance(scenario, log) -> float:
    return scenario.collision.clearance(log.positions, log.time[: len(log.positions)]).distance


def states_near_the_disc(scenario, order: int, count: int, seed: int) -> list[np.ndarray]:
    """Random states ξ (n, k) within the bounds with link 2 within the scene's reach."""
    rng = np.random.default_rng(seed)
    lo, hi = scenario.bounds.of(0)
    scene = scenario.collision.scene
    states: list[np.ndarray] = []
    while len(states) < count:
        q = rng.uniform(lo, hi)
        if np.isfinite(scene.distances(q, 0.0).distance).sum() >= 1:
            qd = rng.uniform(-2.0, 2.0, size=4)
            states.append(np.stack((q, qd), axis=1)[:, :order])
    return states


def test_configuration_is_validated(scenario):
    with pytest.raises(InvalidInputError, match=r"distance_rows = 2 needs obstacles"):
        LocalQPConfig(distance_rows=2)
    with pytest.raises(InvalidInputError, match=r"distance_rows must be a positive integer"):
        LocalQPConfig(collision=scenario.collision, distance_rows=0)
    with pytest.raises(InvalidInputError, match=r"collision must be a CollisionAvoidance"):
        LocalQPConfig(collision="disc")  # type: ignore[arg-type]
    # Default: the avoidance's pairs per instant; at most the scene's pairs (4 links, 1 disc).
    assert LocalQPConfig(collision=scenario.collision).distance_pairs == 2
    assert LocalQPConfig(collision=scenario.collision, distance_rows=9).distance_pairs == 4
    assert LocalQPConfig().distance_pairs == 0


def test_the_factory_passes_the_scenarios_obstacles(scenario):
    """make_local_qp: the scenario's collision; without obstacles the QP of before."""
    for order, rows in ((1, 2), (2, 4)):
        controller = scenario.make_controller("local-qp", order)
        assert controller.config.collision is scenario.collision
        size = controller.qp_size()
        assert size["inequalities"] == rows + (4 if order == 1 else 8)
    plain = get_builtin("paper-planar4").make_controller("local-qp", 2)
    assert plain.config.collision is None
    assert plain.qp_size() == {"variables": 4, "equalities": 2, "inequalities": 8}
    # distance_rows from [options.local-qp]; the collision itself is the scenario's, not an option.
    more = replace(scenario, options={"local-qp": {"distance_rows": 3}})
    assert more.make_controller("local-qp", 1).qp_size()["inequalities"] == 3 + 4
    bad = replace(scenario, options={"local-qp": {"collision": None}})
    with pytest.raises(ScenarioError, match="unknown option 'collision'"):
        bad.make_controller("local-qp", 1)


@pytest.mark.parametrize(("order", "rate_limit"), [(1, False), (1, True), (2, False)])
def test_rows_are_the_linearised_distance_one_sample_ahead(scenario, order, rate_limit):
    """Row by row: D u − lower is the linearised d(q(t + T)) − margin (position rows, scaled
    by T at k = 1 or T²/2 at k = 2) and ∇dᵀ q̇(t + T) + √(2 a_n (d − margin)⁺) (braking rows
    of k = 2, scaled by T, and of k = 1 with the rate limit), for the nearest pairs, with ∇d
    checked by finite differences of the scene's distances."""
    limited = replace(scenario, options={"local-qp": {"rate_limit": rate_limit}})
    controller = limited.make_controller("local-qp", order)
    braking = order == 2 or rate_limit
    scene = scenario.collision.scene
    rng = np.random.default_rng(7)
    for state in states_near_the_disc(scenario, order, 20, seed=order + rate_limit):
        t = float(rng.uniform(0.0, 3.0))
        q = state[:, 0]
        D, lower = controller.distance_rows(state, t)
        assert D.shape == ((4 if braking else 2), 4)
        found = scene.distances(q, t + T)
        nearest = np.argsort(found.distance, kind="stable")[:2]
        u = rng.normal(scale=50.0, size=4)
        J = scenario.task.jacobian(q)
        for row, pair in enumerate(nearest):
            d = found.distance[pair]
            if not np.isfinite(d):  # beyond the reach: unbounded rows
                for r in range(row, D.shape[0], 2):
                    assert lower[r] == -np.inf
                    assert not D[r].any()
                continue
            gradient = D[row]
            # ∇d against central differences of the scene's distance.
            direction = rng.normal(size=4)
            eps = 1e-6
            ahead = scene.distances(q + eps * direction, t + T).distance[pair]
            behind = scene.distances(q - eps * direction, t + T).distance[pair]
            assert gradient @ direction == pytest.approx((ahead - behind) / (2 * eps), abs=1e-6)
            if order == 1:
                predicted = d + gradient @ (T * u) - MARGIN
                assert T * (D[row] @ u - lower[row]) == pytest.approx(predicted, abs=1e-12)
                next_velocity, scale = u, 1.0  # the rate of d over the next sample
            else:
                qd = state[:, 1]
                predicted = d + gradient @ (T * qd + 0.5 * T**2 * u) - MARGIN
                residual = 0.5 * T**2 * (D[row] @ u - lower[row])
                assert residual == pytest.approx(predicted, abs=1e-12)
                next_velocity, scale = qd + T * u, T
            if not braking:
                continue
            a_n = null_space_deceleration(gradient[None], J, *scenario.bounds.of(2))[0]
            rate = gradient @ next_velocity + np.sqrt(2 * a_n * max(d - MARGIN, 0.0))
            np.testing.assert_array_equal(D[row + 2], gradient)
            assert scale * (D[row + 2] @ u - lower[row + 2]) == pytest.approx(rate, abs=1e-9)


def test_braking_rate_is_the_null_space_acceleration_within_the_box():
    """a_n = ∇dᵀ q̈ for the q̈ = α v of the definition: J q̈ = 0, q̈ in the box with one joint
    on its bound, v = (I − J⁺J)∇d; checked by scipy's LP over the direction's step."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(3)
    a_lo, a_hi = -rng.uniform(50.0, 150.0, 4), rng.uniform(50.0, 150.0, 4)
    for _ in range(20):
        J = rng.normal(size=(2, 4))
        gradient = rng.normal(size=(1, 4))
        a_n = null_space_deceleration(gradient, J, a_lo, a_hi)[0]
        v = gradient[0] - np.linalg.pinv(J) @ (J @ gradient[0])
        np.testing.assert_allclose(J @ v, 0.0, atol=1e-12)
        # The largest step α ≥ 0 with a_lo ≤ α v ≤ a_hi, by an LP (maximise α).
        bounds_rows = np.concatenate((v[:, None], -v[:, None]))
        lp = linprog(-1.0, A_ub=bounds_rows, b_ub=np.concatenate((a_hi, -a_lo)), bounds=(0, None))
        assert lp.status == 0
        assert a_n == pytest.approx(lp.x[0] * gradient[0] @ v, rel=1e-9)
    # A gradient in J's row space cannot be moved by the null space: no braking rate.
    J = rng.normal(size=(2, 4))
    assert null_space_deceleration(J[:1], J, a_lo, a_hi)[0] == pytest.approx(0.0, abs=1e-9)
    # An unbounded joint that moves the pair: an infinite rate (no braking row).
    unbounded = np.array([-np.inf, -100.0, -100.0, -100.0])
    g = np.array([[1.0, 0.0, 0.0, 0.0]])
    assert null_space_deceleration(g, np.zeros((1, 4)), unbounded, -unbounded)[0] == np.inf


@pytest.mark.slow
@pytest.mark.parametrize(("order", "rate_limit"), [(1, False), (1, True), (2, False)])
def test_the_workspace_writes_the_qp_of_build_with_obstacles(scenario, order, rate_limit):
    """Cycle by cycle over the whole run, the same state to both: the QP written in place is
    build()'s, the distance rows to 1e-12 (measured: bit for bit), the rest as far as the
    task row's own rounding allows (the fused kinematics differ from J and e by an ulp)."""
    limited = replace(scenario, options={"local-qp": {"rate_limit": rate_limit}})
    fast = limited.make_controller("local-qp", order)
    plain = LocalQPController(scenario.task, scenario.bounds, replace(fast.config, workspace=False))
    xi = scenario.initial_state(order)
    fast.reset(xi)
    plain.reset(xi)
    plant = IntegratorPlant(order, 4, T)
    rows = slice(2, 2 + (4 if order == 2 or rate_limit else 2))  # after the m = 2 task rows
    active = 0
    for i in range(3000):
        expected = plain.build(xi.reshape(4, order), i * T)
        results = [controller.step(xi, i * T) for controller in (fast, plain)]
        got = fast.problem
        assert got is fast.workspace.problem
        np.testing.assert_allclose(got.A[rows], expected.A[rows], rtol=1e-12, atol=0)
        np.testing.assert_allclose(got.lower[rows], expected.lower[rows], rtol=1e-12, atol=0)
        np.testing.assert_array_equal(got.upper[rows], np.inf)
        for name in ("H", "g", "A", "lower", "upper", "lb", "ub"):
            np.testing.assert_allclose(
                getattr(got, name), getattr(expected, name), rtol=1e-12, atol=1e-12
            )
        assert results[0].level == results[1].level
        active += np.isfinite(got.lower[rows]).any()
        xi = plant.advance(xi, results[1].command)
    assert active > 100  # the disc was within reach for a good part of the run


@pytest.mark.slow
def test_velocity_level_keeps_the_margin(scenario):
    """k = 1 with the rows: link 2 stays 2 cm from the disc (measured 0.0199999903 m: the
    linearisation's error) with the task tracked and no bound exceeded, where it ran 1.26 cm
    into the disc without them."""
    result = simulate(scenario.make_controller("local-qp", 1), scenario.initial_state(1))
    m = result.metrics
    assert clearance(scenario, result.log) >= MARGIN - 1e-7
    assert m["task_error_max"] < 5e-5  # measured 4.19e-5 m (4.38e-5 m without obstacles)
    assert m["violation"]["position"] == 0.0
    assert m["violation"]["velocity"] == 0.0
    assert m["fallback_cycles"] == 0
    ignoring = replace(scenario, collision=None)
    run = simulate(ignoring.make_controller("local-qp", 1), ignoring.initial_state(1))
    assert clearance(scenario, run.log) < -0.01  # measured -0.0126 m: a collision


@pytest.mark.slow
def test_velocity_level_with_the_rate_limit_brakes_before_the_disc(scenario):
    """k = 1 with the rate limit (the braking rows): link 2 stops 0.035 mm inside the margin
    (measured 0.0199654 m) in 9 soft-state cycles, 8 of them at the joints as without
    obstacles (the soft cycles exceed q̈ by 78 rad/s², 75 without obstacles); without the
    braking rows it came to 0.0190 m in 17 soft-state cycles exceeding q̈ by 157 rad/s²."""
    limited = replace(scenario, options={"local-qp": {"rate_limit": True}})
    result = simulate(limited.make_controller("local-qp", 1), limited.initial_state(1))
    m = result.metrics
    assert MARGIN - 1e-4 < clearance(scenario, result.log) < MARGIN  # measured 0.0199654 m
    assert m["task_error_max"] < 5e-5  # measured 4.19e-5 m
    assert m["violation"]["velocity"] == 0.0
    assert m["violation"]["acceleration"] < 100.0  # measured 78 rad/s², in soft cycles only
    assert 0 < m["levels"]["soft_state"] == m["fallback_cycles"] <= 12  # measured 9


@pytest.mark.slow
def test_acceleration_level_clears_the_disc_but_not_the_whole_margin(scenario):
    """k = 2 with the rows: no collision, but one sample ahead does not quite keep the margin:
    link 2 comes to 1.98 cm (measured 0.019823 m) in 5 soft-state cycles at t = 1.62 s, and
    the detour costs the joint limits 76 more soft-state cycles later (40 without obstacles),
    in which the velocity bound is exceeded by 0.50 rad/s and the position bound by 9.3 mrad
    (0 and 1.0 mrad without obstacles). The acceleration box stays hard: |q̈| <= 100 rad/s²,
    reached in 84 cycles. Without the rows link 2 runs 2.7 cm into the disc."""
    result = simulate(scenario.make_controller("local-qp", 2), scenario.initial_state(2))
    m, log = result.metrics, result.log
    distance = clearance(scenario, log)
    assert 0.019 < distance < MARGIN  # measured 0.019823 m
    assert m["task_error_max"] < 5e-5  # measured 2.60e-5 m
    assert m["violation"]["acceleration"] == 0.0
    assert np.abs(log.command).max() <= 100.0
    assert m["violation"]["velocity"] < 1.0  # measured 0.498 rad/s
    assert m["violation"]["position"] < 0.02  # measured 9.3e-3 rad
    assert m["levels"]["task_relaxed"] == m["levels"]["fault"] == 0
    assert 0 < m["levels"]["soft_state"] == m["fallback_cycles"] < 150  # measured 81
    # Every soft cycle near the disc is one of the distance rows' (the others are at the
    # joint limits, link 2 at least 9 cm from the disc).
    t = log.time[: len(log.positions)]
    near = scenario.collision.scene.distances(log.positions, t, gradients=False).distance
    soft = np.flatnonzero(log.level > Level.NOMINAL)
    assert ((near.min(axis=1)[soft] < 0.03).sum()) == 5  # measured: t = 1.621-1.625 s
    ignoring = replace(scenario, collision=None)
    run = simulate(ignoring.make_controller("local-qp", 2), ignoring.initial_state(2))
    assert clearance(scenario, run.log) < -0.02  # measured -0.0271 m
