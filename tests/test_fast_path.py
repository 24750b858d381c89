"""The optimised cycle against a plain rebuild of the same QP, solved by a cold DAQP.

The reference QP of each cycle is written here from its definition: the task rows (33) from
J(q̂) and the model's velocity matrices at the control instants, the bound rows (36) from L_d,
F_d at the prediction instants (soft after the control horizon, duplicates dropped), the box
on u, and the cost from its H, N, g0. It is solved in DAQP's plain form (H passed, no LDP
transformation of ours, no warm start). The controller's plan must agree to 1e-9.
"""

from __future__ import annotations

from dataclasses import replace

import daqp
import numpy as np
import pytest

from predik.controllers.base import Level
from predik.controllers.predictive import PredictiveController
from predik.scenarios.builtin import get_builtin
from predik.simulation.plant import IntegratorPlant


def reference_qp(
    ctrl: PredictiveController, state: np.ndarray, u_prev: np.ndarray, q_lin: np.ndarray, t: float
) -> tuple[np.ndarray, ...]:
    model, bounds, task = ctrl.model, ctrl.bounds, ctrl.task
    k, n, grid = model.order, model.n_joints, model.grid
    c, ends, K = grid.n_control, grid.control_ends, ctrl.config.clik_gain
    xi0 = state.ravel()
    z = np.concatenate((xi0, u_prev))
    cost = ctrl.config.cost.build(model, bounds)
    H, g = cost.H, cost.g0 + cost.N @ z
    # Task rows (33): J_i (velocity at b_i) = ẋ_ref(t + b_i).
    L1c, F1c = model.at(ends, 1)
    error = task.error(state[:, 0], t)
    rows_eq, rhs_eq = [], []
    for i in range(c):
        J = task.jacobian(q_lin[i])
        rows_eq.append(np.kron(F1c[i : i + 1], J))
        free = L1c[i] @ state.T  # velocity of every joint at b_i without input
        rhs_eq.append(
            task.desired_velocity(t + ends[i]) + K * np.exp(-K * ends[i]) * error - J @ free
        )
    A_eq, b_eq = np.vstack(rows_eq), np.concatenate(rhs_eq)
    # Bound rows (36) at every prediction instant, for q ... q^(k-1).
    G, lo, hi, soft = [], [], [], []
    late = np.repeat(grid.prediction_times > ends[-1] * (1 + 1e-12), n)
    for d in range(k):
        shift = model.L(d) @ xi0
        low, high = bounds.of(d)
        G.append(model.F(d))
        lo.append(np.tile(low, grid.n_prediction) - shift)
        hi.append(np.tile(high, grid.n_prediction) - shift)
        soft.append(late)
    G, lo, hi, soft = np.vstack(G), np.concatenate(lo), np.concatenate(hi), np.concatenate(soft)
    bounded = np.isfinite(lo) | np.isfinite(hi)
    key = np.round(np.column_stack((G, lo, hi)), 9)
    keep = np.zeros(G.shape[0], bool)
    seen: set[bytes] = set()
    for r in np.flatnonzero(bounded):  # first of identical rows kept (hard before soft)
        if key[r].tobytes() not in seen:
            seen.add(key[r].tobytes())
            keep[r] = True
    G, lo, hi, soft = G[keep], lo[keep], hi[keep], soft[keep]
    lb, ub = (np.tile(v, c) for v in bounds.of(k))
    return H, g, A_eq, b_eq, G, lo, hi, soft, lb, ub


def solve_reference(qp: tuple[np.ndarray, ...]) -> tuple[np.ndarray, int]:
    H, g, A_eq, b_eq, G, lo, hi, soft, lb, ub = qp
    A = np.vstack((A_eq, G))
    nv = H.shape[0]
    big = 1e30
    bupper = np.clip(np.concatenate((ub, b_eq, hi)), -big, big)
    blower = np.clip(np.concatenate((lb, b_eq, lo)), -big, big)
    sense = np.zeros(bupper.size, dtype=np.int32)
    sense[nv : nv + b_eq.size] = 5
    sense[nv + b_eq.size :][soft] = 8
    model = daqp.Model()
    model.settings = {"w_soft": 10.0, "rho_soft": 1e-3}
    model.setup(H, g, A, bupper, blower, sense)
    x, _, exitflag, _ = model.solve()
    return np.asarray(x), int(exitflag)


@pytest.mark.slow
@pytest.mark.parametrize(("order", "cycles"), [(1, 300), (2, 300), (3, 200)])
def test_optimised_cycle_matches_plain_rebuild(order: int, cycles: int) -> None:
    scenario = get_builtin("paper-planar4")
    config = replace(scenario.predictive, order=order, task_scaling=False)
    ctrl = PredictiveController(scenario.task, scenario.bounds, config)
    n, T = scenario.bounds.n_joints, scenario.sample_time
    plant = IntegratorPlant(order, n, T)
    xi = scenario.initial_state(order)
    ctrl.reset(xi)
    state = xi.reshape(n, order)
    q_lin = np.tile(scenario.q0, (ctrl.model.grid.n_control, 1))
    u_prev = np.zeros(n)
    L0s, F0s = ctrl.model.at(ctrl.model.grid.control_ends + T, 0)
    compared, worst, scale = 0, 0.0, 1.0
    for i in range(cycles):
        t = i * T
        u_ref, flag = solve_reference(reference_qp(ctrl, state, u_prev, q_lin, t))
        result = ctrl.step(xi, t)
        if result.level in (Level.NOMINAL, Level.SOFT_TAIL):
            assert flag in (1, 2)
            worst = max(worst, float(np.abs(ctrl.plan.ravel() - u_ref).max()))
            scale = max(scale, float(np.abs(u_ref).max()))
            compared += 1
        plan = ctrl.plan.copy()
        q_lin = L0s @ state.T + F0s @ plan
        u_prev = result.command
        xi = plant.advance(xi, result.command)
        state = xi.reshape(n, order)
    assert compared == cycles
    # 1e-9 relative to the largest input of the run (rad/s, rad/s², rad/s³ for k = 1, 2, 3).
    assert worst <= 1e-9 * scale, (worst, scale)
