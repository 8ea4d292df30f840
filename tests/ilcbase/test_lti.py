import control
import numpy as np
import pytest

from ilcbase.errors import ModelError
from ilcbase.lti import as_lti, as_statespace, check_siso, freqresp, is_stable, sample_time


def test_freqresp_matches_python_control_for_tf_and_ss():
    g = control.tf([0.125, 670.3, 2.85e4, 4.994e7, 1.491e9], [1, 478.6, 6.871e5, 4.305e7, 3.789e8, 2.724e8])
    w = np.logspace(-2, 4, 301)
    expected = np.array([g(1j * wi) for wi in w])
    np.testing.assert_allclose(freqresp(g, w)[:, 0, 0], expected, rtol=1e-12)
    # A state-space realization of the same system: agreement limited by the realization's
    # conditioning (coefficients up to 1e9), not by the kernel.
    np.testing.assert_allclose(freqresp(control.ss(g), w)[:, 0, 0], expected, rtol=1e-8)


def test_freqresp_discrete_and_mimo_shapes():
    rng = np.random.default_rng(1)
    sys = control.drss(4, 2, 3)
    sys = control.ss(sys.A, sys.B, sys.C, sys.D, 0.01)
    w = np.linspace(0.1, 300, 50)
    resp = freqresp(sys, w)
    assert resp.shape == (50, 2, 3)
    z = np.exp(1j * w[7] * 0.01)
    np.testing.assert_allclose(resp[7], sys(z), rtol=1e-10)
    del rng


def test_freqresp_rejects_nonfinite_frequencies():
    with pytest.raises(ModelError, match="'omega'.*finite"):
        freqresp(control.tf([1], [1, 1]), [1.0, np.inf])


def test_validators():
    assert as_lti(2.0).dcgain() == 2.0
    with pytest.raises(ModelError, match="'plant': expected a python-control .* got list"):
        as_lti([1, 2], "plant")
    with pytest.raises(ModelError, match="'G': expected a SISO system, got 2 outputs x 1 inputs"):
        check_siso(control.ss([[-1.0]], [[1.0]], [[1.0], [2.0]], [[0.0], [0.0]]), "G")
    assert isinstance(as_statespace(control.tf([1], [1, 2])), control.StateSpace)
    assert sample_time(control.tf([1], [1, 0.5], True)) == 1.0


def test_is_stable_continuous_and_discrete():
    assert is_stable(control.tf([1], [1, 0.789]))
    assert not is_stable(control.tf([1], [1, 0.0]))
    assert is_stable(control.tf([1], [1, -0.5], 0.004))
    assert not is_stable(control.tf([1], [1, -1.0], 0.004))


def test_non_finite_coefficients_are_named():
    with pytest.raises(ModelError, match=r"'T': num\[0\]\[0\] has non-finite value nan at index 1"):
        as_lti(control.tf([1.0, np.nan], [1.0, 2.0]), "T")
    with pytest.raises(ModelError, match=r"'G': B has non-finite value inf at index 0"):
        as_statespace(control.ss([[-1.0]], [[np.inf]], [[1.0]], [[0.0]]), "G")


def test_improper_system_is_named_as_improper_not_as_a_realization_failure():
    with pytest.raises(ModelError, match=r"'T' is improper: entry \(0, 0\) has numerator degree 2 > denominator degree 1"):
        as_statespace(control.tf([1.0, 0.0, 1.0], [1.0, 3.0]), "T")
