import numpy as np
import pytest

from ilc.kinematics import Workspace, dh_transform, end_effector, forward_kinematics, inverse_kinematics, jacobian
from ilc.trajectory import circle
from ilcbase.errors import ConfigError, DataError


def test_dh_transform_is_the_product_of_the_four_basic_transforms():
    theta, d, a, alpha = 0.7, 0.2, 0.5, -0.4
    c, s, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    rot_z = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    trans = np.eye(4)
    trans[2, 3], trans[0, 3] = d, a
    rot_x = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(dh_transform(theta, d, a, alpha), rot_z @ trans @ rot_x, atol=1e-15)


def test_forward_kinematics_is_the_closed_form_of_sec_2_2():
    q = np.array([[30.0, 45.0], [-80.0, 120.0]])
    T = forward_kinematics(q, 0.5, 0.4)
    q1, q12 = np.radians(q[:, 0]), np.radians(q.sum(axis=1))
    np.testing.assert_allclose(T[:, 0, 3], 0.5 * np.cos(q1) + 0.4 * np.cos(q12), atol=1e-15)
    np.testing.assert_allclose(T[:, 1, 3], 0.5 * np.sin(q1) + 0.4 * np.sin(q12), atol=1e-15)
    np.testing.assert_allclose(T[:, 0, 0], np.cos(q12), atol=1e-15)


def test_end_effector_in_closed_form_is_the_dh_product():
    # any joint angles, several turns; metres of order 1, so 1e-12 m is rounding only
    q = np.random.default_rng(3).uniform(-720.0, 720.0, size=(5, 200, 2))
    np.testing.assert_allclose(end_effector(q, 0.74, 0.475), forward_kinematics(q, 0.74, 0.475)[..., :2, 3],
                               rtol=0, atol=1e-12)
    assert end_effector(q, 0.74, 0.475).shape == (5, 200, 2)


@pytest.mark.parametrize("elbow, sign", [("up", -1), ("down", 1)])
def test_inverse_kinematics_round_trips_the_thesis_circle(elbow, sign):
    path = circle(dt=0.01)
    q = inverse_kinematics(path.position[:, 0], path.position[:, 1], 0.5, 0.4, elbow=elbow)
    np.testing.assert_allclose(end_effector(q, 0.5, 0.4), path.position, atol=1e-12)
    assert np.all(sign * q[:, 1] > 0)
    assert np.max(np.abs(np.diff(q, axis=0))) < 2.0  # unwrapped: continuous joints


def test_the_circle_is_unreachable_with_joint_distances_equal_to_the_bars():
    # thesis-numbers.md: inner radius |0.74 - 0.475| = 0.265 m > 0.2 m nearest approach.
    path = circle(dt=0.004)
    with pytest.raises(DataError, match=r"sample (\d+), point \(.*\) m at distance 0\.2.* outside the workspace "
                                        r"0\.265 m <= r <= 1\.215 m of joint distances a1 = 0\.74 m, a2 = 0\.475 m"):
        inverse_kinematics(path.position[:, 0], path.position[:, 1], 0.74, 0.475)
    r = np.hypot(*path.position.T)
    first = int(np.flatnonzero(r < 0.265)[0])
    with pytest.raises(DataError, match=f"sample {first},"):
        inverse_kinematics(path.position[:, 0], path.position[:, 1], 0.74, 0.475)
    ws = Workspace(0.5, 0.4)
    assert ws.inner <= 0.2 - 0.1 + 1e-12 and ws.outer >= 0.8 + 0.1 - 1e-12


def test_jacobian_matches_finite_differences():
    q, h = np.array([40.0, -70.0]), 1e-6
    J = jacobian(q, 0.5, 0.4)
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = np.degrees(h)
        numeric = (end_effector(q + dq, 0.5, 0.4) - end_effector(q - dq, 0.5, 0.4)) / (2 * h)
        np.testing.assert_allclose(J[:, j], numeric, rtol=1e-7)


def test_bad_arguments():
    with pytest.raises(ConfigError, match="'elbow' = 'left'"):
        inverse_kinematics([0.5], [0.0], 0.5, 0.4, elbow="left")
    with pytest.raises(ConfigError, match="joint distances"):
        inverse_kinematics([0.5], [0.0], -0.5, 0.4)
    with pytest.raises(DataError, match="last axis of 2"):
        forward_kinematics([1.0, 2.0, 3.0], 0.5, 0.4)
