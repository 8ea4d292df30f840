import control
import numpy as np
import pytest
import scipy.linalg

from ilc.classical import (
    ClassicalILCResult, classical_ilc, contraction_factor, d_type, initial_error_limit, pd_type, pid_type,
)
from ilcbase.errors import ConfigError, DataError, ModelError

# A 3-state, 2-input, 2-output system with CB nonsingular (relative degree one).
A = np.array([[-1.0, 1.0, 0.0], [-2.0, -3.0, 1.0], [0.0, 0.0, -1.0]])
B = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]])
SYS = control.ss(A, B, C, np.zeros((2, 2)))
GAMMA = 0.8 * np.linalg.inv(C @ B)  # ||I - Gamma C B|| = 0.2
X0 = np.array([0.2, -0.1, 0.3])


def reference(dt):
    t = np.arange(int(round(1.0 / dt)) + 1) * dt
    return t, np.stack([np.sin(2 * np.pi * t), 1 - np.cos(2 * np.pi * t)], axis=1)  # y_d(0) = 0


def test_contraction_factor_siso_and_mimo():
    siso = control.ss([[-1.0]], [[2.0]], [[3.0]], [[0.0]])
    assert contraction_factor(siso, 0.1) == pytest.approx(0.4)  # |1 - 0.1 * 6|, (1.3)
    assert contraction_factor(SYS, GAMMA) == pytest.approx(0.2, rel=1e-12)
    gaps = [abs(contraction_factor(SYS, GAMMA, dt) - 0.2) for dt in (0.004, 0.002, 0.001)]
    assert gaps[0] > gaps[1] > gaps[2] > 0  # the sampled factor tends to (1.6) as dt -> 0


def test_d_type_from_rest_tracks_the_reference():
    _, yd = reference(0.002)
    run = classical_ilc(SYS, d_type(GAMMA), yd, 0.002, 40)
    assert run.sup[-1].max() < 1e-10 * run.sup[0].max()


def test_d_type_with_fixed_initial_state_converges_to_yd_plus_Cx0():
    # sec. 1.4: x_k(0) = x0 in every trial -> lim y_k = y_d + C x0 (exact at the samples for
    # the forward-difference law, whose fixed point is e[n+1] = e[n]).
    _, yd = reference(0.002)
    run = classical_ilc(SYS, d_type(GAMMA), yd, 0.002, 40, x0=X0)
    y_limit = yd - run.errors[-1]
    np.testing.assert_allclose(y_limit, yd + C @ X0, atol=1e-12)


@pytest.mark.parametrize("law", [pd_type(GAMMA, -2 * np.eye(2)), pid_type(GAMMA, 3 * np.eye(2), 2 * np.eye(2))],
                         ids=["PD", "PID"])
def test_pd_and_pid_limits_are_the_thesis_formulas(law):
    # PD: lim y_k = y_d + e^{Rt} C x0 (1.4); PID: y_d + C_R e^{A_R t} xi_0 (1.8). The sampled law
    # reaches the forward-Euler solution exactly and the continuous one to first order in dt.
    gaps = []
    for dt in (0.002, 0.001):
        t, yd = reference(dt)
        run = classical_ilc(SYS, law, yd, dt, 40, x0=X0)
        e0 = -C @ X0
        euler = _euler(law, e0, t.size, dt)
        np.testing.assert_allclose(run.errors[-1], euler, atol=1e-12)
        gaps.append(np.abs(run.errors[-1] - initial_error_limit(law, e0, t)).max())
    assert gaps[1] < 3e-4 and gaps[0] / gaps[1] == pytest.approx(2.0, rel=0.1)


def _euler(law, e0, n, dt):
    """Independent recursion of the sampled fixed point: e[k+1] = e[k] - dt (P e[k] + I z[k])."""
    e, z = np.empty((n, e0.size)), np.zeros(e0.size)
    e[0] = e0
    for k in range(n - 1):
        e[k + 1] = e[k] - dt * (law.proportional @ e[k] + law.integral @ z)
        z = z + dt * e[k]
    return e


def test_thesis_pid_limit_formula_1_8():
    law = pid_type(GAMMA, 3 * np.eye(2), 2 * np.eye(2))
    t, e0 = np.linspace(0, 1, 5), np.array([0.5, -1.0])
    A_R = np.block([[np.zeros((2, 2)), np.eye(2)], [-2 * np.eye(2), -3 * np.eye(2)]])
    xi0 = np.concatenate([e0, -3 * e0])  # xi_0 = [I; -Q0] C (x0 - x_d(0)) for e = -(y - y_d)
    expected = np.array([(scipy.linalg.expm(A_R * ti) @ xi0)[:2] for ti in t])
    np.testing.assert_allclose(initial_error_limit(law, e0, t), expected, rtol=1e-12, atol=1e-14)


def test_contraction_above_one_diverges():
    _, yd = reference(0.002)
    law = d_type(2.5 * np.linalg.inv(C @ B))  # ||I - Gamma C B|| = 1.5
    run = classical_ilc(SYS, law, yd, 0.002, 15)
    assert run.contraction > 1.4 and run.sup[-1].max() > 100 * run.sup[0].max()


def test_round_trip():
    _, yd = reference(0.01)
    run = classical_ilc(SYS, pd_type(GAMMA, -np.eye(2)), yd, 0.01, 3, x0=X0)
    back = ClassicalILCResult.from_dict(run.to_dict())
    np.testing.assert_array_equal(back.errors, run.errors)
    assert back.law.kind == "PD" and back.contraction == run.contraction


def test_bad_inputs():
    _, yd = reference(0.01)
    with pytest.raises(ModelError, match="D must be zero"):
        classical_ilc(control.ss(A, B, C, np.eye(2)), d_type(GAMMA), yd, 0.01)
    with pytest.raises(ConfigError, match="law gamma: expected shape \\(2, 2\\)"):
        classical_ilc(SYS, d_type(np.ones((1, 2))), yd, 0.01)
    with pytest.raises(DataError, match="'reference': expected shape \\(N >= 2, 2\\)"):
        classical_ilc(SYS, d_type(GAMMA), yd[:, 0], 0.01)
    with pytest.raises(ConfigError, match="'dt' = 0"):
        classical_ilc(SYS, d_type(GAMMA), yd, 0)
    with pytest.raises(ConfigError, match="'x0': expected 3 values, got 2"):
        classical_ilc(SYS, d_type(GAMMA), yd, 0.01, x0=[1.0, 2.0])
    with pytest.raises(ConfigError, match="'R'"):
        pd_type(GAMMA, np.eye(3))


def test_discrete_system_is_rejected():
    with pytest.raises(ModelError, match="'system': expected a continuous-time system, got dt = 0.01"):
        contraction_factor(control.c2d(SYS, 0.01), GAMMA)
