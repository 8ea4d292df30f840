import numpy as np
import pytest

from ilc.kinematics import end_effector, jacobian
from ilc.trajectory import circle, joint_reference, sine_reference
from ilcbase.errors import ConfigError


def test_sine_reference_of_sec_5_5():
    t, yd = sine_reference(dt=0.004)
    assert t.size == 5001 and t[-1] == pytest.approx(20.0) and yd[0] == 0.0
    assert yd.max() == pytest.approx(100.0, rel=1e-6)


def test_circle_of_sec_6_2():
    path = circle()
    assert path.t.size == 5001
    np.testing.assert_allclose(np.hypot(path.position[:, 0] - 0.5, path.position[:, 1]), 0.3, rtol=1e-14)
    np.testing.assert_allclose(path.position[0], [0.8, 0.0])
    w = 2 * np.pi / 20  # thesis: 0.3142 rad/s
    assert w == pytest.approx(0.3142, abs=1e-4)
    np.testing.assert_allclose(np.linalg.norm(path.velocity, axis=1), 0.3 * w, rtol=1e-12)


def test_joint_reference_derivatives_are_consistent():
    ref = joint_reference(circle(dt=0.002), 0.5, 0.4)
    np.testing.assert_allclose(end_effector(ref.q, 0.5, 0.4), circle(dt=0.002).position, atol=1e-12)
    # central differences of q and qd (deg) agree with the analytic derivatives to O(dt^2)
    dt = 0.002
    np.testing.assert_allclose((ref.q[2:] - ref.q[:-2]) / (2 * dt), ref.qd[1:-1], atol=1e-4)
    np.testing.assert_allclose((ref.qd[2:] - ref.qd[:-2]) / (2 * dt), ref.qdd[1:-1], atol=1e-4)
    p_dot = (jacobian(ref.q, 0.5, 0.4) @ np.radians(ref.qd)[..., None])[..., 0]
    np.testing.assert_allclose(p_dot, circle(dt=0.002).velocity, atol=1e-12)


def test_trajectory_arguments():
    with pytest.raises(ConfigError, match="radius"):
        circle(radius=0.0)
    with pytest.raises(ConfigError, match="'dt'"):
        sine_reference(dt=-1.0)


def test_duration_must_be_positive():
    with pytest.raises(ConfigError, match="'duration' = 0"):
        sine_reference(duration=0)
