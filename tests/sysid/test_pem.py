"""OE and BJ by prediction-error minimization (MATLAB oe, bj)."""

import numpy as np
import pytest
import scipy.signal

from ilcbase.errors import ConfigError, DataError
from sysid.pem import PolynomialModel, _stable, bj, oe, oe_input_parameter, pem_residuals

# a known discrete system: poles 0.9, 0.5 +- 0.3j; B = q^-1 (1 + 0.5 q^-1)
F_TRUE = np.real(np.poly([0.9, 0.5 + 0.3j, 0.5 - 0.3j]))
B_TRUE = np.array([1.0, 0.5])


def _data(n=3000, seed=0):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    return u, scipy.signal.lfilter(np.r_[0.0, B_TRUE], F_TRUE, u), rng


def test_oe_recovers_the_system_from_white_output_noise():
    u, y0, rng = _data()
    y = y0 + 0.5 * rng.standard_normal(u.size)
    model = oe(y, u, 2, 3, 1, dt=0.004)
    # OE is consistent for white output noise; 3000 samples at SNR ~ 2: a few percent
    np.testing.assert_allclose(model.f, F_TRUE, atol=0.02)
    np.testing.assert_allclose(model.b, B_TRUE, atol=0.05)
    assert model.converged and model.structure == "oe" and model.order == (2, 3, 1)
    assert model.loss == pytest.approx(0.25, rel=0.1)   # the noise variance
    assert model.model.dt == 0.004
    np.testing.assert_allclose(pem_residuals(model, y, u), y - scipy.signal.lfilter(np.r_[0, model.b], model.f, u))


def test_oe_is_exact_on_noise_free_data_where_arx_is_also_exact():
    u, y, _ = _data(800)
    model = oe(y, u, 2, 3, 1)
    np.testing.assert_allclose(model.f, F_TRUE, atol=1e-7)
    np.testing.assert_allclose(model.b, B_TRUE, atol=1e-7)


def test_bj_recovers_the_noise_model_too():
    u, y0, rng = _data(4000, seed=1)
    e = scipy.signal.lfilter([1.0, 0.5], [1.0, -0.8], 0.3 * rng.standard_normal(u.size))
    model = bj(y0 + e, u, 2, 1, 1, 3, 1)
    np.testing.assert_allclose(model.f, F_TRUE, atol=0.02)
    np.testing.assert_allclose(model.c, [1.0, 0.5], atol=0.05)
    np.testing.assert_allclose(model.d, [1.0, -0.8], atol=0.05)
    # the prediction errors of the right noise model are white with the innovations' variance
    assert model.loss == pytest.approx(0.09, rel=0.1)
    assert model.order == (2, 1, 1, 3, 1) and model.n_parameters == 7


def test_oe_fits_a_transfer_function_the_equation_error_biases():
    # slow poles (|z| up to 0.995) and white measurement noise: ARX's equation error is biased
    from sysid.arx import arx

    rng = np.random.default_rng(4)
    f = np.real(np.poly([0.995, 0.97]))
    u = np.repeat(rng.choice([-1.0, 1.0], 60), 100)
    y0 = scipy.signal.lfilter([0.0, 1e-3, 9e-4], f, u)
    y = y0 + 0.02 * np.std(y0) * rng.standard_normal(u.size)
    sim_oe = scipy.signal.lfilter(np.r_[0, oe(y, u, 2, 2, 1).b], oe(y, u, 2, 2, 1).f, u)
    a = arx(y, u, 2, 2, 1)
    sim_arx = scipy.signal.lfilter(np.r_[0, a.b], a.a, u)
    assert np.linalg.norm(sim_oe - y0) < 0.3 * np.linalg.norm(sim_arx - y0)


def test_warm_start_and_round_trip():
    u, y0, rng = _data(1500, seed=2)
    y = y0 + 0.1 * rng.standard_normal(u.size)
    cold = oe(y, u, 2, 3, 1)
    warm = oe(y, u, 2, 3, 1, initial=cold)
    assert warm.loss <= cold.loss * (1 + 1e-9) and warm.iterations <= 2
    back = PolynomialModel.from_dict(cold.to_dict())
    assert back.to_dict() == cold.to_dict()
    with pytest.raises(ConfigError, match=r"'initial': an oe model of orders \(2, 3, 1\); expected an OE model of "
                                          r"orders \(3, 3, 1\)"):
        oe(y, u, 3, 3, 1, initial=cold)


def test_input_parameter_is_estimated_with_the_polynomials():
    # y = B/F (u - p s): a Coulomb-like offset of level p = 0.4 on a sign signal s
    u, _, rng = _data(3000, seed=5)
    s = np.sign(np.sin(np.arange(u.size) / 37.0))
    y = scipy.signal.lfilter(np.r_[0.0, B_TRUE], F_TRUE, u - 0.4 * s) + 0.05 * rng.standard_normal(u.size)
    # refined from a start near the answer (sysid.candidates.estimate_friction profiles the loss for it)
    model, p = oe_input_parameter(y, lambda p: (u - p * s, -s), 0.5, 2, 3, 1)
    assert p == pytest.approx(0.4, abs=0.01)
    np.testing.assert_allclose(model.f, F_TRUE, atol=0.01)
    assert model.loss == pytest.approx(0.05 ** 2, rel=0.1)


def test_schur_cohn_stability_test_agrees_with_the_roots():
    rng = np.random.default_rng(7)
    for _ in range(500):
        roots = rng.uniform(0.1, 1.3, 6) * np.exp(1j * rng.uniform(0, np.pi, 6))
        poly = np.real(np.poly(np.r_[roots[:3], np.conj(roots[:3])]))
        assert _stable(poly) == bool(np.all(np.abs(np.roots(poly)) < 1 - 1e-9))


def test_bad_arguments():
    u, y, _ = _data(100)
    with pytest.raises(ConfigError, match=r"'nb': 0; expected an integer >= 1"):
        oe(y, u, 0, 2)
    with pytest.raises(ConfigError, match=r"'nd': -1; expected an integer >= 0"):
        bj(y, u, 1, 1, -1, 1)
    with pytest.raises(DataError, match=r"experiment 'short.csv': 20 samples for 12 parameters; expected more than "
                                        r"24 samples"):
        oe(y[:20], u[:20], 6, 6, name="short.csv")
    with pytest.raises(DataError, match=r"experiment 'data': 'y' has 100 samples, 'u' 99"):
        oe(y, u[:-1], 2, 2)
