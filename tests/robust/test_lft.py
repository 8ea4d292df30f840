import control
import numpy as np
import pytest

from ilcbase.errors import ModelError
from ilcbase.lti import freqresp
from robust.lft import lft_lower, lft_upper

W = np.logspace(-1, 2, 25)


def _reference_lower(M, K):
    """Zhou, Doyle & Glover (10.1), one frequency at a time with an explicit inverse."""
    nu, ny = K.shape
    p, q = M.shape[0] - ny, M.shape[1] - nu
    M11, M12, M21, M22 = M[:p, :q], M[:p, q:], M[p:, :q], M[p:, q:]
    return M11 + M12 @ K @ np.linalg.inv(np.eye(ny) - M22 @ K) @ M21


def test_lower_lft_of_data_matches_definition_mimo():
    rng = np.random.default_rng(3)
    M = rng.standard_normal((7, 5, 4)) + 1j * rng.standard_normal((7, 5, 4))
    K = 0.3 * (rng.standard_normal((7, 2, 3)) + 1j * rng.standard_normal((7, 2, 3)))
    out = lft_lower(M, K)
    assert out.shape == (7, 2, 2)
    for k in range(7):
        np.testing.assert_allclose(out[k], _reference_lower(M[k], K[k]), rtol=1e-12)


def test_upper_lft_of_data_matches_definition():
    rng = np.random.default_rng(4)
    M = rng.standard_normal((3, 4, 5)) + 1j * rng.standard_normal((3, 4, 5))
    D = 0.2 * rng.standard_normal((2, 1))  # constant 2x1 Delta closes 1 output and 2 inputs
    out = lft_upper(M, D)
    for k in range(3):
        M11, M12, M21, M22 = M[k, :1, :2], M[k, :1, 2:], M[k, 1:, :2], M[k, 1:, 2:]
        expected = M22 + M21 @ D @ np.linalg.inv(np.eye(1) - M11 @ D) @ M12
        np.testing.assert_allclose(out[k], expected, rtol=1e-12)


@pytest.mark.parametrize("dt", [0, 0.01])
def test_system_lfts_agree_with_their_frequency_responses(dt, random_stable):
    rng = np.random.default_rng(5)
    M = random_stable(rng, 4, 4, 3, dt)
    K = random_stable(rng, 2, 2, 1, dt)
    K = control.ss(K.A, K.B, K.C, 0.1 * K.D, dt)
    lower = lft_lower(M, K)
    assert isinstance(lower, control.StateSpace) and lower.nstates == 6 and lower.dt == M.dt
    np.testing.assert_allclose(freqresp(lower, W), lft_lower(M, K, omega=W), rtol=1e-9, atol=1e-12)
    upper = lft_upper(M, K)
    np.testing.assert_allclose(freqresp(upper, W), lft_upper(freqresp(M, W), freqresp(K, W)), rtol=1e-9,
                               atol=1e-12)


def test_static_gain_closes_a_tf():
    # F_l([[0, 1], [1, -1]], k) = k / (1 + k): unity feedback around a gain
    M = control.ss([], [], [], [[0.0, 1.0], [1.0, -1.0]])
    assert lft_lower(M, 3.0).D[0, 0] == pytest.approx(0.75, rel=1e-15)
    g = control.tf([1.0], [1.0, 1.0])
    plant = control.ss(g)
    P = control.ss(plant.A, np.hstack([plant.B, plant.B]), np.vstack([plant.C, -plant.C]), [[0, 0], [0, 0]])
    cl = lft_lower(P, control.tf([2.0], [1.0]))   # u = 2 (-y): closed loop 1/(s+3) from w
    np.testing.assert_allclose(freqresp(cl, W)[:, 0, 0], 1 / (1j * W + 3), rtol=1e-12)


def test_lft_errors():
    M = np.ones((3, 2, 2))
    with pytest.raises(ModelError, match="not well posed: I - M22 K is singular at frequency indices \\[0, 1, 2\\]"):
        lft_lower(M, np.ones((1, 1)))
    with pytest.raises(ModelError, match="'K' is 2x2 but M is 2x2"):
        lft_lower(M, np.zeros((2, 2)))
    with pytest.raises(ModelError, match="'M': non-finite values at frequency indices \\[1\\]"):
        lft_lower(np.where(np.arange(3)[:, None, None] == 1, np.nan, M), np.zeros((1, 1)))
    with pytest.raises(ModelError, match="3 and 2 frequencies"):
        lft_lower(M, np.zeros((2, 1, 1)))
    with pytest.raises(ModelError, match="'M' is a system .* pass 'omega'"):
        lft_lower(control.ss(-1, [[1, 1]], [[1], [1]], np.zeros((2, 2))), np.zeros((1, 1)))
    with pytest.raises(ModelError, match="sample time"):
        lft_lower(control.ss(-0.5, [[1, 1]], [[1], [1]], np.zeros((2, 2)), 0.1), control.tf([1], [1, 1]))
    algebraic = control.ss([], [], [], [[0.0, 1.0], [1.0, 1.0]])
    with pytest.raises(ModelError, match="I - D22 Dk is singular"):
        lft_lower(algebraic, 1.0)
