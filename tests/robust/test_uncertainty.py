import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ModelError
from ilcbase.lti import freqresp
from robust.uncertainty import perturbed_plant
from robust.weights import uncertainty_weight

W = np.logspace(-2, 4, 61)
GN = ilcdata.load_model("thesis-g2r")          # nominal plant (4.11)
W2 = uncertainty_weight(0.01, 0.5, 2.0)        # (5.10), thesis values


def test_scalar_delta_is_the_thesis_simulation_plant():
    g = perturbed_plant(GN, W2, 0.5)  # Delta = 0.5, thesis sec. 5.5
    assert isinstance(g, control.TransferFunction)
    expected = (1 + 0.5 * freqresp(W2, W)) * freqresp(GN, W)
    np.testing.assert_allclose(freqresp(g, W), expected, rtol=1e-10)
    # The relative model error |G/Gn - 1| is bounded by |W2| for every |delta| <= 1.
    rel = np.abs(freqresp(g, W) / freqresp(GN, W) - 1)
    assert np.all(rel <= np.abs(freqresp(W2, W)) * (1 + 1e-12))


def test_dynamic_delta_state_space():
    delta = control.ss(control.tf([-0.8, 8.0], [1.0, 10.0]))  # all-pass-like, ||delta|| = 0.8
    g = perturbed_plant(control.ss(GN), W2, delta)
    assert isinstance(g, control.StateSpace)
    expected = (1 + freqresp(delta, W) * freqresp(W2, W)) * freqresp(GN, W)
    np.testing.assert_allclose(freqresp(g, W), expected, rtol=1e-8)


def test_delta_zero_gives_nominal_plant():
    np.testing.assert_allclose(freqresp(perturbed_plant(GN, W2, 0.0), W), freqresp(GN, W), rtol=1e-12)


@pytest.mark.parametrize(
    "delta, message",
    [
        (1.5, r"'delta' = 1.5 is outside the uncertainty set"),
        (0.5j, "must be real"),
        (np.nan, "expected a real number or a stable system"),
        (control.tf([2.0], [1.0, 1.0]), r"\|\|delta\|\|_inf = 2 > 1"),
        (control.tf([1.0], [1.0, -1.0]), "'delta' is unstable"),
        (control.tf([0.1], [1.0, 0.5], 0.01), "sample time"),
    ],
)
def test_delta_outside_the_model_set_is_rejected(delta, message):
    with pytest.raises(ModelError, match=message):
        perturbed_plant(GN, W2, delta)


def test_improper_weight_is_rejected():
    with pytest.raises(ModelError, match="W2 is improper"):
        perturbed_plant(GN, control.tf([1.0, 0.0], [1.0]), 0.5)
