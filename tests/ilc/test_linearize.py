"""The arm's linearization about rest: numerical Jacobians against the analytic ones of (2.34)."""

import math

import numpy as np
import pytest

from ilc.actuated_arm import ActuatedArm
from ilc.dynamics import ArmParameters
from ilc.kinematics import end_effector
from ilc.linearize import _jacobian, circle_midpoint, equilibrium_command, linearize
from ilcbase.errors import ConfigError, ModelError

R2D = 180.0 / math.pi


def _analytic(model, q_deg, stiffness=np.zeros((2, 2))):
    Minv = np.linalg.inv(model.inertia(np.radians(q_deg)))
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ stiffness, -Minv @ np.diag(model.damping)]])
    B = np.vstack([np.zeros((2, 2)), Minv @ np.diag(model.gains)])
    return A, B


def test_midpoint_puts_the_tool_at_the_circles_centre():
    q = circle_midpoint()
    np.testing.assert_allclose(end_effector(q, 0.5, 0.4), [0.5, 0.0], atol=1e-12)
    assert q[1] < 0  # elbow up (Spong's convention)
    np.testing.assert_allclose(q, [47.156357, -113.578178], atol=1e-6)


def test_balanced_arm_matches_the_analytic_linearization():
    model = ActuatedArm()
    sys = linearize(model)
    A, B = _analytic(model, circle_midpoint(model))
    # central differences with h ~ 6e-6: truncation ~h^2 |f'''| ~ 1e-10 of the entries
    np.testing.assert_allclose(sys.A, A, rtol=0, atol=1e-8 * np.max(np.abs(A)))
    np.testing.assert_allclose(sys.B, B, rtol=0, atol=1e-8 * np.max(np.abs(B)))
    np.testing.assert_array_equal(sys.C, np.hstack([R2D * np.eye(2), np.zeros((2, 2))]))
    assert sys.input_labels == ["V1", "V2"] and sys.output_labels == ["q1", "q2"] and sys.dt == 0
    np.testing.assert_array_equal(equilibrium_command(model, circle_midpoint(model)), [0.0, 0.0])


def test_gravity_adds_its_stiffness_and_is_held_by_the_equilibrium_command():
    arm = ArmParameters.from_bars(gravity=9.81)
    model = ActuatedArm(arm=arm)
    q = np.array([30.0, -60.0])
    u0 = equilibrium_command(model, q)
    x0 = np.r_[np.radians(q), 0.0, 0.0]
    np.testing.assert_allclose(model.derivative(0.0, x0, u0), 0.0, atol=1e-12)
    s1, s12 = math.sin(math.radians(30.0)), math.sin(math.radians(-30.0))
    g = arm.gravity
    dG = -g * np.array([[(arm.m1 * arm.lc1 + arm.m2 * arm.a1) * s1 + arm.m2 * arm.lc2 * s12, arm.m2 * arm.lc2 * s12],
                        [arm.m2 * arm.lc2 * s12, arm.m2 * arm.lc2 * s12]])
    A, B = _analytic(model, q, dG)
    sys = linearize(model, q)
    np.testing.assert_allclose(sys.A, A, rtol=0, atol=1e-7 * np.max(np.abs(A)))
    np.testing.assert_allclose(sys.B, B, rtol=0, atol=1e-8 * np.max(np.abs(B)))


def test_low_frequency_is_each_joints_damping_and_high_frequency_the_inertia():
    model = ActuatedArm()
    sys = linearize(model)
    M = model.inertia(np.radians(circle_midpoint()))
    w = 1e4
    G = np.asarray(sys(1j * w))
    np.testing.assert_allclose(G * (1j * w) ** 2, np.linalg.solve(M, np.diag(model.gains)) * R2D, rtol=1e-3)
    w = 1e-5  # G ~ K / (B s): deg/V over s
    G = np.asarray(sys(1j * w))
    np.testing.assert_allclose((G * 1j * w).real, np.diag(model.gains / model.damping) * R2D, rtol=1e-3, atol=1e-2)


def test_errors():
    with pytest.raises(ConfigError, match=r"'q': \[1.0\]; expected two finite joint angles"):
        linearize(q=[1.0])
    with pytest.raises(ConfigError, match=r"'model': str; expected an ActuatedArm"):
        linearize("arm")
    with pytest.raises(ModelError, match=r"the state Jacobian changes with the difference step"):
        _jacobian(lambda z: np.abs(z - 1e-6), np.zeros(2), "state")  # a kink within the difference step
