"""Test fixtures of tests/robust.

``random_stable``: seeded random stable state-space systems (python-control's ``rss`` draws
from numpy's global generator, which a test must not depend on).

``thesis_mq``: M_Q of thesis eq. (5.8) built state by state for the synthesis tests
(H-infinity, D-K iteration), independently of the library's own construction.

``lmi_upper_bound``: an independent reference for the D-scaled upper bound of mu, the LMI
(GEVP) form solved by cvxpy:

    beta^2 = min { gamma : exists X = blockdiag(X_i) > 0 with M^H X_l M <= gamma X_r }

(Packard & Doyle 1993, sec. 6; Boyd et al., "Linear Matrix Inequalities in System and Control
Theory", sec. 2.4). For a fixed gamma, the margin s(gamma) = max s subject to
gamma X_r - M^H X_l M >= s I, X_r >= I, trace X_r <= cap is increasing and changes sign at
beta^2 (X_r >= I keeps s(gamma) strictly negative below beta^2 and the trace cap keeps it
bounded); its root is found by Brent's method. Shares no code with robust.mu_upper.
"""

from __future__ import annotations

import warnings

import control
import cvxpy as cp
import numpy as np
import pytest
import scipy.optimize

import ilcdata
from robust.blocks import block_structure

_TRACE_CAP = 1e3


@pytest.fixture
def random_stable():
    """Factory (rng, n, p, q, dt=0.0, strictly_proper=False) -> stable StateSpace."""
    return _random_stable


def _random_stable(rng, n, p, q, dt=0.0, strictly_proper=False) -> control.StateSpace:
    A = rng.standard_normal((n, n))
    eig = np.linalg.eigvals(A)
    if dt:
        A = A * (0.9 / np.abs(eig).max())
    else:
        A = A - (eig.real.max() + 0.5 + rng.random()) * np.eye(n)
    B, C = rng.standard_normal((n, q)), rng.standard_normal((p, n))
    D = np.zeros((p, q)) if strictly_proper else rng.standard_normal((p, q))
    return control.ss(A, B, C, D, dt)


@pytest.fixture
def lmi_upper_bound():
    """The LMI reference as a function of (M, blk)."""
    return _lmi_upper_bound


def _lmi_upper_bound(M: np.ndarray, blk) -> float:
    """beta = sqrt(gamma_opt) for one complex matrix M and a blk structure."""
    structure = block_structure(blk)
    scale = np.linalg.norm(M, 2)
    problem, gamma = _margin_problem(M / scale, structure)

    def margin(g: float) -> float:
        gamma.value = g
        for tol in (1e-10, 1e-9, 1e-8):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    problem.solve(solver=cp.CLARABEL, tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol)
            except cp.SolverError:
                continue
            # Clarabel flags "inaccurate" when it stops short of the asked 1e-10; the margin's
            # sign, all the root finder uses, is still right away from the root.
            if problem.status in ("optimal", "optimal_inaccurate"):
                return float(problem.value)
        raise RuntimeError(f"cvxpy could not solve the LMI margin at gamma = {g}")

    root = scipy.optimize.brentq(margin, 0.0, 1.01, xtol=1e-13, rtol=1e-12)
    return float(np.sqrt(root) * scale)


def _margin_problem(M: np.ndarray, structure):
    p, q = M.shape
    gamma = cp.Parameter(nonneg=True)
    Xl, Xr = 0, 0
    for block, rs, cs in zip(structure.blocks, structure.row_slices, structure.col_slices):
        El, Er = np.zeros((p, block.cols)), np.zeros((q, block.rows))
        El[rs, :], Er[cs, :] = np.eye(block.cols), np.eye(block.rows)
        if block.repeated:
            X = cp.Variable((block.rows, block.rows), hermitian=True)
            Xl, Xr = Xl + El @ X @ El.T, Xr + Er @ X @ Er.T
        else:
            x = cp.Variable()
            Xl, Xr = Xl + x * (El @ El.T), Xr + x * (Er @ Er.T)
    s = cp.Variable()
    lmi = gamma * Xr - M.conj().T @ Xl @ M
    constraints = [0.5 * (lmi + lmi.H) >> s * np.eye(q), Xr >> np.eye(q), cp.real(cp.trace(Xr)) <= _TRACE_CAP * q]
    return cp.Problem(cp.Maximize(s), constraints), gamma


def thesis_mq_by_hand(plant="thesis-g2r", w1="thesis-w1", w2="thesis-w2"):
    """M_Q of thesis eq. (5.8) for a stable plant (N1 = Gn, N2 = 1, X = 0, Y = 1), built here
    state by state, independently of the library's own construction.

    Inputs [w1 (from Delta), w2 (performance), u (= Q's output)], outputs
    [z1 = W2 u, z2 = W1 (w2 - w1 - u), y = Gn (w2 - w1)].
    """
    G, W1, W2 = (control.ss(ilcdata.load_model(n)) for n in (plant, w1, w2))
    ng, n1, n2 = G.nstates, W1.nstates, W2.nstates
    n = ng + n1 + n2
    A = np.zeros((n, n))
    A[:ng, :ng], A[ng:ng + n1, ng:ng + n1], A[ng + n1:, ng + n1:] = G.A, W1.A, W2.A
    B = np.zeros((n, 3))
    B[:ng, [0]], B[:ng, [1]] = -G.B, G.B
    B[ng:ng + n1, [0]], B[ng:ng + n1, [1]], B[ng:ng + n1, [2]] = -W1.B, W1.B, -W1.B
    B[ng + n1:, [2]] = W2.B
    C = np.zeros((3, n))
    D = np.zeros((3, 3))
    C[0, ng + n1:], D[0, 2] = W2.C[0], W2.D[0, 0]
    C[1, ng:ng + n1], D[1] = W1.C[0], W1.D[0, 0] * np.array([-1.0, 1.0, -1.0])
    C[2, :ng], D[2, :2] = G.C[0], G.D[0, 0] * np.array([-1.0, 1.0])
    return control.ss(A, B, C, D)


@pytest.fixture(scope="session")
def thesis_mq():
    return thesis_mq_by_hand()


def distillation_by_hand():
    """Skogestad & Postlethwaite (2005), sec. 8.12.4: the distillation column (8.143) with
    input uncertainty w_I = (s + 0.2)/(0.5 s + 1) and performance weight
    w_P = (s/2 + 0.05)/(s + 1e-6) (the integrator moved to -1e-6, as in the book's scripts).

    Inputs [d_I (2, from Delta_I), w (2, reference/disturbance), u (2)], outputs
    [w_I u (2), w_P (G (u + d_I) + w) (2), -(G (u + d_I) + w) (2)], so N = F_l(P, K) is
    closed by Delta = diag(delta_1, delta_2, Delta_P (2x2)): blocks [[1,1],[1,1],[2,2]].
    """
    G0 = np.array([[87.8, -86.4], [108.2, -109.6]])
    # G = G0 / (75 s + 1) per output: x_g' = (-x_g + G0 (u + d_I)) / 75, G (u + d_I) = x_g.
    # w_P = 0.5 + (0.05 - 0.5e-6)/(s + 1e-6); w_I = 2 - 3.6/(s + 2).
    A = np.zeros((6, 6))
    B = np.zeros((6, 6))
    C = np.zeros((6, 6))
    D = np.zeros((6, 6))
    kp = 0.05 - 0.5e-6
    for i in range(2):
        g, p, q = i, 2 + i, 4 + i           # states: G output i, w_P channel i, w_I channel i
        A[g, g] = -1 / 75
        B[g, 0:2] = G0[i] / 75
        B[g, 4:6] = G0[i] / 75
        A[p, p], A[p, g], B[p, 2 + i] = -1e-6, 1.0, 1.0      # integrates e_i = x_g,i + w_i
        A[q, q], B[q, 4 + i] = -2.0, 1.0                      # filters u_i
        C[i, q], D[i, 4 + i] = -3.6, 2.0                      # z_I = w_I u
        C[2 + i, p], C[2 + i, g], D[2 + i, 2 + i] = kp, 0.5, 0.5   # z_P = w_P e
        C[4 + i, g], D[4 + i, 2 + i] = -1.0, -1.0             # y = -e
    return control.ss(A, B, C, D)


@pytest.fixture(scope="session")
def distillation():
    return distillation_by_hand()
