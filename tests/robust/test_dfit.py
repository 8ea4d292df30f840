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
    # The LM refinement's Jacobian (one compiled pass) against central differences of ln|d|,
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
