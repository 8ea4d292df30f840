import json

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError, DataError
from ilcbase.lti import freqresp, is_stable
from robust.dfit import MagnitudeFit, fit_magnitude, fitmagfrd, iter_magnitude_fits

OMEGA = np.logspace(-3, 5, 300)


def _mag(zeros, poles, gain):
    return np.abs(freqresp(control.zpk(zeros, poles, gain), OMEGA)[:, 0, 0])


def test_recovers_a_stable_minimum_phase_scaling_exactly():
    zeros, poles = [-300, -5, -0.1], [-30 + 40j, -30 - 40j, -0.02]
    fit = fit_magnitude(OMEGA, _mag(zeros, poles, 2.0), 3)
    # Noise-free data of an order-3 function: the fit is exact to rounding.
    assert fit.max_log_error < 1e-9
    np.testing.assert_allclose(np.sort_complex(fit.zeros), np.sort_complex(zeros), rtol=1e-7)
    np.testing.assert_allclose(np.sort_complex(fit.poles), np.sort_complex(poles), rtol=1e-7)
    assert fit.gain == pytest.approx(2.0, rel=1e-9)


def test_fit_is_minimum_phase_even_for_nonminimum_phase_data():
    # |(s - 1)/(s + 2)| = |(s + 1)/(s + 2)|: the only stable minimum-phase fit has its zero at -1.
    fit = fitmagfrd(OMEGA, _mag([1.0], [-2.0], 1.0), 1)
    assert fit.max_log_error < 1e-9
    assert fit.zeros[0] == pytest.approx(-1.0, rel=1e-7)
    assert is_stable(fit.system) and is_stable(fit.inverse)


def test_system_and_inverse_reproduce_the_fitted_magnitude():
    rng = np.random.default_rng(3)
    data = _mag([-0.5, -40], [-2, -900], 0.3) * np.exp(0.02 * rng.standard_normal(OMEGA.size))
    fit = fit_magnitude(OMEGA, data, 4)
    d, dinv = freqresp(fit.system, OMEGA)[:, 0, 0], freqresp(fit.inverse, OMEGA)[:, 0, 0]
    np.testing.assert_allclose(np.abs(d), fit.fitted, rtol=1e-10)
    np.testing.assert_allclose(d * dinv, 1.0, rtol=1e-10)
    np.testing.assert_allclose(fit.response(OMEGA), d, rtol=1e-10)
    assert np.all(fit.zeros.real < 0) and np.all(fit.poles.real < 0)
    assert fit.system.nstates == 4


def test_cost_never_grows_with_the_order_and_auto_takes_the_lowest_sufficient_order():
    rng = np.random.default_rng(7)
    data = _mag([-0.3, -12 + 30j, -12 - 30j], [-3, -1e3, -2e3], 5.0) * np.exp(0.01 * rng.standard_normal(OMEGA.size))
    costs = [fit_magnitude(OMEGA, data, n).rms_log_error for n in range(6)]
    assert all(b <= a * (1 + 1e-9) for a, b in zip(costs, costs[1:]))
    exact = _mag([-0.3, -12 + 30j, -12 - 30j], [-3, -1e3, -2e3], 5.0)
    auto = fit_magnitude(OMEGA, exact, "auto", tol=1e-6)
    assert auto.order == 3 and auto.max_log_error <= 1e-6
    lower = fit_magnitude(OMEGA, exact, 2)
    assert lower.max_log_error > 1e-6


def test_zero_weight_points_are_ignored():
    data = _mag([-1.0], [-10.0], 1.0)
    bumped = data.copy()
    region = (OMEGA > 100) & (OMEGA < 1000)
    bumped[region] *= 50.0
    fit = fit_magnitude(OMEGA, bumped, 1, weight=np.where(region, 0.0, 1.0))
    assert fit.max_log_error < 1e-9
    assert fit.zeros[0] == pytest.approx(-1.0, rel=1e-7) and fit.poles[0] == pytest.approx(-10.0, rel=1e-7)


def test_round_trip():
    fit = fit_magnitude(OMEGA, _mag([-1.0, -7.0], [-3.0, -50.0], 1.5), 2)
    back = MagnitudeFit.from_dict(json.loads(json.dumps(fit.to_dict())))
    assert back.order == fit.order and back.gain == fit.gain and back.max_log_error == fit.max_log_error
    for name in ("zeros", "poles", "omega", "magnitude", "weight", "fitted"):
        np.testing.assert_array_equal(getattr(back, name), getattr(fit, name))


def test_bad_data_is_rejected_with_the_offending_entry():
    mag = np.ones_like(OMEGA)
    with pytest.raises(DataError, match=r"'omega': expected strictly increasing frequencies; omega\[2\] <= omega\[1\]"):
        fit_magnitude(np.array([1.0, 2.0, 2.0]), np.ones(3), 0)
    with pytest.raises(DataError, match=r"'magnitude': expected finite positive values; magnitude\[5\] = -1.0"):
        fit_magnitude(OMEGA, np.where(np.arange(OMEGA.size) == 5, -1.0, mag), 1)
    with pytest.raises(DataError, match=r"'magnitude': expected shape \(300,\)"):
        fit_magnitude(OMEGA, mag[:10], 1)
    with pytest.raises(DataError, match="'weight': expected finite nonnegative values, not all zero"):
        fit_magnitude(OMEGA, mag, 1, weight=np.zeros_like(OMEGA))
    with pytest.raises(ConfigError, match="'order': order 2 has 5 parameters but only 4 frequencies"):
        fit_magnitude(OMEGA[:4], mag[:4], 2)
    with pytest.raises(ConfigError, match="'order': expected a nonnegative integer or 'auto', got 'high'"):
        fit_magnitude(OMEGA, mag, "high")


def test_warm_starts_keep_fits_of_similar_data_close():
    data = _mag([-0.3, -12 + 30j, -12 - 30j], [-3, -1e3, -2e3], 5.0)
    first = list(iter_magnitude_fits(OMEGA, data, 3))
    same = list(iter_magnitude_fits(OMEGA, data, 3, initial=first))
    np.testing.assert_allclose(np.sort_complex(same[3].poles), np.sort_complex(first[3].poles), rtol=1e-6)
    moved = data * np.exp(0.01 * np.sin(np.log(OMEGA)))      # a 1 % smooth change of the data
    again = list(iter_magnitude_fits(OMEGA, moved, 3, initial=first))
    assert [f.order for f in again] == [0, 1, 2, 3]
    # the order-3 fit follows the data, and its poles move by about as much as the data did
    assert again[3].max_log_error < 0.02
    np.testing.assert_allclose(np.sort(np.abs(again[3].poles)), np.sort(np.abs(first[3].poles)), rtol=0.2)


def test_compiled_jacobian_is_the_derivative_of_the_log_magnitude():
    # The trf refinement's Jacobian (one compiled pass) against central differences of ln|d|,
    # for a first-order factor alone, a quadratic pair alone, and both. Step 1e-6 in the log
    # parameters: truncation ~1e-12, rounding ~1e-16 * |ln d| / 1e-6 ~ 1e-9 -> atol 1e-7.
    from robust.dfit import _NO_FIRST, _NO_QUADRATIC, _compiled_jacobian, _Problem

    rng = np.random.default_rng(11)
    problem = _Problem(OMEGA, _mag([-1.0, -7.0], [-3.0, -50.0], 1.5), np.ones(OMEGA.size))
    for order in (1, 2, 3):
        theta = rng.normal(0.0, 0.5, 1 + 2 * order)
        terms = problem.evaluate(theta, order)
        jac = np.empty((OMEGA.size, theta.size))
        _compiled_jacobian()(*(terms.quadratic or _NO_QUADRATIC), *(terms.first or _NO_FIRST), np.ones(OMEGA.size),
                             np.ones(theta.size), jac)
        h = 1e-6
        numeric = np.stack([(problem.log_mag(theta + h * e, order) - problem.log_mag(theta - h * e, order)) / (2 * h)
                            for e in np.eye(theta.size)], axis=1)
        np.testing.assert_allclose(jac, numeric, atol=1e-7)


def _problem_of(zeros, poles, gain, noise=0.0, seed=0):
    from robust.dfit import _Problem

    data = _mag(zeros, poles, gain) * np.exp(noise * np.random.default_rng(seed).standard_normal(OMEGA.size))
    return _Problem(OMEGA, data, np.ones(OMEGA.size))


def _true_theta(problem, zeros, poles, gain):
    from robust.dfit import _theta_of_roots

    order = len(zeros)
    return _theta_of_roots(gain, np.asarray(zeros, complex) / problem.scale, np.asarray(poles, complex) / problem.scale,
                           order), order


# Inside the parametrization's box: the real root pairs (-1, -80) and (-0.05, -3) have damping
# 4.5 and 3.9 <= _ZETA_MAX = 10.
KNOWN = [([-2.0], [-40.0], 0.5),
         ([-0.3 + 2j, -0.3 - 2j], [-5.0, -60.0], 3.0),
         ([-300, -5, -0.1], [-30 + 40j, -30 - 40j, -0.02], 2.0),
         ([-1.0, -20 + 5j, -20 - 5j, -80.0], [-0.05, -3.0, -100 + 300j, -100 - 300j], 0.2)]


@pytest.mark.parametrize("zeros, poles, gain", KNOWN)
def test_levenberg_marquardt_recovers_a_known_scaling_from_a_perturbed_start(zeros, poles, gain):
    problem = _problem_of(zeros, poles, gain)
    truth, order = _true_theta(problem, zeros, poles, gain)
    start = truth + np.random.default_rng(order).normal(0.0, 0.2, truth.size)   # 20 % off in every parameter
    theta, cost = problem.refine(start, order)
    # Noise-free data: the fit is exact to rounding; ln|d| is O(1) to O(10) on the grid, so a
    # log error of 1e-8 is far below any fitting error and far above rounding.
    fit = problem.result(theta, order)
    assert fit.max_log_error < 1e-8 and cost < 1e-16 * OMEGA.size
    np.testing.assert_allclose(np.sort_complex(fit.zeros), np.sort_complex(zeros), rtol=1e-6)
    np.testing.assert_allclose(np.sort_complex(fit.poles), np.sort_complex(poles), rtol=1e-6)
    assert fit.gain == pytest.approx(gain, rel=1e-7)


def test_levenberg_marquardt_ends_no_worse_than_trf_from_the_same_starts():
    # Noisy data of random stable minimum-phase d(s) of orders 1-6 over the grid's span, each
    # refined from the true parameters perturbed by 0.5 in every log coordinate (the starts'
    # typical distance in the D-K iteration), by both methods; the costs are compared in sum
    # and start by start (a lower cost by 1e-6 relative counts as lower).
    rng = np.random.default_rng(2024)
    lm, trf = [], []
    for trial in range(40):
        order = 1 + trial % 6
        zeros, poles = -np.exp(rng.uniform(-6, 11, order)), -np.exp(rng.uniform(-6, 11, order))
        problem = _problem_of(zeros, poles, 1.0, noise=0.02, seed=trial)
        truth, _ = _true_theta(problem, zeros, poles, 1.0)
        start = truth + rng.normal(0.0, 0.5, truth.size)
        lm.append(problem.refine(start, order)[1])
        trf.append(problem._refine_trf(start, order)[1])
    lm, trf = np.array(lm), np.array(trf)
    assert lm.sum() <= trf.sum() * (1 + 1e-6)
    assert np.sum(lm < trf * (1 - 1e-6)) >= np.sum(trf < lm * (1 - 1e-6))


def test_levenberg_marquardt_gives_the_same_bits_every_time():
    zeros, poles, gain = KNOWN[3]
    problem = _problem_of(zeros, poles, gain, noise=0.05, seed=5)
    start = _true_theta(problem, zeros, poles, gain)[0] + 0.3
    runs = [problem.refine(start.copy(), 4) for _ in range(3)]
    runs.append(_problem_of(zeros, poles, gain, noise=0.05, seed=5).refine(np.array(start[::-1][::-1]), 4))
    for theta, cost in runs[1:]:
        assert theta.tobytes() == runs[0][0].tobytes() and cost == runs[0][1]


def test_damped_step_solves_the_regularized_least_squares_problem():
    # The step of [R; sqrt(lam) I] p = [-Q^T r; 0] after the in-place Householder QR, against
    # numpy's least squares of the augmented system: the same vector to rounding (rtol 1e-10
    # relative to its norm; the matrix is well conditioned for lam = 1e-2).
    from robust._dfit_lm import _damped_step, _householder

    rng = np.random.default_rng(8)
    J, r, lam = rng.standard_normal((50, 6)), rng.standard_normal(50), 1e-2
    expected = np.linalg.lstsq(np.vstack([J, np.sqrt(lam) * np.eye(6)]), -np.concatenate([r, np.zeros(6)]),
                               rcond=None)[0]
    A, qtr = J.copy(), r.copy()
    _householder(A, qtr)
    np.testing.assert_allclose(np.abs(np.diag(A[:6])), np.abs(np.diag(np.linalg.qr(J)[1])), rtol=1e-12)
    step = np.empty(6)
    _damped_step(A[:6].copy(), qtr, lam, np.empty((12, 6)), np.empty(12), step)
    np.testing.assert_allclose(step, expected, rtol=0, atol=1e-10 * np.linalg.norm(expected))


def test_levenberg_marquardt_jacobian_is_the_derivative_of_its_residual():
    # Central differences of the compiled residual in the box-free coordinates, orders 1-3
    # (a first-order factor, a pair, both); step 1e-6 -> truncation ~1e-12, rounding ~1e-9.
    from robust._dfit_lm import _jacobian, _parameters, _residual

    rng = np.random.default_rng(12)
    problem = _problem_of([-1.0, -7.0], [-3.0, -50.0], 1.5)
    for order in (1, 2, 3):
        free, mid, half = problem._box(order)
        phi = rng.normal(0.0, 0.5, 1 + 2 * order)

        def residual(x):
            theta, slope, res = np.empty(x.size), np.empty(x.size), np.empty(OMEGA.size)
            _parameters(x, free, mid, half, theta, slope)
            _residual(theta, problem.w2, problem.target, problem.sqrt_w, order // 2, bool(order % 2), res)
            return res, theta, slope

        _, theta, slope = residual(phi)
        jac = np.empty((OMEGA.size, phi.size))
        _jacobian(theta, slope, problem.w2, problem.sqrt_w, order // 2, bool(order % 2), jac)
        h = 1e-6
        numeric = np.stack([(residual(phi + h * e)[0] - residual(phi - h * e)[0]) / (2 * h) for e in np.eye(phi.size)],
                           axis=1)
        np.testing.assert_allclose(jac, numeric, atol=1e-7)
        np.testing.assert_allclose(residual(phi)[0], problem.sqrt_w * (problem.log_mag(theta, order) - problem.target),
                                   rtol=0, atol=1e-12 * np.max(np.abs(problem.target)))
