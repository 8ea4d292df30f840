import numpy as np
import pytest

from ilc.kinematics import end_effector, jacobian
from ilc.trajectory import circle, joint_reference, read_reference, sine_reference
from ilcbase.errors import ConfigError, DataError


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


def test_read_reference_returns_the_samples_of_the_file(tmp_path):
    t, yd = sine_reference(20.0, 0.6, 2.0, 0.005)
    path = tmp_path / "yd.csv"
    # columns in any order, others ignored; t printed to 9 digits (the tolerance on the step)
    path.write_text("y_d,t,u\n" + "".join(f"{float(y)!r},{s:.9g},0\n" for s, y in zip(t, yd)))
    t2, yd2, dt = read_reference(path)
    assert dt == pytest.approx(0.005, rel=1e-12) and t2.size == t.size
    np.testing.assert_array_equal(yd2, yd)
    assert read_reference(path, 0.005)[2] == 0.005
    with pytest.raises(DataError, match=r"yd.csv': sampled every 0.005 s; the trials run at dt = 0.004 s"):
        read_reference(path, 0.004)
    with pytest.raises(DataError, match="file not found"):
        read_reference(tmp_path / "none.csv")
