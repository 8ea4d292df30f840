"""Levenberg-Marquardt refinement of the D-fit, compiled in one piece.

The D-fit (:mod:`robust.dfit`) refines each start of its weighted log-magnitude least-squares
problem by a damped Gauss-Newton method (Levenberg 1944; Marquardt 1963) in the form of
Moré (1978): the variables scaled by the column norms of the Jacobian (nondecreasing over
the iterations), the step of the damped problem

    min_p ||r + J_s p||^2 + lambda ||p||^2

solved through a QR factorization of the scaled Jacobian ``J_s`` and of ``[R; sqrt(lambda) I]``
(as MINPACK's ``lmpar``/``qrsolv`` do, never forming ``J^T J``), and ``lambda`` updated by the
ratio of actual to predicted reduction (Nielsen 1999: ``lambda *= max(1/3, 1 - (2 rho - 1)^3)``
after a success, doubling factors after a failure). The tests for stopping are scipy's
``least_squares`` ones (relative reduction below ``ftol`` with ratio > 1/4, relative step
below ``xtol``), with MINPACK's scale-free gradient test (the cosine between the residual and
any Jacobian column below ``gtol``) and a budget of residual evaluations. One safeguard of our
own: a step longer than ``max_step`` in any coordinate is shortened to it (the model's
reduction recomputed along the shorter step), and no convergence is concluded from a shortened
step. A coordinate near its box's edge (``tanh`` saturated: a start on a damping bound) has a
Jacobian column near zero, so its scaled step is enormous; unshortened, such a step ended the
refinement through the ``xtol`` test far from the minimum.

Why a kernel of our own: scipy's ``trf`` spends most of its time in Python overhead and an
SVD per iteration on problems of ~20 parameters, and MINPACK's ``lmder`` is fast but not
reproducible across processes (see :meth:`robust.dfit._Problem.refine`). This loop --
residual, Jacobian, QR, damped step, acceptance -- is plain arithmetic in one numba function,
with every buffer written before it is read and no BLAS or LAPACK call, so the same input
gives the same bits in every process.

The residual is that of :meth:`robust.dfit._Problem.evaluate`:
``sqrt(w_i) (ln|d(j w_i)| - ln m_i)`` with, on s = j w, a quadratic's
``ln|.| = ln(a^2 + b^2) / 2``, ``a = w_n^2 - w^2``, ``b = 2 zeta w_n w``, and the parameters
``theta = mid + half tanh(phi)`` of the box-free coordinates ``phi`` (``theta = phi`` where
``free``).
"""

from __future__ import annotations

import math

import numpy as np

from ilcbase.compiled import jit as _jit





@_jit
def _parameters(phi, free, mid, half, theta, slope):
    """theta of the box-free coordinates and d theta / d phi, into ``theta`` and ``slope``."""
    for j in range(phi.size):
        if free[j]:
            theta[j] = phi[j]
            slope[j] = 1.0
        else:
            t = math.tanh(phi[j])
            theta[j] = mid[j] + half[j] * t
            slope[j] = half[j] * (1.0 - t * t)


@_jit
def _squares(theta, npairs):
    """w_n^2 and 4 zeta^2 w_n^2 of each quadratic (b^2 = the latter times w^2)."""
    wn2, b2w = np.empty(2 * npairs), np.empty(2 * npairs)
    for k in range(2 * npairs):
        wn2[k] = math.exp(2.0 * theta[1 + 2 * k])
        b2w[k] = 4.0 * math.exp(2.0 * theta[2 + 2 * k]) * wn2[k]
    return wn2, b2w


@_jit
def _residual(theta, w2, target, sqrt_w, npairs, odd, res):
    """Weighted log-magnitude residual into ``res``; returns half its squared norm."""
    n = theta.size
    wn2, b2w = _squares(theta, npairs)
    rz, rp = (math.exp(2.0 * theta[n - 2]), math.exp(2.0 * theta[n - 1])) if odd else (0.0, 0.0)
    cost = 0.0
    for i in range(w2.size):
        value = theta[0]
        for k in range(2 * npairs):
            sign = 1.0 - 2.0 * (k % 2)
            a = wn2[k] - w2[i]
            value += sign * 0.5 * math.log(a * a + b2w[k] * w2[i])
        if odd:
            value += 0.5 * (math.log(w2[i] + rz) - math.log(w2[i] + rp))
        res[i] = sqrt_w[i] * (value - target[i])
        cost += res[i] * res[i]
    return 0.5 * cost


@_jit
def _jacobian(theta, slope, w2, sqrt_w, npairs, odd, jac):
    """d res / d phi into ``jac``: d ln|quadratic| / d ln w_n = (2 a w_n^2 + b^2) / Q,
    d / d ln zeta = b^2 / Q (+ for zeros, - for poles), d ln|s + r| / d ln r = r^2 / (w^2 + r^2)."""
    n = theta.size
    wn2, b2w = _squares(theta, npairs)
    rz, rp = (math.exp(2.0 * theta[n - 2]), math.exp(2.0 * theta[n - 1])) if odd else (0.0, 0.0)
    for i in range(w2.size):
        jac[i, 0] = sqrt_w[i] * slope[0]
        for k in range(2 * npairs):
            sign = 1.0 - 2.0 * (k % 2)
            a = wn2[k] - w2[i]
            b2 = b2w[k] * w2[i]
            scaled = sqrt_w[i] * sign / (a * a + b2)
            jac[i, 1 + 2 * k] = scaled * (2.0 * a * wn2[k] + b2) * slope[1 + 2 * k]
            jac[i, 2 + 2 * k] = scaled * b2 * slope[2 + 2 * k]
        if odd:
            jac[i, n - 2] = sqrt_w[i] * rz / (w2[i] + rz) * slope[n - 2]
            jac[i, n - 1] = -sqrt_w[i] * rp / (w2[i] + rp) * slope[n - 1]


@_jit
def _householder(A, b):
    """Householder QR in place: the top square of ``A`` becomes R, ``b`` becomes Q^T b."""
    rows, n = A.shape
    for j in range(n):
        norm2 = 0.0
        for i in range(j, rows):
            norm2 += A[i, j] * A[i, j]
        if norm2 == 0.0:
            continue
        alpha = -math.sqrt(norm2) if A[j, j] > 0.0 else math.sqrt(norm2)
        v0 = A[j, j] - alpha
        vnorm2 = norm2 - A[j, j] * A[j, j] + v0 * v0     # ||A[j:, j] - alpha e_1||^2
        A[j, j] = v0                                      # the reflector's vector, in place
        for c in range(j + 1, n):
            dot = 0.0
            for i in range(j, rows):
                dot += A[i, j] * A[i, c]
            f = 2.0 * dot / vnorm2
            for i in range(j, rows):
                A[i, c] -= f * A[i, j]
        dot = 0.0
        for i in range(j, rows):
            dot += A[i, j] * b[i]
        f = 2.0 * dot / vnorm2
        for i in range(j, rows):
            b[i] -= f * A[i, j]
        A[j, j] = alpha
        for i in range(j + 1, rows):
            A[i, j] = 0.0


@_jit
def _damped_step(R, qtr, lam, aug, rhs, step):
    """The p minimizing ||R p + qtr[:n]||^2 + lam ||p||^2 into ``step`` (QR of [R; sqrt(lam) I])."""
    n = R.shape[0]
    root = math.sqrt(lam)
    for i in range(2 * n):
        rhs[i] = -qtr[i] if i < n else 0.0
        for j in range(n):
            if i < n:
                aug[i, j] = R[i, j] if j >= i else 0.0
            else:
                aug[i, j] = root if j == i - n else 0.0
    _householder(aug, rhs)
    for i in range(n - 1, -1, -1):
        acc = rhs[i]
        for j in range(i + 1, n):
            acc -= aug[i, j] * step[j]
        step[i] = acc / aug[i, i]


@_jit
def _levenberg_marquardt(phi0, free, mid, half, w2, target, sqrt_w, npairs, odd, max_nfev, ftol, xtol, gtol,
                         max_step):
    """Refine ``phi0``; returns (theta, cost, residual evaluations, status).

    status: 1 gradient test, 2 ftol, 3 xtol, 4 both, 0 evaluation budget spent.
    """
    m, n = w2.size, phi0.size
    phi, trial = phi0.copy(), np.empty(n)
    theta, slope, trial_theta, trial_slope = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    res, trial_res = np.empty(m), np.empty(m)
    jac = np.empty((m, n))
    scale, qtr, grad = np.zeros(n), np.empty(m), np.empty(n)
    R, aug, rhs, step = np.empty((n, n)), np.empty((2 * n, n)), np.empty(2 * n), np.empty(n)
    _parameters(phi, free, mid, half, theta, slope)
    cost = _residual(theta, w2, target, sqrt_w, npairs, odd, res)
    nfev, lam, nu, status = 1, 1e-3, 2.0, 0
    while nfev < max_nfev:
        _jacobian(theta, slope, w2, sqrt_w, npairs, odd, jac)
        for j in range(n):
            norm2 = 0.0
            for i in range(m):
                norm2 += jac[i, j] * jac[i, j]
            scale[j] = max(scale[j], math.sqrt(norm2))
        for j in range(n):
            s = scale[j] if scale[j] > 0.0 else 1.0
            g = 0.0
            for i in range(m):
                jac[i, j] /= s
                g += jac[i, j] * res[i]
            grad[j] = g
        cosine = 0.0
        for j in range(n):
            cosine = max(cosine, abs(grad[j]))
        if cost == 0.0 or cosine <= gtol * math.sqrt(2.0 * cost):
            status = 1
            break
        for i in range(m):
            qtr[i] = res[i]
        _householder(jac, qtr)
        for i in range(n):
            for j in range(n):
                R[i, j] = jac[i, j]
        while nfev < max_nfev:
            _damped_step(R, qtr, lam, aug, rhs, step)
            descent, damping, longest = 0.0, 0.0, 0.0
            for j in range(n):
                descent -= step[j] * grad[j]
                damping += lam * step[j] * step[j]
                step[j] /= scale[j] if scale[j] > 0.0 else 1.0
                longest = max(longest, abs(step[j]))
            t = min(1.0, max_step / longest) if longest > 0.0 else 1.0
            # twice the model's reduction along t p: ||J_s p||^2 = descent - damping for the LM step
            gain = t * (2.0 - t) * descent + t * t * damping
            step_norm2, phi_norm2 = 0.0, 0.0
            for j in range(n):
                step[j] *= t
                trial[j] = phi[j] + step[j]
                step_norm2 += step[j] * step[j]
                phi_norm2 += phi[j] * phi[j]
            _parameters(trial, free, mid, half, trial_theta, trial_slope)
            trial_cost = _residual(trial_theta, w2, target, sqrt_w, npairs, odd, trial_res)
            nfev += 1
            reduction = cost - trial_cost if math.isfinite(trial_cost) else -1.0
            ratio = reduction / (0.5 * gain) if gain > 0.0 else 0.0
            # a shortened step is no LM step: no convergence can be read from it
            small_reduction = reduction < ftol * cost and ratio > 0.25 and t == 1.0
            small_step = math.sqrt(step_norm2) < xtol * (xtol + math.sqrt(phi_norm2)) and t == 1.0
            status = 4 if small_reduction and small_step else 2 if small_reduction else 3 if small_step else 0
            if reduction > 0.0:
                phi, trial = trial, phi
                theta, trial_theta = trial_theta, theta
                slope, trial_slope = trial_slope, slope
                res, trial_res = trial_res, res
                cost = trial_cost
                lam *= max(1.0 / 3.0, 1.0 - (2.0 * ratio - 1.0) ** 3)
                nu = 2.0
                break
            if status:
                break
            lam *= nu
            nu *= 2.0
        if status:
            break
    return theta, cost, nfev, status
