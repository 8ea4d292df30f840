"""Multi-output ARX (sysid.arx, MIMO part): one QR for every output and order, checked against
independent least squares, the SISO fit, and the difference equation it stands for."""

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError, DataError
from sysid.arx import MimoArxModel, MimoArxSweep, arx, arx_mimo, arx_mimo_sweep


@pytest.fixture(scope="module")
def data():
    """A coupled 2 x 2 discrete system of order 4 driven by white noise, with output noise (seeded)."""
    rng = np.random.default_rng(14)
    A = np.array([[0.8, 0.2, 0.0, 0.0], [-0.2, 0.8, 0.1, 0.0], [0.0, 0.0, 0.5, 0.1], [0.0, 0.0, 0.0, -0.4]])
    sys = control.ss(A, rng.standard_normal((4, 2)), rng.standard_normal((2, 4)), 0, 1.0)
    u = rng.standard_normal((800, 2))
    y = control.forced_response(sys, np.arange(800), u.T).outputs.T + 0.01 * rng.standard_normal((800, 2))
    return y, u


def _least_squares(y, u, na, nb, nk):
    """Theta by numpy's SVD least squares on the regressor written out in MATLAB's order."""
    n = y.shape[0]
    t0 = max(na, nb + nk - 1)
    columns = [-y[t0 - k: n - k, i] for k in range(1, na + 1) for i in range(y.shape[1])]
    columns += [u[t0 - nk - j: n - nk - j, i] for j in range(nb) for i in range(u.shape[1])]
    return np.linalg.lstsq(np.column_stack(columns), y[t0:], rcond=None)[0]


@pytest.mark.parametrize("orders", [(2, 2, 1), (3, 1, 2), (1, 3, 0), (0, 2, 1), (4, 4, 1)])
def test_equals_independent_least_squares(data, orders):
    y, u = data
    model = arx_mimo(y, u, *orders, dt=0.004)
    reference = _least_squares(y, u, *orders)
    # issue 14 acceptance: 1e-8 relative to the parameters' size (both are backward stable; the
    # regressor's condition number here is ~1e2, so they agree to ~1e-14)
    np.testing.assert_allclose(model.parameters, reference, rtol=0, atol=1e-8 * np.max(np.abs(reference)))
    np.testing.assert_array_equal(model.a[0], np.eye(2))
    assert model.a.shape == (orders[0] + 1, 2, 2) and model.b.shape == (orders[1], 2, 2)


def test_sweep_equals_separate_fits_over_several_experiments(data):
    y, u = data
    experiments = ([y[:300], y[300:]], [u[:300], u[300:]])
    sweep = arx_mimo_sweep(*experiments, "1:4", 1, dt=0.004)
    for n in sweep.orders:
        alone = arx_mimo(*experiments, n, n, 1, dt=0.004)
        scale = np.max(np.abs(alone.parameters))
        np.testing.assert_allclose(sweep[n].parameters, alone.parameters, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(sweep[n].noise_covariance, alone.noise_covariance, rtol=1e-9)
        assert sweep[n].rows == alone.rows == 800 - 2 * n


def test_several_experiments_do_not_regress_across_their_boundary(data):
    y, u = data
    stacked = arx_mimo([y[:400], y[400:]], [u[:400], u[400:]], 2, 2, 1)
    theta = np.linalg.lstsq(np.vstack([_regressor(y[:400], u[:400]), _regressor(y[400:], u[400:])]),
                            np.vstack([y[2:400], y[402:]]), rcond=None)[0]
    np.testing.assert_allclose(stacked.parameters, theta, rtol=0, atol=1e-9 * np.max(np.abs(theta)))


def _regressor(y, u):
    n = y.shape[0]
    return np.column_stack([-y[2 - k: n - k, i] for k in (1, 2) for i in (0, 1)]
                           + [u[1 - j: n - 1 - j, i] for j in (0, 1) for i in (0, 1)])


def test_one_channel_equals_the_siso_fit(data):
    y, u = data
    siso, mimo = arx(y[:, 0], u[:, 0], 3, 2, 1), arx_mimo(y[:, 0], u[:, 0], 3, 2, 1)
    np.testing.assert_allclose(mimo.parameters[:, 0], siso.parameters, rtol=1e-12)
    np.testing.assert_allclose(mimo.noise_covariance[0, 0], siso.noise_variance, rtol=1e-12)
    np.testing.assert_allclose(mimo.covariance[0], siso.covariance, rtol=1e-10)
    assert mimo.rows == siso.rows


def test_model_is_the_difference_equation(data):
    y, u = data
    for na, nb, nk in ((2, 2, 1), (1, 3, 0), (2, 1, 3)):
        m = arx_mimo(y, u, na, nb, nk, dt=0.004)
        sim = np.zeros_like(y)
        for t in range(y.shape[0]):
            sim[t] = sum(-m.a[k] @ sim[t - k] for k in range(1, na + 1) if t >= k) + \
                sum(m.b[j] @ u[t - nk - j] for j in range(nb) if t >= nk + j)
        out = control.forced_response(m.model, np.arange(y.shape[0]) * 0.004, u.T).outputs.T
        np.testing.assert_allclose(out, sim, rtol=0, atol=1e-9 * np.max(np.abs(sim)))
        assert m.model.nstates == 2 * max(na, nb + nk - 1) and m.model.dt == 0.004


def test_noise_covariance_estimates_the_equation_error():
    rng = np.random.default_rng(3)
    n = 20000
    cov = np.array([[1.0, 0.3], [0.3, 0.5]])
    e = rng.multivariate_normal([0, 0], cov, n)
    u = rng.standard_normal((n, 2))
    A1, B1 = np.array([[-0.5, 0.1], [0.2, -0.3]]), np.array([[1.0, 0.5], [-0.2, 2.0]])
    y = np.zeros((n, 2))
    for t in range(1, n):
        y[t] = -A1 @ y[t - 1] + B1 @ u[t - 1] + e[t]
    m = arx_mimo(y, u, 1, 1, 1)
    # true ARX structure: the estimates are consistent; 20000 rows -> a few 1e-2 sampling error
    np.testing.assert_allclose(m.a[1], A1, atol=0.03)
    np.testing.assert_allclose(m.b[0], B1, atol=0.03)
    np.testing.assert_allclose(m.noise_covariance, cov, atol=0.05)
    # parameter standard deviations match the spread: sigma_ii / sqrt(n var(regressor)) ~ 7e-3
    assert 0.003 < np.sqrt(m.covariance[0, 0, 0]) < 0.012


def test_dict_round_trip(data):
    y, u = data
    sweep = arx_mimo_sweep(y, u, "1:2", dt=0.004)
    back = MimoArxSweep.from_dict(sweep.to_dict())
    np.testing.assert_array_equal(back[2].b, sweep[2].b)
    model = MimoArxModel.from_dict(sweep[1].to_dict())
    np.testing.assert_array_equal(model.covariance, sweep[1].covariance)
    assert model.order == (1, 1, 1) and (model.outputs, model.inputs) == (2, 2)


def test_errors_name_the_experiment_and_column(data):
    y, u = data
    with pytest.raises(DataError, match=r"experiment 'arm': 12 samples give 8 regression rows for na=4, nb=4, nk=1, "
                                        r"not more than its 16 parameters per output"):
        arx_mimo(y[:12], u[:12], 4, 4, 1, name="arm")
    constant = u.copy()
    constant[:, 1] = 2.0
    with pytest.raises(DataError, match=r"experiment 'arm': input 'u2' is constant"):
        arx_mimo(y, constant, 2, 2, 1, name="arm")
    bad = y.copy()
    bad[10, 1] = np.nan
    with pytest.raises(DataError, match=r"column 'y2' has non-finite samples from row 11"):
        arx_mimo(bad, u, 2, 2, 1, name="arm")
    with pytest.raises(DataError, match=r"experiment 'arm\[2\]': 1 outputs and 2 inputs; expected the first "
                                        r"experiment's 2 and 2"):
        arx_mimo([y, y[:, :1]], [u, u], 1, 1, 1, name="arm")
    with pytest.raises(ConfigError, match=r"'nk': 0; expected an integer >= 1 for a sweep"):
        arx_mimo_sweep(y, u, "1:2", 0)
    with pytest.raises(ConfigError, match=r"order 5 is not in the sweep"):
        arx_mimo_sweep(y, u, "1:2")[5]


def test_dependent_inputs_are_rank_deficient(data):
    y, u = data
    twin = np.column_stack([u[:, 0], 2.0 * u[:, 0]])
    with pytest.raises(DataError, match=r"rank deficient"):
        arx_mimo(y, twin, 1, 2, 1, name="arm")


def test_order_and_experiment_errors(data):
    y, u = data
    with pytest.raises(ConfigError, match=r"'na': -1; expected an integer >= 0"):
        arx_mimo(y, u, -1, 1)
    with pytest.raises(DataError, match=r"experiment 'arm': 2 output and 1 input experiments"):
        arx_mimo([y, y], [u], 1, 1, name="arm")
    with pytest.raises(DataError, match=r"experiment\(s\) 2 have no more than 3 samples"):
        arx_mimo_sweep([y, y[:3]], [u, u[:3]], "1:3", name="arm")
    with pytest.raises(DataError, match=r"must be \(samples, channels\), got shapes \(2, 400, 2\)"):
        arx_mimo(y.reshape(2, 400, 2), u, 1, 1)
