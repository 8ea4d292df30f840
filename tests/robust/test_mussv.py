import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError, ModelError
from robust.blocks import block_structure
from robust.mussv import MussvResult, mussv

EXACT = [[[1, 1], [1, 1], [2, 2]], [[2, 0], [1, 1]], [[3, 0]], [[2, 1], [1, 2]], [[2, 2]]]


def _random(rng, n, blk):
    p, q = block_structure(blk).shape
    return rng.standard_normal((n, p, q)) + 1j * rng.standard_normal((n, p, q))


@pytest.mark.parametrize("blk", EXACT[:4] + [[[1, 1]] * 4, [[2, 0], [2, 0]]])
def test_upper_bound_equals_independent_lmi(blk, lmi_upper_bound):
    # The LMI (cvxpy, Clarabel) and mussv compute the same min over D; the issue asks 1e-6
    # relative. Two matrices per structure keep the cvxpy time to about a second in total.
    M = _random(np.random.default_rng(11), 2, blk)
    result = mussv(M, blk)
    for k in range(2):
        assert result.upper[k] == pytest.approx(lmi_upper_bound(M[k], blk), rel=1e-6)


@pytest.mark.parametrize("blk", EXACT)
def test_bounds_meet_where_theory_says_mu_is_the_upper_bound(blk):
    M = _random(np.random.default_rng(12), 200, blk)
    result = mussv(M, blk)
    assert result.exact
    np.testing.assert_array_less(result.gap, 1e-6)          # lower = upper = mu
    np.testing.assert_array_less(result.dscale_gap, 1e-6)   # the D-scaling is proven optimal


def test_inexact_structure_keeps_valid_ordered_bounds():
    blk = [[1, 1]] * 4  # 2S + F = 4: upper bound may exceed mu
    M = _random(np.random.default_rng(13), 200, blk)
    result = mussv(M, blk)
    assert not result.exact
    assert np.all(result.lower <= result.upper * (1 + 1e-12))
    assert np.all(result.lower >= np.abs(np.diagonal(M, axis1=1, axis2=2)).max(axis=1) * (1 - 1e-12))


def test_known_closed_forms():
    rng = np.random.default_rng(14)
    M = rng.standard_normal((3, 3)) + 1j * rng.standard_normal((3, 3))
    # One full block: mu = sigma_max. One repeated scalar: mu = spectral radius.
    assert mussv(M, [[3, 3]]).upper[0] == pytest.approx(np.linalg.norm(M, 2), rel=1e-12)
    assert mussv(M, [[3, 0]]).upper[0] == pytest.approx(np.abs(np.linalg.eigvals(M)).max(), rel=1e-8)
    # Diagonal M, scalar blocks: mu = max |m_ii| (blocks decouple).
    d = np.diag([0.3, -2.0 + 1j, 0.7j])
    result = mussv(d, [[1, 1]] * 3)
    assert result.upper[0] == pytest.approx(abs(-2.0 + 1j), rel=1e-12)
    assert result.lower[0] == pytest.approx(abs(-2.0 + 1j), rel=1e-12)


def test_rank_one_thesis_structure_gives_sum_of_magnitudes():
    # M1 of (5.5) is [-a a; -b b] with two 1x1 blocks: mu = |a| + |b| exactly.
    rng = np.random.default_rng(15)
    a, b = rng.standard_normal(50) + 1j * rng.standard_normal(50), rng.standard_normal(50) * 3.0
    M = np.stack([np.stack([-a, a], -1), np.stack([-b, b], -1)], 1)
    result = mussv(M, [[1, 1], [1, 1]])
    np.testing.assert_allclose(result.upper, np.abs(a) + np.abs(b), rtol=1e-12)
    np.testing.assert_allclose(result.lower, np.abs(a) + np.abs(b), rtol=1e-12)


def test_scalings_and_perturbation_prove_the_bounds():
    blk = [[2, 0], [1, 1], [2, 1]]
    M = _random(np.random.default_rng(16), 20, blk)
    result = mussv(M, blk)
    Dl, Dr = result.scaling_matrices()
    np.testing.assert_allclose(np.linalg.norm(Dl @ M @ np.linalg.inv(Dr), 2, axis=(1, 2)), result.upper,
                               rtol=1e-12)
    repeated = result.dscales[0]
    assert repeated.shape == (20, 2, 2)
    np.testing.assert_allclose(repeated, np.conj(np.swapaxes(repeated, 1, 2)), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(repeated) > 0)
    np.testing.assert_allclose(result.dscales[2], 1.0)  # last block normalized
    delta = result.delta
    assert np.all(np.linalg.norm(delta, 2, axis=(1, 2)) <= 1 + 1e-12)
    np.testing.assert_allclose(delta[:, 0, 1], 0.0)          # structure: repeated block is delta*I
    np.testing.assert_allclose(delta[:, 0, 0], delta[:, 1, 1])
    # Delta / lower makes I - M Delta singular: the destabilizing perturbation of size 1/lower.
    smallest = np.linalg.svd(np.eye(4) - M @ delta / result.lower[:, None, None], compute_uv=False)[:, -1]
    np.testing.assert_array_less(smallest, 1e-9)


def test_mu_is_invariant_under_structured_scaling_and_homogeneous():
    blk = [[1, 1], [1, 1], [2, 2]]
    rng = np.random.default_rng(17)
    M = _random(rng, 10, blk)
    d = np.exp(rng.standard_normal((10, 3)))
    D = np.zeros((10, 4, 4))
    D[:, 0, 0], D[:, 1, 1], D[:, 2, 2], D[:, 3, 3] = d[:, 0], d[:, 1], d[:, 2], d[:, 2]
    base = mussv(M, blk).upper
    np.testing.assert_allclose(mussv(D @ M @ np.linalg.inv(D), blk).upper, base, rtol=1e-8)
    np.testing.assert_allclose(mussv(-2.5j * M, blk).upper, 2.5 * base, rtol=1e-8)


def test_system_input_distillation_column_robust_performance(lmi_upper_bound):
    # Skogestad & Postlethwaite (2005), sec. 8.11.3 and Table 8.1: distillation column with the
    # inverse-based controller K = 0.7/s G^-1, W_I = (s+0.2)/(0.5s+1), W_P = (s/2+0.05)/s.
    # Printed: mu_RP = 5.77 to 3 digits (rtol 1e-3) on a grid of one point per 0.1 decade (the
    # continuous curve peaks at 5.782 near 1.46 rad/s); mu_RS = 0.53 and NP = 0.5 to 2 digits,
    # checked on a ten times finer grid where the RS peak (0.526 at 0.54 rad/s) is resolved.
    w = np.logspace(-3, 3, 61)
    N = _distillation(w)
    rp = mussv(N, [[1, 1], [1, 1], [2, 2]], w)
    w_fine = np.logspace(-3, 3, 601)
    rs = mussv(_distillation(w_fine)[:, :2, :2], [[1, 1], [1, 1]], w_fine)
    assert rp.peak == pytest.approx(5.77, rel=1e-3)
    assert rs.peak == pytest.approx(0.53, abs=0.005)
    assert np.linalg.norm(N[:, 2:, 2:], 2, axis=(1, 2)).max() == pytest.approx(0.5, abs=0.005)
    assert 1.0 < rp.peak_frequency < 2.0
    for i in (0, 30, rp.peak_index):
        assert rp.upper[i] == pytest.approx(lmi_upper_bound(N[i], [[1, 1], [1, 1], [2, 2]]), rel=1e-6)


def _distillation(w):
    G0 = np.array([[87.8, -86.4], [108.2, -109.6]])
    s = 1j * w[:, None, None]
    G = G0 / (75 * s + 1)
    K = 0.7 * (75 * s + 1) / s * np.linalg.inv(G0)
    S = np.linalg.inv(np.eye(2) + G @ K)
    TI = K @ G @ np.linalg.inv(np.eye(2) + K @ G)
    WI, WP = (s + 0.2) / (0.5 * s + 1), (s / 2 + 0.05) / s
    return np.block([[WI * TI, WI * K @ S], [WP * S @ G, WP * S]])


def test_system_and_frd_inputs(random_stable):
    sys = random_stable(np.random.default_rng(19), 3, 2, 2)
    w = np.logspace(-1, 1, 7)
    direct = mussv(sys, [[1, 1], [1, 1]], w)
    frd = control.frd(sys, w)
    np.testing.assert_allclose(mussv(frd, [[1, 1], [1, 1]]).upper, direct.upper, rtol=1e-10)
    np.testing.assert_allclose(direct.omega, w)
    assert direct.peak_frequency in w


def test_result_round_trips_exactly():
    blk = [[2, 0], [1, 1]]
    result = mussv(_random(np.random.default_rng(18), 4, blk), blk, omega=np.arange(1.0, 5.0))
    back = MussvResult.from_dict(result.to_dict())
    for name in ("omega", "upper", "lower", "dual", "delta", "iterations"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    for a, b in zip(back.dscales, result.dscales):
        np.testing.assert_array_equal(a, b)
    assert back.blocks == result.blocks and back.rtol == result.rtol


def test_zero_matrix_and_bad_input():
    zero = mussv(np.zeros((2, 2, 2)), [[1, 1], [1, 1]])
    np.testing.assert_array_equal(zero.upper, 0.0)
    np.testing.assert_array_equal(zero.gap, 0.0)
    with pytest.raises(ModelError, match=r"need 'M' of size 4x4 .* got 3x3"):
        mussv(np.ones((5, 3, 3)), [[1, 1], [1, 1], [2, 2]])
    bad = np.ones((4, 2, 2))
    bad[2, 0, 1] = np.nan
    with pytest.raises(ModelError, match=r"non-finite values at frequency indices \[2\] \(omega = \[3.0\]\)"):
        mussv(bad, [[1, 1], [1, 1]], omega=[1.0, 2.0, 3.0, 4.0])
    with pytest.raises(ModelError, match="pass the frequencies 'omega'"):
        mussv(control.tf([1], [1, 1]), [[1, 1]])
    with pytest.raises(ModelError, match="expected 4 finite frequencies"):
        mussv(np.ones((4, 2, 2)), [[1, 1], [1, 1]], omega=[1.0, 2.0])
    with pytest.raises(ConfigError, match="'rtol'"):
        mussv(np.ones((1, 2, 2)), [[1, 1], [1, 1]], rtol=0.5)
    # issue 12: an empty grid used to give an empty result whose .peak failed later
    system = control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], np.zeros((2, 2)))
    with pytest.raises(ModelError, match="'omega': expected at least one finite frequency .* got 0 values"):
        mussv(system, [[1, 1], [1, 1]], [])
    with pytest.raises(ModelError, match="'omega': .* with NaN or inf"):
        mussv(system, [[1, 1], [1, 1]], [1.0, np.nan])
    with pytest.raises(ModelError, match="'M': no frequencies"):
        mussv(np.zeros((0, 2, 2)), [[1, 1], [1, 1]])


def test_a_rank_one_start_gives_the_same_bounds_in_one_step():
    # M1 of (5.5) is rank one: mu = |W1 S| + |W2 T| exactly; both starts reach it to rtol
    from robust.mussv import _mussv_rank_one
    from robust.performance import _M1_BLOCKS, _m1

    w = np.logspace(-2, 4, 400)
    s = 1j * w
    loop = 50 / (s * (0.01 * s + 1))
    S, T = 1 / (1 + loop), loop / (1 + loop)
    w1, w2 = 1 / (0.09 * s + 1), (0.01 * s + 0.5) / (0.005 * s + 1)
    M = _m1(S, T, w1, w2)
    direct = np.abs(w1 * S) + np.abs(w2 * T)
    started, plain = _mussv_rank_one(M, _M1_BLOCKS, w), mussv(M, _M1_BLOCKS, w)
    # rtol 1e-9 of the D-scaling plus rounding of the 2 x 2 products
    assert np.max(np.abs(started.upper - direct) / direct) < 1e-9
    assert np.max(np.abs(started.upper - plain.upper) / plain.upper) < 1e-9
    assert np.all(started.lower <= started.upper) and np.max(1 - started.lower / started.upper) < 1e-9
    assert started.iterations.max() == 1 < plain.iterations.max()
