"""Multi-input multi-output OE (sysid.mimo_pem): exact recovery of a coupled plant of our own,
the arm's 2x2 plant from a bundled encoder record (issue 14 acceptance), known integrators,
serialization and the errors."""

import control
import numpy as np
import pytest
from scipy.signal import lfilter

import ilcdata
from ilc.linearize import linearize
from ilcbase.errors import ConfigError, DataError
from ilcbase.lti import freqresp
from sysid.mimo_pem import MimoOEModel, MisoModel, oe_miso, oe_mimo
from sysid.mimo_record import read_mimo_record


def _db(a, b):
    return 20 * np.log10(np.abs(a) / np.abs(b))


def _q(num, den, dt):
    """B(q^-1) / A(q^-1) as a TransferFunction (coefficients in powers of q^-1, padded to one length)."""
    size = max(len(num), len(den))
    return control.tf(np.pad(num, (0, size - len(num))), np.pad(den, (0, size - len(den))), dt)


@pytest.fixture(scope="module")
def coupled():
    """A 2-in/2-out plant, row i = q^-1 B_ij / F_i with different poles per row, an integrator in G11 only."""
    dt = 0.01
    f1, f2 = [1.0, -1.2, 0.5], [1.0, -0.6]
    elements = [[_q([0, 0.5, -0.3], np.convolve(f1, [1, -1]), dt), _q([0, 0.2, 0.1], f1, dt)],
                [_q([0, 0.1, 0.05], f2, dt), _q([0, 1.0, 0.4], f2, dt)]]
    G = control.ss(control.tf([[e.num[0][0] for e in row] for row in elements],
                              [[e.den[0][0] for e in row] for row in elements], dt))
    rng = np.random.default_rng(7)
    u = np.repeat(rng.standard_normal((60, 2)), 10, axis=0)  # steps held 10 samples, from rest
    u[0] = 0.0
    y = control.forced_response(G, np.arange(u.shape[0]) * dt, u.T).outputs.T
    return G, y, u, dt


def test_recovers_noise_free_plant_exactly(coupled):
    G, y, u, dt = coupled
    model = oe_mimo(y, u, 2, 2, 1, integrators=[[1, 0], [0, 0]], dt=dt)
    omega = np.logspace(-1, np.log10(0.9 * np.pi / dt), 40)
    # noise-free data of the model's own structure: the minimum is the truth; LM stops at a
    # relative cost decrease of 1e-6, so the responses agree to far better than 1e-4
    np.testing.assert_allclose(freqresp(model.model, omega), freqresp(G, omega), rtol=1e-4)
    assert model.rows[0].integrators == (1, 0) and model.converged
    assert model.loss.max() < 1e-12 * np.mean(y ** 2)


def test_row_model_is_its_difference_equation(coupled):
    _, y, u, dt = coupled
    row = oe_miso(y[:, 1], u, 2, 1, 0, integrators=1, dt=dt)
    simulated = np.ravel(control.forced_response(row.model, np.arange(u.shape[0]) * dt, u.T).outputs)
    by_hand = sum(lfilter(row.b[j], row.denominator, u[:, j]) for j in range(2))
    np.testing.assert_allclose(simulated, by_hand, atol=1e-9 * np.max(np.abs(simulated)))


def test_arm_plant_from_encoder_record_meets_issue_14_bounds():
    """The direct route (measured u -> y) on the first 4 s of the bundled encoder record arm-square."""
    record = read_mimo_record(ilcdata.path("arm-square.csv"))
    y0, u0 = record.operating_point()
    n = 1000
    model = oe_mimo(record.y[:n] - y0, record.u[:n] - u0, 3, 2, 1, integrators=[[1, 0], [0, 1]], dt=record.dt,
                    name=record.name)
    omega = np.logspace(-1, np.log10(30.0), 60)
    truth = freqresp(linearize(q=y0), omega)
    error = np.abs(_db(freqresp(model.model, omega), truth))
    # issue 14: diagonal within 2 dB over 0.1-30 rad/s ...
    assert error[:, 0, 0].max() < 2.0 and error[:, 1, 1].max() < 2.0
    # ... and within 6 dB where the off-diagonal is above -20 dB of its row's diagonal
    for i, j in ((0, 1), (1, 0)):
        strong = _db(truth[:, i, j], truth[:, i, i]) > -20.0
        if strong.any():
            assert error[strong, i, j].max() < 6.0
    assert _db(truth[:, 0, 1], truth[:, 0, 0]).max() > -20.0  # the bound on G12 is not vacuous
    # the prediction error sits at the encoder's floor: differenced quantization of 0.01 deg
    # has variance 2 * 0.01^2 / 12 = 1.7e-5 deg^2
    assert model.loss.max() < 2.5e-5


def test_round_trip(coupled):
    _, y, u, dt = coupled
    model = oe_mimo(y, u, 2, 2, 0, integrators=[1, 0], dt=dt)
    again = MimoOEModel.from_dict(model.to_dict())
    assert again.to_dict() == model.to_dict()
    omega = np.logspace(-1, 1, 5)
    np.testing.assert_array_equal(freqresp(again.model, omega), freqresp(model.model, omega))
    assert isinstance(again.rows[0], MisoModel) and again.rows[0].integrators == (1, 1)


def test_bad_integrators_are_refused(coupled):
    _, y, u, dt = coupled
    with pytest.raises(ConfigError, match=r"'integrators': \[1, 0, 1\]; expected"):
        oe_mimo(y, u, 2, 2, 0, integrators=[1, 0, 1], dt=dt)
    with pytest.raises(ConfigError, match=r"'integrators': -1"):
        oe_mimo(y, u, 2, 2, 0, integrators=-1, dt=dt)


def test_bad_data_is_refused(coupled):
    _, y, u, dt = coupled
    with pytest.raises(DataError, match="experiment 'rig'"):
        oe_mimo([y, y], [u], 2, 2, 0, dt=dt, name="rig")
    bad = y.copy()
    bad[5, 1] = np.nan
    with pytest.raises(DataError, match="y2"):
        oe_mimo(bad, u, 2, 2, 0, dt=dt)
    with pytest.raises(DataError, match="samples"):
        oe_mimo(y[:10], u[:10], 3, 3, 0, dt=dt)
