"""Robust ILC on the nonlinear arm (ilc.arm_ilc): the compiled loop against a plain-Python loop of
the same rig, the digital interconnection, learning that converges, random arms, errors."""

import math

import control
import numpy as np
import pytest

from ilc import ActuatedArm, arm_loop, arm_study, random_arm, robust_ilc_arm
from ilc.arm_ilc import ArmILCResult, ArmStudy
from ilc.arm_rig import ARM_PD
from ilc.trajectory import JointReference, circle, joint_reference
from ilcbase.errors import ConfigError, ModelError
from robust.export import learning_law

DT = 0.004
W1 = control.tf([1.0], [0.09, 1.0])


def _static(k):
    return control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[k]], DT)


def _lag(k, a=2.0):
    """k (s + a) / (s + a / 10) by Tustin: a lag-lead outer controller with states."""
    return control.ss(control.c2d(control.tf([k, k * a], [1.0, a / 10]), DT, "tustin"))


@pytest.fixture(scope="module")
def short():
    """The first 1.2 s of the circle of sec. 6.2 in joint space (300 samples)."""
    full = joint_reference(circle(dt=DT), 0.5, 0.4)
    n = 300
    return JointReference(full.t[:n], full.q[:n], full.qd[:n], full.qdd[:n])


def _python_trials(controller, reference, K, quantum=0.0, limit=math.inf):
    """The same rig in plain floats: the loop system's matrices, the arm's RK4 stepper, W1 by lfilter."""
    from scipy.signal import lfilter

    model, loop, law = ActuatedArm(), arm_loop(controller, ARM_PD, DT), learning_law(W1, DT)
    A, B, C, D = (np.asarray(M) for M in (loop.A, loop.B, loop.C, loop.D))
    step = model.stepper(DT, 4)
    q0 = reference.q[0]
    v, errors = np.zeros_like(reference.q), []
    for _ in range(K):
        x = tuple(np.radians(np.r_[reference.q[0], reference.qd[0]]))
        xc, U, q = np.zeros(A.shape[0]), np.zeros_like(v), np.zeros_like(v)
        for i in range(reference.t.size):
            q[i] = np.degrees(x[:2])
            y = q[i] if quantum == 0 else quantum * np.round(q[i] / quantum)
            inp = np.r_[reference.q[i] - q0, y - q0, v[i]]
            out = C @ xc + D @ inp
            volts = np.clip(out[:2], -limit, limit)
            U[i] = out[2:]
            xc = A @ xc + B @ inp
            x = step(*x, *volts)
        errors.append(reference.q - q)
        v = lfilter(law.numerator, law.denominator, v + U, axis=0)
    return np.array(errors)


def test_compiled_loop_is_the_python_loop(short):
    controller = [_lag(1.5), _static(1.0)]
    result = robust_ilc_arm(controller, W1, 3, reference=short, quantization=0.01, voltage_limit=10.0)
    reference = _python_trials(controller, short, 3, quantum=0.01, limit=10.0)
    # same operations in another order (matrix products vs loops): agreement to rounding,
    # amplified by at most a few encoder-count flips at exact rounding ties (none expected)
    np.testing.assert_allclose(result.errors, reference, atol=1e-9 * np.max(np.abs(reference)))


def test_interconnection(short):
    """U = C (r - y) and V = C_pd (U + v - y): the loop system's DC gains for static C = 2."""
    loop = arm_loop([_static(2.0), _static(3.0)], ARM_PD, DT)
    G = np.real(loop(1.0))   # z = 1: PD at DC is kp (its derivative vanishes)
    kp = np.array([ARM_PD[0].kp, ARM_PD[1].kp])
    np.testing.assert_allclose(G[2:, :2], np.diag([2.0, 3.0]), rtol=1e-12)      # dU / dr
    np.testing.assert_allclose(G[2:, 2:4], -np.diag([2.0, 3.0]), rtol=1e-12)   # dU / dy
    np.testing.assert_allclose(G[:2, 4:], np.diag(kp), rtol=1e-9)               # dV / dv
    np.testing.assert_allclose(G[:2, 2:4], -np.diag(kp * np.array([3.0, 4.0])), rtol=1e-9)


def test_learning_converges_and_norms_are_consistent(short):
    result = robust_ilc_arm([_lag(2.0), _lag(2.0)], W1, 8, reference=short)
    assert np.all(np.diff(result.rms[:4], axis=0) < 0)               # the first trials improve, both joints
    # then the error settles at the limit (5.2), which W1 != 1 keeps above zero on a 1.2 s task
    assert np.all(np.abs(result.rms[-1] - result.rms[-2]) < 0.05 * result.rms[-1])
    assert np.all(result.ratio < 0.3)
    np.testing.assert_allclose(result.rms, np.sqrt(np.mean(result.errors[:, 1:] ** 2, axis=1)), rtol=1e-12)
    assert np.all(result.sup >= result.rms)
    assert result.cartesian_rms[-1] < result.cartesian_rms[0]
    np.testing.assert_array_equal(result.learned[0], 0.0)            # V_1 = 0
    again = ArmILCResult.from_dict(result.to_dict())
    np.testing.assert_array_equal(again.errors, result.errors)
    assert again.config == result.config and "%" in result.summary()


def test_without_feedback_correction_nothing_is_learned(short):
    """C = 0: U = 0, so V_{k+1} = W1 V_k stays 0 and every trial repeats the first."""
    result = robust_ilc_arm([_static(0.0), _static(0.0)], W1, 3, reference=short)
    np.testing.assert_array_equal(result.errors[2], result.errors[0])


def test_random_arms_and_study(short):
    rng = np.random.default_rng(3)
    arms = [random_arm(rng) for _ in range(20)]
    base = ActuatedArm()
    masses = np.array([a.arm.m1 / base.arm.m1 for a in arms])
    constants = np.array([a.motors[0].torque_constant / base.motors[0].torque_constant for a in arms])
    assert masses.min() >= 0.8 and masses.max() <= 1.2 and np.ptp(masses) > 0.2
    assert constants.min() >= 0.9 and constants.max() <= 1.1
    study = arm_study([_lag(2.0), _lag(2.0)], W1, 3, seed=1, iterations=4, threshold=0.5, reference=short)
    assert study.ratios.shape == (3, 2) and 0.0 <= study.fraction <= 1.0
    assert study.fraction == np.mean(np.all(study.ratios <= 0.5, axis=1))
    assert ArmStudy.from_dict(study.to_dict()).fraction == study.fraction


def test_a_study_on_two_processes_gives_the_same_ratios(short):
    # the arms are drawn before they are shared out, so the processes change nothing but the time
    kwargs = dict(seed=2, iterations=3, threshold=0.5, reference=short)
    serial = arm_study([_lag(2.0), _lag(2.0)], W1, 5, **kwargs)
    parallel = arm_study([_lag(2.0), _lag(2.0)], W1, 5, jobs=2, **kwargs)
    np.testing.assert_array_equal(parallel.ratios, serial.ratios)
    # and they are the arms of the seed, in order: the first is the first random_arm of that seed
    first = robust_ilc_arm([_lag(2.0), _lag(2.0)], W1, 3, model=random_arm(np.random.default_rng(2)),
                           reference=short).ratio
    np.testing.assert_array_equal(serial.ratios[0], first)


def test_errors(short):
    with pytest.raises(ModelError, match=r"'controller\[0\]': continuous"):
        robust_ilc_arm([control.ss(control.tf([1.0], [1.0, 1.0])), _static(1.0)], W1, 2, reference=short)
    with pytest.raises(ModelError, match=r"'controller\[0\]': dt = 0.01 s; expected 0.004 s"):
        robust_ilc_arm([control.ss(control.c2d(control.tf([1.0], [1.0, 1.0]), 0.01)), _static(1.0)], W1, 2,
                       reference=short)
    with pytest.raises(ModelError, match="three|3 systems; expected two"):
        arm_loop([_static(1.0)] * 3)
    with pytest.raises(ConfigError, match="'quantization' = -1"):
        robust_ilc_arm([_static(1.0)] * 2, W1, 2, reference=short, quantization=-1)
    with pytest.raises(ConfigError, match="'substeps'"):
        robust_ilc_arm([_static(1.0)] * 2, W1, 2, reference=short, substeps=2)
    with pytest.raises(ConfigError, match="'threshold'"):
        arm_study([_static(1.0)] * 2, W1, 2, threshold=1.5)
    with pytest.raises(ConfigError, match="'jobs' = 0: expected a whole number >= 1"):
        arm_study([_static(1.0)] * 2, W1, 2, jobs=0)
