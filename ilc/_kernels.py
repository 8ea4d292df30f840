"""Compiled kernels of the simulations: the RK4 arm step, the adaptive ILC trial, the rig's trial.

The adaptive ILC integrates the actuator-level arm (:mod:`ilc.actuated_arm`) by RK4 at 1 ms
under a 4 ms hold: 80,000 model evaluations per 20 s trial, millions per run. In Python
floats that loop is where the time goes; these are the same loops compiled by numba
(nopython mode), the Python versions staying as the reference (``kernel="python"``).

Same arithmetic as the reference, operation by operation and in the same order: numba does
not reassociate or fuse floating-point operations unless ``fastmath`` is asked for (it is
not), and ``math.cos``/``math.sin`` go to the same C library as Python's, so the kernels
reproduce the Python loops to rounding (the tests check 1e-12 per step, 1e-9 per run). The
rig's trial has no transcendental call, so its kernel and its reference agree bit for bit.

Everything that describes an arm or a run is an argument, not a compile-time constant: the
arm as :meth:`ActuatedArm.parameter_vector` (layout ``PARAMETER_LAYOUT``), step size and
substeps, gains, options. One compilation per process serves every arm and parameter set
(random parameter studies do not recompile), and ``cache=True`` keeps the machine code on
disk (next to this file, else in the user's cache directory) so the compile (a few seconds)
is paid once per installation. Where neither place is writable (a read-only installation
and home) the kernels still work, compiled once per process.

Other kernels call :func:`arm_step` directly (numba inlines it): a closed loop with its own
controller is a loop over control periods around ``arm_step(q1, q2, w1, w2, V1, V2, p, h,
substeps)``. numba's cache does not see changes to this file from a kernel cached in another
module; clear that module's ``__pycache__`` after editing this one.
"""

from __future__ import annotations

import math

import numpy as np

from ilcbase.compiled import jit as _jit

__all__ = ["arm_acceleration", "arm_step", "arm_response", "adaptive_trial", "arm_loop_trial", "state_space_response",
           "rig_trial"]

_R2D = 180.0 / math.pi


# Inlined in numba's own IR (LLVM alone leaves the calls): about 1.4x faster per step.
@_jit(inline="always")
def arm_acceleration(q1, q2, w1, w2, u1, u2, p):
    """q'' (rad/s^2) of the actuated arm for joint torques u (N m) and parameters ``p``."""
    c2, hs = math.cos(q2), p[1] * math.sin(q2)
    m11, m12, m22 = p[0] + 2.0 * p[1] * c2 + p[3], p[2] + p[1] * c2, p[2] + p[4]
    t1 = u1 - p[7] * w1 + hs * (2.0 * w1 + w2) * w2
    t2 = u2 - p[8] * w2 - hs * w1 * w1
    if p[9] != 0.0 or p[10] != 0.0:
        # skipped without gravity (the default arm): subtracting 0 * cos(.) changes nothing,
        # and the two cosines are half of the step's transcendental calls
        grav12 = math.cos(q1 + q2)
        t1 = t1 - p[9] * math.cos(q1) - p[10] * grav12
        t2 = t2 - p[10] * grav12
    det = m11 * m22 - m12 * m12
    return (m22 * t1 - m12 * t2) / det, (m11 * t2 - m12 * t1) / det


@_jit
def arm_step(q1, q2, w1, w2, V1, V2, p, h, substeps):
    """Advance the state (rad, rad/s) over one held command V (volts): ``substeps`` RK4 steps of h s.

    Parameters
    ----------
    q1, q2, w1, w2 : float
        Joint angles and rates at the start of the period, SI units.
    V1, V2 : float
        Command volts held over the period (zero-order hold).
    p : ndarray, float64, shape (11,)
        :meth:`ilc.actuated_arm.ActuatedArm.parameter_vector`.
    h : float
        RK4 step, s (the period is ``substeps * h``).
    substeps : int

    Returns
    -------
    (q1, q2, w1, w2) at the end of the period.
    """
    u1, u2 = p[5] * V1, p[6] * V2
    half, sixth = 0.5 * h, h / 6.0
    for _ in range(substeps):
        a1, a2 = arm_acceleration(q1, q2, w1, w2, u1, u2, p)
        v1, v2 = w1 + half * a1, w2 + half * a2
        b1, b2 = arm_acceleration(q1 + half * w1, q2 + half * w2, v1, v2, u1, u2, p)
        x1, x2 = w1 + half * b1, w2 + half * b2
        c1, c2 = arm_acceleration(q1 + half * v1, q2 + half * v2, x1, x2, u1, u2, p)
        y1, y2 = w1 + h * c1, w2 + h * c2
        d1, d2 = arm_acceleration(q1 + h * x1, q2 + h * x2, y1, y2, u1, u2, p)
        q1 += sixth * (w1 + 2.0 * v1 + 2.0 * x1 + y1)
        q2 += sixth * (w2 + 2.0 * v2 + 2.0 * x2 + y2)
        w1 += sixth * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        w2 += sixth * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
    return q1, q2, w1, w2


@_jit
def arm_response(x0, volts, p, h, substeps):
    """States (N + 1, 4) at the sample instants for commands ``volts`` (N, 2) held one period each."""
    n = volts.shape[0]
    out = np.empty((n + 1, 4))
    q1, q2, w1, w2 = x0[0], x0[1], x0[2], x0[3]
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = q1, q2, w1, w2
    for i in range(n):
        q1, q2, w1, w2 = arm_step(q1, q2, w1, w2, volts[i, 0], volts[i, 1], p, h, substeps)
        out[i + 1, 0], out[i + 1, 1], out[i + 1, 2], out[i + 1, 3] = q1, q2, w1, w2
    return out


@_jit(inline="always")
def _clip(x, limit):
    # Python's max(-limit, min(limit, x)), NaN included (a NaN x gives +limit).
    y = x if x < limit else limit
    return y if y > -limit else -limit


@_jit(inline="always")
def _sign(x, sat):
    if sat > 0.0:
        return _clip(x / sat, 1.0)
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


@_jit
def adaptive_trial(qd, wd, theta, noise, kp, kd, gamma, dt, filtered, a1, a2, sat, res, limit,
                   p, h, substeps, joints, rates, torques):
    """One trial of the adaptive ILC (6.2)-(6.3); the compiled twin of ``ilc.adaptive._trial``.

    ``qd``, ``wd`` (N, 2): reference angles and rates, degrees; ``theta`` (N, 2) updated in
    place; ``noise`` (N, 2) added to the measured angles (zeros for none); ``kp``, ``kd``,
    ``gamma`` (2, 2); ``filtered``: velocities by the low-pass differentiators with pole
    factors ``a1``, ``a2``; ``sat`` > 0: sat(x / sat) instead of sgn; ``res`` > 0: encoder
    resolution; ``limit``: command clip in volts (inf: none); ``p``, ``h``, ``substeps``: the
    arm and its integration (:func:`arm_step`). Writes the true angles and error rates
    (degrees) and the commands (V) into ``joints``, ``rates``, ``torques`` (N, 2).
    """
    n = qd.shape[0]
    q1, q2 = math.radians(qd[0, 0]), math.radians(qd[0, 1])     # start on the reference
    w1, w2 = math.radians(wd[0, 0]), math.radians(wd[0, 1])
    prev1 = prev2 = v1 = v2 = 0.0
    for i in range(n):
        t1, t2 = q1 * _R2D, q2 * _R2D
        m1, m2 = t1 + noise[i, 0], t2 + noise[i, 1]
        if res > 0.0:
            m1, m2 = res * round(m1 / res), res * round(m2 / res)
        e1, e2 = qd[i, 0] - m1, qd[i, 1] - m2
        true_d1, true_d2 = wd[i, 0] - w1 * _R2D, wd[i, 1] - w2 * _R2D
        if filtered:
            d1, d2 = ((e1 - prev1) / dt, (e2 - prev2) / dt) if i else (0.0, 0.0)
            v1, v2 = a1 * v1 + (1 - a1) * d1, a2 * v2 + (1 - a2) * d2
            prev1, prev2 = e1, e2
            de1, de2 = v1, v2
        else:
            de1, de2 = true_d1, true_d2
        s1, s2 = _sign(de1, sat), _sign(de2, sat)
        r1, r2 = de1 * de1 + de2 * de2, s1 * de1 + s2 * de2  # eta^T e'
        th1 = theta[i, 0] + gamma[0, 0] * r1 + gamma[0, 1] * r2
        th2 = theta[i, 1] + gamma[1, 0] * r1 + gamma[1, 1] * r2
        theta[i, 0], theta[i, 1] = th1, th2
        u1 = kp[0, 0] * e1 + kp[0, 1] * e2 + kd[0, 0] * de1 + kd[0, 1] * de2 + de1 * th1 + s1 * th2
        u2 = kp[1, 0] * e1 + kp[1, 1] * e2 + kd[1, 0] * de1 + kd[1, 1] * de2 + de2 * th1 + s2 * th2
        if limit < math.inf:
            u1, u2 = _clip(u1, limit), _clip(u2, limit)
        joints[i, 0], joints[i, 1] = t1, t2
        rates[i, 0], rates[i, 1] = true_d1, true_d2
        torques[i, 0], torques[i, 1] = u1, u2
        if i < n - 1:
            q1, q2, w1, w2 = arm_step(q1, q2, w1, w2, u1, u2, p, h, substeps)


@_jit
def arm_loop_trial(x0, r, v, q0, A, B, C, D, p, h, substeps, quantum, limit, joints, volts, corrections):
    """One trial of the nonlinear arm under a discrete linear controller at its sample rate.

    Every period the encoder angles y (deg, quantized to ``quantum`` when > 0, offset by
    ``q0``) and the inputs ``(r_i, y, v_i)`` (6 values) enter the controller
    x_c <- A x_c + B in, out = C x_c + D in (``out = (V1, V2, U1, U2)``, from rest); the
    volts, clipped to +- ``limit``, are held for the period over ``substeps`` RK4 steps of h.

    Parameters
    ----------
    x0 : ndarray (4,)
        Initial arm state (rad, rad/s).
    r, v : ndarray (N, 2)
        Reference (deg, relative to q0) and the learned input of the trial.
    q0 : ndarray (2,)
        Offset of the controller's coordinates (deg).
    A, B, C, D : ndarray
        The controller, (n, n), (n, 6), (4, n), (4, 6).
    joints, volts, corrections : ndarray (N, 2)
        Out: true joint angles (deg, relative to q0) at the samples, the held volts, U.
    """
    n = r.shape[0]
    nx = A.shape[0]
    xc = np.zeros(nx)
    nxt = np.empty(nx)
    inp = np.empty(6)
    q1, q2, w1, w2 = x0[0], x0[1], x0[2], x0[3]
    r2d = 180.0 / math.pi
    for i in range(n):
        t1, t2 = q1 * r2d - q0[0], q2 * r2d - q0[1]
        joints[i, 0], joints[i, 1] = t1, t2
        m1, m2 = q1 * r2d, q2 * r2d
        if quantum > 0.0:
            m1, m2 = quantum * np.round(m1 / quantum), quantum * np.round(m2 / quantum)
        inp[0], inp[1], inp[2], inp[3], inp[4], inp[5] = r[i, 0], r[i, 1], m1 - q0[0], m2 - q0[1], v[i, 0], v[i, 1]
        for k in range(4):
            acc = 0.0
            for j in range(nx):
                acc += C[k, j] * xc[j]
            for j in range(6):
                acc += D[k, j] * inp[j]
            if k < 2:
                volts[i, k] = _clip(acc, limit)
            else:
                corrections[i, k - 2] = acc
        for a in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += A[a, j] * xc[j]
            for j in range(6):
                acc += B[a, j] * inp[j]
            nxt[a] = acc
        xc[:] = nxt
        q1, q2, w1, w2 = arm_step(q1, q2, w1, w2, volts[i, 0], volts[i, 1], p, h, substeps)



@_jit
def state_space_response(A, B, C, D, u, x0, y):
    """The recursion x[n+1] = A x[n] + B u[n], y[n] = C x[n] + D u[n] from x[0] = x0.

    ``u`` (N, m) in, ``y`` (N, p) out (written). A discrete system run sample by sample costs
    N (n^2 + n m + p n + p m) multiply-adds and holds one state: the trials of a long record
    (:mod:`ilc.sampled`, ``method="recursive"``) without the Markov parameters of the horizon.
    The products run column by column (x[j] times column j of A added to every row): the n
    row sums are independent chains the processor overlaps, where row-by-row dot products would
    wait on one addition after another.
    """
    N, m = u.shape
    n, p = A.shape[0], C.shape[0]
    At, Bt, Ct, Dt = A.T.copy(), B.T.copy(), C.T.copy(), D.T.copy()
    x = x0.copy()
    nxt = np.empty(n)
    out = np.empty(p)
    for k in range(N):
        out[:] = 0.0
        nxt[:] = 0.0
        for j in range(n):
            xj = x[j]
            for i in range(p):
                out[i] += Ct[j, i] * xj
            for i in range(n):
                nxt[i] += At[j, i] * xj
        for j in range(m):
            uj = u[k, j]
            for i in range(p):
                out[i] += Dt[j, i] * uj
            for i in range(n):
                nxt[i] += Bt[j, i] * uj
        for i in range(p):
            y[k, i] = out[i]
        x[:] = nxt


@_jit
def rig_trial(advance, reference, learned, noise, dg, dk, q, limit, errors, applied):
    """One trial of the digital loop with the rig's effects; the compiled twin of
    ``ilc.rig._rig_loop`` (see :func:`ilc.rig.rig_trial` for the loop's equations).

    ``advance`` (n + 4, n + 2): the one-step map of z = [x_G; x_K; u; e_seen] and, in its last
    two rows, (C_G x_G, C_K x_K) of the next step; ``reference``, ``learned``, ``noise`` (N,);
    ``dg``, ``dk``: the plant's and the controller's feedthrough; ``q`` > 0: encoder resolution;
    ``limit``: DAC limit (inf: none). Writes the errors and the applied commands (N,). Each row
    of the product is summed left to right, as the reference does.
    """
    rows, n = advance.shape[0], advance.shape[1] - 2
    z = np.zeros(n + 2)
    out = np.empty(rows)
    plant_free = free = 0.0
    for i in range(reference.shape[0]):
        yd, v = reference[i], learned[i]
        reading = plant_free + noise[i]
        if dg != 0.0:
            u0 = (free + dk * (yd - reading) + v) / (1.0 + dk * dg)
            reading += dg * min(max(u0, -limit), limit)
        if q != 0.0:
            reading = q * round(reading / q)
        seen = yd - reading
        u = min(max(free + dk * seen + v, -limit), limit)
        errors[i], applied[i] = yd - (plant_free + dg * u), u
        z[n], z[n + 1] = u, seen
        for r in range(rows):
            acc = 0.0
            for j in range(n + 2):
                acc += advance[r, j] * z[j]
            out[r] = acc
        z[:] = out[:n + 2]
        plant_free, free = out[n + 2], out[n + 3]
