"""Independent references shared by the tests of the core.

Nothing here calls predik's own numerics: the prediction matrices are rebuilt from the paper's
eqs. (9)-(23) with ``scipy.linalg.expm`` and by integrating the whole-arm state-space model
(12)-(14) with RK4 over fine substeps; the planar arm's forward kinematics is rewritten with an
explicit loop; the trapezoidal law is written from its definition.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.linalg import block_diag, expm


def chain_matrices(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ã, B̃, C̃ of one joint, eqs. (9)-(11)."""
    A = np.eye(k, k=1)
    B = np.zeros((k, 1))
    B[-1, 0] = 1.0
    C = np.zeros((1, k))
    C[0, 0] = 1.0
    return A, B, C


def arm_matrices(k: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Whole-arm A, B, C of eqs. (12)-(14), built with blkdiag (joint-major ξ, eq. 15)."""
    At, Bt, Ct = chain_matrices(k)
    return block_diag(*[At] * n), block_diag(*[Bt] * n), block_diag(*[Ct] * n)


def integral_expm_b(A: np.ndarray, B: np.ndarray, h: float) -> np.ndarray:
    """∫_0^h e^{Aγ} dγ B by the augmented-matrix trick: expm([[A, B], [0, 0]] h)[:nx, nx:]."""
    nx, nu = B.shape
    M = np.zeros((nx + nu, nx + nu))
    M[:nx, :nx] = A
    M[:nx, nx:] = B
    return expm(M * h)[:nx, nx:]


def expm_prediction(
    k: int,
    n: int,
    d: int,
    taus: np.ndarray,
    ends: np.ndarray,
    tail: str,
) -> tuple[np.ndarray, np.ndarray]:
    """L_d and F_d of (29) from (19)-(23) evaluated with expm, time-major rows and inputs.

    Step i holds on [b_{i-1}, b_i) (b_0 = 0). For d < k the predictions are continuous in τ;
    for d = k the input is read as a left limit, so at τ = b_i the step i is still "running"
    (the middle case of (19)/(23) is used for b_{i-1} < τ <= b_i). With the "hold" tail the
    last step never ends.
    """
    A, B, C = arm_matrices(k, n)
    Ad = np.linalg.matrix_power(A, d)
    c, p = ends.size, taus.size
    starts = np.concatenate(([0.0], ends[:-1]))
    L = np.zeros((n * p, n * k))
    F = np.zeros((n * p, n * c))
    full_steps = [integral_expm_b(A, B, hi - lo) for lo, hi in zip(starts, ends, strict=True)]
    for j, tau in enumerate(taus):
        L[j * n : (j + 1) * n] = C @ Ad @ expm(A * tau)
        for i in range(c):
            lo, hi = starts[i], ends[i]
            running = lo < tau <= hi or (tail == "hold" and i == c - 1 and tau > lo)
            if running:
                # Middle case of (19), (21), (23).
                if d == 0:
                    gamma = integral_expm_b(A, B, tau - lo)
                else:
                    gamma = np.linalg.matrix_power(A, d - 1) @ expm(A * (tau - lo)) @ B
            elif tau > hi:
                # First case: e^{A(τ-b_i)} ∫_0^{Δ_i} e^{Aγ}dγ B, times A^d.
                gamma = Ad @ expm(A * (tau - hi)) @ full_steps[i]
            else:
                continue
            F[j * n : (j + 1) * n, i * n : (i + 1) * n] = C @ gamma
    return L, F


def rk4_prediction(
    k: int,
    n: int,
    d: int,
    taus: np.ndarray,
    ends: np.ndarray,
    tail: str,
    substeps: int = 8,
) -> tuple[np.ndarray, np.ndarray]:
    """L_d and F_d by integrating ξ̇ = Aξ + Bu with RK4 over fine substeps.

    All nk + nc unit responses are integrated at once (columns of the state matrix). The
    substeps are aligned with every step end and prediction instant, so the input is constant
    on each substep. The output at τ_j is C A^d ξ(τ_j) for d < k, and the input applied just
    before τ_j (left limit) for d = k.
    """
    A, B, C = arm_matrices(k, n)
    c = ends.size
    starts = np.concatenate(([0.0], ends[:-1]))
    cols = n * k + n * c
    X = np.hstack((np.eye(n * k), np.zeros((n * k, n * c))))  # unit initial states, then inputs
    U_all = np.hstack((np.zeros((n * c, n * k)), np.eye(n * c)))  # (n c, cols)
    knots = np.unique(np.concatenate(([0.0], ends, taus)))
    out = {}
    Ad = np.linalg.matrix_power(A, d)

    def input_on(t_mid: float) -> np.ndarray:
        """Inputs (n, cols) on the interval containing t_mid."""
        step = np.flatnonzero((starts <= t_mid) & (t_mid < ends))
        if step.size == 0:
            if tail == "hold" and t_mid >= ends[-1]:
                step = np.array([c - 1])
            else:
                return np.zeros((n, cols))
        i = int(step[0])
        return U_all[i * n : (i + 1) * n]

    last_input = np.zeros((n, cols))
    for t_a, t_b in itertools.pairwise(knots):
        u = input_on(0.5 * (t_a + t_b))
        h = (t_b - t_a) / substeps
        drift = B @ u
        for _ in range(substeps):
            k1 = A @ X + drift
            k2 = A @ (X + 0.5 * h * k1) + drift
            k3 = A @ (X + 0.5 * h * k2) + drift
            k4 = A @ (X + h * k3) + drift
            X = X + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        last_input = u
        out[t_b] = C @ Ad @ X if d < k else last_input
    stacked = np.vstack([out[tau] for tau in taus])  # (n p, cols)
    return stacked[:, : n * k], stacked[:, n * k :]


def planar_fk(q: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """End-effector position of a planar arm written out link by link (one configuration)."""
    x = y = phi = 0.0
    for qi, li in zip(q, lengths, strict=True):
        phi += qi
        x += li * np.cos(phi)
        y += li * np.sin(phi)
    return np.array([x, y])


def trapezoidal_progress(t: np.ndarray, duration: float, ta: float) -> np.ndarray:
    """s(t) of a trapezoidal speed profile, from its definition (cruise rate 1/(T - ta))."""
    v = 1.0 / (duration - ta)
    a = v / ta
    t = np.clip(t, 0.0, duration)
    return np.piecewise(
        t,
        [t < ta, (t >= ta) & (t <= duration - ta), t > duration - ta],
        [
            lambda s: 0.5 * a * s**2,
            lambda s: 0.5 * a * ta**2 + v * (s - ta),
            lambda s: 1.0 - 0.5 * a * (duration - s) ** 2,
        ],
    )


@pytest.fixture
def rng() -> np.random.Generator:
    """Seeded random generator."""
    return np.random.default_rng(20240611)
