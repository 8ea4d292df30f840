"""Inverse ZOH by matrix logarithm, negative real poles, inverse Tustin with prewarping."""

import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp
from sysid.d2c import d2c, discrete_to_continuous


def _rel_error(a, b, omega):
    fa, fb = freqresp(a, omega)[:, 0, 0], freqresp(b, omega)[:, 0, 0]
    return np.max(np.abs(fa - fb) / np.abs(fb))


def _random_stable(seed, n=6):
    rng = np.random.default_rng(seed)
    poles = np.r_[-rng.uniform(0.5, 50, n - 2), -3 + 20j, -3 - 20j]
    return control.ss(control.zpk(-rng.uniform(1, 40, n - 2), poles, 10.0))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_zoh_round_trip(seed):
    sysd = control.c2d(_random_stable(seed), 0.01, "zoh")
    sysc = d2c(sysd)
    assert isinstance(sysc, control.StateSpace) and sysc.dt == 0
    omega = np.logspace(-2, np.log10(0.99 * np.pi / 0.01), 200)
    # issue 2: c2d(d2c(sys)) round-trips to 1e-9
    assert _rel_error(control.c2d(sysc, 0.01, "zoh"), sysd, omega) < 1e-9


def test_zoh_round_trip_of_a_transfer_function():
    # low order with spread poles: a 6th-order TF at 10 ms already loses 5e-9 to its own coefficients
    sysd = control.tf([0.2, -0.1], [1.0, -0.5, 0.3, -0.1], 0.1)
    sysc = d2c(sysd)
    assert isinstance(sysc, control.TransferFunction) and sysc.dt == 0
    omega = np.linspace(0.01, 0.99 * np.pi / 0.1, 200)
    assert _rel_error(control.c2d(sysc, 0.1, "zoh"), sysd, omega) < 1e-9


def test_zoh_inverse_recovers_a_continuous_plant():
    G1 = ilcdata.load_model("thesis-g1")  # eq. (4.4), coefficients up to 8e17
    back = d2c(control.c2d(control.ss(G1), 0.004, "zoh"))
    assert _rel_error(back, G1, np.logspace(-2, 2.8, 100)) < 1e-9


def test_negative_real_pole_raises_and_names_tustin():
    G = control.zpk([-0.5], [-2, 5], 1, 0.1)
    with pytest.raises(ModelError, match=r"ZOH d2c: pole\(s\) z = -2 on the negative real axis .* use method='tustin'"):
        d2c(G)


def test_negative_real_pole_pair_matches_matlab():
    # MATLAB documentation, "Convert Discrete-Time System to Continuous Time":
    # d2c(zpk(-0.5, [-2, 5], 1, 0.1)) = 2.6663 (s^2 + 14.28 s + 780.9) / ((s - 16.09)(s^2 - 13.86 s + 1035)),
    # printed to 4-5 digits -> rtol 1e-3
    Gc = d2c(control.zpk([-0.5], [-2, 5], 1, 0.1), negative_real="pair")
    num, den = Gc.num[0][0], Gc.den[0][0]
    np.testing.assert_allclose(num / den[0], 2.6663 * np.array([1, 14.28, 780.9]), rtol=1e-3)
    np.testing.assert_allclose(den / den[0], np.polymul([1, -16.09], [1, -13.86, 1035]), rtol=1e-3)
    # the pole z = -2 became ln(2)/T +- j pi/T, and c2d brings the discrete system back exactly
    assert np.sort_complex(Gc.poles())[1] == pytest.approx(np.log(2) / 0.1 + 1j * np.pi / 0.1, rel=1e-12)
    Gd = control.zpk([-0.5], [-2, 5], 1, 0.1)
    z = np.exp(1j * np.linspace(0.1, 3.0, 30))
    np.testing.assert_allclose(control.c2d(Gc, 0.1)(z), Gd(z), rtol=1e-10)


def test_pairs_beside_an_integrator_and_a_stable_part():
    Gd = control.ss(control.zpk([0.3, -0.2], [1.0, -0.6, -0.45, 0.8], 0.5, 0.01))
    Gc = d2c(Gd, negative_real="pair")
    assert Gc.nstates == Gd.nstates + 2
    z = np.exp(1j * np.linspace(0.05, 3.0, 40))
    np.testing.assert_allclose(control.c2d(Gc, 0.01)(z), Gd(z), rtol=1e-9)


def test_tustin_matches_matlab_and_round_trips():
    # MATLAB documentation (same example): d2c(G, 'tustin') = 0.083333 (s + 60)(s - 20) / ((s - 60)(s - 13.33))
    Gc = d2c(control.zpk([-0.5], [-2, 5], 1, 0.1), "tustin")
    np.testing.assert_allclose(np.sort(Gc.zeros().real), [-60, 20], rtol=1e-9)
    np.testing.assert_allclose(np.sort(Gc.poles().real), [40 / 3, 60], rtol=1e-9)
    sysd = control.c2d(_random_stable(3), 0.01, "tustin")
    omega = np.logspace(-2, 2.4, 100)
    assert _rel_error(control.c2d(d2c(sysd, "tustin"), 0.01, "tustin"), sysd, omega) < 1e-9


def test_tustin_prewarp_inverts_python_control():
    G = _random_stable(4)
    sysd = control.c2d(G, 0.01, "tustin", prewarp_frequency=40.0)
    back = discrete_to_continuous(sysd, "tustin", prewarp=40.0)
    assert _rel_error(back, G, np.logspace(-1, 2.4, 100)) < 1e-9
    assert abs(back(40j) - G(40j)) / abs(G(40j)) < 1e-9


def test_errors():
    with pytest.raises(ModelError, match=r"ZOH d2c: a pole at z = 0 \(a pure delay\).* use method='tustin'"):
        d2c(control.tf([1], [1, 0], 0.1))
    with pytest.raises(ModelError, match=r"Tustin d2c: a pole at z = -1 maps to s = infinity"):
        d2c(control.tf([1], [1, 1], 0.1), "tustin")
    with pytest.raises(ModelError, match=r"'sys': already continuous"):
        d2c(control.tf([1], [1, 1]))
    with pytest.raises(ConfigError, match=r"'prewarp': 40 rad/s; expected 0 < w0 < pi/T = 31.4159"):
        d2c(control.tf([1], [1, -0.5], 0.1), "tustin", prewarp=40)
    with pytest.raises(ConfigError, match=r"'prewarp': only the Tustin method prewarps"):
        d2c(control.tf([1], [1, -0.5], 0.1), prewarp=1.0)
    with pytest.raises(ConfigError, match=r"'method': 'foh'; expected 'zoh' or 'tustin'"):
        d2c(control.tf([1], [1, -0.5], 0.1), "foh")


def test_negative_real_option_is_checked():
    with pytest.raises(ConfigError, match=r"'negative_real': 'drop'; expected 'error' or 'pair'"):
        d2c(control.tf([1], [1, -0.5], 0.1), negative_real="drop")


def test_link2_closed_loop_at_4ms_has_negative_real_poles():
    # G2's pair -206.9 +- 785.4j sits at the 785.4 rad/s Nyquist frequency of 4 ms sampling:
    # the sampled closed loop has two real poles near -0.44, so a same-order ZOH inverse fails
    # and the order-increasing one is needed (sysid.identify uses it).
    G2, C2 = ilcdata.load_model("thesis-g2"), ilcdata.load_model("thesis-pd-link2")
    T = control.feedback(control.c2d(control.ss(G2), 0.004) * control.ss(control.c2d(C2, 0.004, "tustin")), 1)
    with pytest.raises(ModelError, match=r"pole\(s\) z = -0.44\d+, -0.43\d+ on the negative real axis"):
        d2c(T)
    Tc = d2c(T, negative_real="pair")
    assert Tc.nstates == T.nstates + 2
    poles = np.asarray(Tc.poles())
    nyquist = poles[np.abs(poles.imag) > 700]
    assert nyquist.size == 4  # two pairs ln|z|/T +- j pi/T
    np.testing.assert_allclose(np.abs(nyquist.imag), np.pi / 0.004, rtol=1e-9)
    omega = np.logspace(-1, np.log10(700), 100)
    assert _rel_error(control.c2d(Tc, 0.004), T, omega) < 1e-9
