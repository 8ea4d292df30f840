import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp
from robust.weights import W1_PRESETS, check_weight, parse_weight, performance_weight, uncertainty_weight

W = np.logspace(-3, 5, 81)


def test_uncertainty_weight_is_eq_5_10_and_matches_thesis_w2():
    w2 = uncertainty_weight(tau=0.01, r0=0.5, rinf=2.0)
    reference = ilcdata.load_model("thesis-w2")  # (0.01 s + 0.5)/(0.005 s + 1), thesis sec. 5.4
    np.testing.assert_allclose(freqresp(w2, W), freqresp(reference, W), rtol=1e-14)
    # The parameters mean what (5.10) says: |W2(0)| = r0, |W2(inf)| = rinf, and the relative
    # uncertainty reaches 100 % near 1/tau (exactly there for these values: |0.5+1j| / |1+0.5j| = 1).
    assert abs(freqresp(w2, [0.0])[0, 0, 0]) == pytest.approx(0.5, rel=1e-14)
    assert abs(freqresp(w2, [1e9])[0, 0, 0]) == pytest.approx(2.0, rel=1e-6)
    assert abs(freqresp(w2, [100.0])[0, 0, 0]) == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize("bad", [{"tau": 0.0}, {"r0": -0.5}, {"rinf": np.inf}, {"tau": "a"}])
def test_uncertainty_weight_rejects_nonpositive_parameters(bad):
    args = {"tau": 0.01, "r0": 0.5, "rinf": 2.0, **bad}
    key = next(iter(bad))
    with pytest.raises(ConfigError, match=f"'{key}' must be a positive finite number"):
        uncertainty_weight(**args)


@pytest.mark.parametrize("preset, model", [("thesis", "thesis-w1"), ("unity", "thesis-w1-unity"),
                                           ("high", "thesis-w1-high")])
def test_performance_presets_match_bundled_thesis_weights(preset, model):
    np.testing.assert_allclose(freqresp(performance_weight(preset), W), freqresp(ilcdata.load_model(model), W),
                               rtol=1e-14)
    assert preset in W1_PRESETS


def test_parse_weight_accepts_keywords_expressions_and_presets():
    w2 = uncertainty_weight(0.01, 0.5, 2.0)
    for spec in ("tau=0.01,r0=0.5,rinf=2", " rinf = 2, tau=0.01 ,r0=0.5 ", "(0.01s+0.5)/(0.005s+1)"):
        np.testing.assert_allclose(freqresp(parse_weight(spec), W), freqresp(w2, W), rtol=1e-14)
    np.testing.assert_allclose(freqresp(parse_weight("thesis"), W), freqresp(performance_weight(), W))
    assert parse_weight("1").dcgain() == 1.0


@pytest.mark.parametrize(
    "spec, error, message",
    [
        ("tau=0.01,r0=0.5", ConfigError, "missing rinf"),
        ("tau=0.01,r0=0.5,rinf=2,k=1", ConfigError, "unknown parameter 'k'"),
        ("tau=0.01,tau=0.02,r0=0.5,rinf=2", ConfigError, "'tau' given twice"),
        ("tau=0.01,r0=half,rinf=2", ConfigError, "r0='half' is not a number"),
        ("tau=0.01,r0,rinf=2", ConfigError, "item .r0. is not of the form key=value"),
        ("", ConfigError, "expected a weight"),
        ("(0.01s+0.5)", ModelError, r"--w2 is improper \(numerator degree 1 > denominator degree 0\)"),
        ("1/(s-1)", ModelError, r"--w2 has poles \[\(1\+0j\)\] outside the stability region"),
        ("0", ModelError, "identically zero"),
        ("(s+1", ConfigError, "column 5"),
    ],
)
def test_parse_weight_errors(spec, error, message):
    with pytest.raises(error, match=message):
        parse_weight(spec, name="--w2")


def test_check_weight_rejects_mimo_and_improper_state_space():
    with pytest.raises(ModelError, match="'W1': expected a SISO system"):
        check_weight(control.ss(-1.0, [[1.0, 1.0]], 1.0, [[0.0, 0.0]]), "W1")
    assert check_weight(control.ss(-1.0, 1.0, 1.0, 0.0), "W1").nstates == 1
