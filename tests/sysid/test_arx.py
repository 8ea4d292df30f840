"""ARX by QR and the one-factorization order sweep."""

import numpy as np
import pytest
import scipy.signal

from ilcbase.errors import ConfigError, DataError
from sysid.arx import ArxModel, ArxSweep, arx, arx_sweep, order_range

# A known discrete ARX system (poles 0.9, 0.5 +- 0.3j, -0.4), nk = 1
A_TRUE = np.real(np.poly([0.9, 0.5 + 0.3j, 0.5 - 0.3j, -0.4]))
B_TRUE = np.array([1.0, 0.5, -0.2, 0.1])


def _data(n=3000, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    y = scipy.signal.lfilter(np.r_[0.0, B_TRUE], A_TRUE, u) + noise * rng.standard_normal(n)
    return y, u


def _reference_fit(y, u, na, nb, nk):
    """Independent least squares on explicitly built rows t0..N-1, t0 = max(na, nb + nk - 1)."""
    t0 = max(na, nb + nk - 1)
    rows = [np.r_[[-y[t - i] for i in range(1, na + 1)], [u[t - nk - j] for j in range(nb)]]
            for t in range(t0, y.size)]
    phi = np.array(rows)
    theta, res, *_ = np.linalg.lstsq(phi, y[t0:], rcond=None)
    return theta, phi, y[t0:] - phi @ theta


def test_noise_free_arx_system_recovered_to_1e_8():
    y, u = _data()
    model = arx(y, u, 4, 4, 1, dt=0.004)
    # acceptance: coefficients recovered to 1e-8
    np.testing.assert_allclose(model.a, A_TRUE, rtol=0, atol=1e-8)
    np.testing.assert_allclose(model.b, B_TRUE, rtol=0, atol=1e-8)
    assert model.loss < 1e-20


def test_delay_and_unequal_orders():
    rng = np.random.default_rng(1)
    u = rng.standard_normal(2000)
    a, b = [1.0, -0.7], [0.0, 0.0, 2.0, -1.0]  # nk = 2, nb = 2, na = 1
    y = scipy.signal.lfilter(b, a, u)
    model = arx(y, u, 1, 2, 2)
    np.testing.assert_allclose(model.a, a, atol=1e-10)
    np.testing.assert_allclose(model.b, [2.0, -1.0], atol=1e-10)
    z = np.exp(0.3j)
    assert model.model(z) == pytest.approx((2 * z**-2 - z**-3) / (1 - 0.7 * z**-1), rel=1e-9)


def test_arx_matches_an_independent_least_squares_on_the_same_rows():
    y, u = _data(600, noise=0.05, seed=2)
    theta, phi, residual = _reference_fit(y, u, 3, 2, 1)
    model = arx(y, u, 3, 2, 1)
    np.testing.assert_allclose(model.parameters, theta, rtol=1e-10)
    assert model.rows == phi.shape[0]
    assert model.loss == pytest.approx(np.mean(residual**2), rel=1e-10)
    variance = residual @ residual / (phi.shape[0] - phi.shape[1])
    np.testing.assert_allclose(model.covariance, variance * np.linalg.inv(phi.T @ phi), rtol=1e-8)


def test_sweep_equals_separate_fits_of_every_order():
    y, u = _data(2000, noise=0.05, seed=4)
    sweep = arx_sweep(y, u, range(1, 16))
    assert sweep.orders == tuple(range(1, 16))
    for n in sweep.orders:
        single = arx(y, u, n, n, 1)
        np.testing.assert_allclose(sweep[n].parameters, single.parameters, rtol=1e-9, atol=1e-12)
        assert sweep[n].rows == single.rows and sweep[n].loss == pytest.approx(single.loss, rel=1e-9)
        np.testing.assert_allclose(sweep[n].covariance, single.covariance, rtol=1e-7, atol=1e-16)


def test_sweep_on_real_robot_arm_data(shared_file):
    data = np.loadtxt(shared_file("data/daisy-robot-arm.csv"), delimiter=",", skiprows=1)  # DaISy 96-009
    u, y = data[:, 0], data[:, 1]
    sweep = arx_sweep(y, u, "1:10", name="daisy-robot-arm.csv")
    for n in (1, 4, 10):
        theta, *_ = _reference_fit(y, u, n, n, 1)
        np.testing.assert_allclose(sweep[n].parameters, theta, rtol=1e-7, atol=1e-9)
    assert sweep[10].loss < sweep[1].loss  # more parameters never fit the same rows worse


def test_result_round_trips_exactly():
    y, u = _data(500, noise=0.1)
    sweep = arx_sweep(y, u, "2:4", dt=0.004)
    back = ArxSweep.from_dict(sweep.to_dict())
    assert back.to_dict() == sweep.to_dict()
    model = ArxModel.from_dict(sweep[3].to_dict())
    np.testing.assert_array_equal(model.covariance, sweep[3].covariance)
    assert model.model.dt == 0.004


def test_fewer_samples_than_parameters():
    y, u = _data(20)
    with pytest.raises(DataError, match=r"experiment 'short.csv': 20 samples give 12 regression rows for "
                                        r"na=nb=8, nk=1, not more than its 16 parameters; expected at least 25"):
        arx_sweep(y, u, "3:8", name="short.csv")


def test_constant_input_is_rank_deficient():
    y = np.random.default_rng(0).standard_normal(100)
    with pytest.raises(DataError, match=r"experiment 'flat.csv': input 'r' is constant \(15 at every row\), so the "
                                        r"ARX regressor is rank deficient"):
        arx(y, np.full(100, 15.0), 2, 2, 1, name="flat.csv", labels=("y", "r"))


def test_noise_free_data_above_the_true_order_is_rank_deficient():
    y, u = _data(1000)
    with pytest.raises(DataError, match=r"rank deficient for orders 5, 6 .*the highest order the data support is 4"):
        arx_sweep(y, u, "2:6")


@pytest.mark.parametrize("spec, message", [
    ("9:3", r"'orders': range '9:3' is empty \(LOW 9 > HIGH 3\); expected LOW:HIGH with LOW <= HIGH"),
    ("a:b", r"'orders': 'a:b'; expected LOW:HIGH such as 3:15"),
    ("0:3", r"'orders': '0:3'; expected positive integer orders"),
])
def test_bad_order_ranges(spec, message):
    with pytest.raises(ConfigError, match=message):
        order_range(spec)


def test_order_range_forms():
    assert order_range("3:15") == tuple(range(3, 16))
    assert order_range(4) == (4,) and order_range([5, 3, 3]) == (3, 5)
    with pytest.raises(ConfigError, match=r"order 7 is not in the sweep; it holds 2..4"):
        arx_sweep(*_data(300, noise=0.1), "2:4")[7]


def test_bad_arx_arguments():
    y, u = _data(200, noise=0.1)
    with pytest.raises(ConfigError, match=r"'nb': 0; expected an integer >= 1"):
        arx(y, u, 2, 0, 1)
    with pytest.raises(ConfigError, match=r"'nk': 0; expected an integer >= 1 for a sweep"):
        arx_sweep(y, u, "1:3", nk=0)
    with pytest.raises(DataError, match=r"experiment 'x.csv': 'y' has 200 samples, 'u' 199; expected equal lengths"):
        arx(y, u[:-1], 2, 2, name="x.csv")
    with pytest.raises(DataError, match=r"experiment 'data': 'y' and 'u' must be 1-D"):
        arx(y[:, None], u, 2, 2)
    bad = y.copy()
    bad[17] = np.nan
    with pytest.raises(DataError, match=r"column 'y' has non-finite samples from row 18"):
        arx(bad, u, 2, 2)
    with pytest.raises(ConfigError, match=r"'dt': -1.0; expected a positive sample time"):
        arx(y, u, 2, 2, dt=-1.0)


def test_single_fit_above_the_true_order_is_rank_deficient():
    y, u = _data(1000)
    with pytest.raises(DataError, match=r"the regressor of order na=6, nb=6, nk=1 is rank deficient"):
        arx(y, u, 6, 6, 1)
