import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp
from robust.bilinear import tustin, w_frequency, w_plane, z_frequency

DT = 0.004


def test_tustin_is_python_controls_bilinear_map():
    G = ilcdata.load_model("thesis-controller")
    w = np.linspace(1.0, np.pi / DT * 0.999, 300)
    ours, theirs = freqresp(tustin(G, DT), w), freqresp(control.c2d(G, DT, "tustin"), w)
    # the thesis controller's coefficients reach 6e8: python-control's canonical form loses ~1e-10
    np.testing.assert_allclose(ours, theirs, rtol=1e-8)


def test_prewarped_map_is_exact_at_the_prewarp_frequency():
    G = ilcdata.load_model("thesis-w2")
    Gd = tustin(G, DT, prewarp=300.0)
    assert abs(freqresp(Gd, [300.0])[0, 0, 0] / freqresp(G, [300.0])[0, 0, 0] - 1) < 1e-12


def test_w_plane_image_has_the_discrete_response_at_the_mapped_frequency(random_stable):
    rng = np.random.default_rng(3)
    Gd = random_stable(rng, 4, 1, 1, dt=DT)
    omega = np.linspace(0.5, 0.999 * np.pi / DT, 200)
    Gw = w_plane(Gd)
    assert control.isctime(Gw, strict=True)
    np.testing.assert_allclose(freqresp(Gw, w_frequency(omega, DT)), freqresp(Gd, omega), rtol=1e-10)
    # the images of the stability regions: |z| < 1 <-> Re w < 0
    assert np.all(np.linalg.eigvals(Gw.A).real < 0)
    np.testing.assert_allclose(z_frequency(w_frequency(omega, DT), DT), omega, rtol=1e-14)


def test_w_plane_undoes_tustin():
    G = ilcdata.load_model("thesis-g2r")
    w = np.logspace(-2, 5, 100)
    np.testing.assert_allclose(freqresp(w_plane(tustin(G, DT)), w), freqresp(G, w), rtol=1e-10)


def test_static_gains_and_bad_inputs():
    assert tustin(control.tf([2.0], [1.0]), DT).D[0, 0] == 2.0
    with pytest.raises(ModelError, match="pole at z = -1"):
        w_plane(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], DT))
    with pytest.raises(ModelError, match="pole at s = 500"):
        tustin(control.tf([1.0], [1.0, -500.0]), DT)
    with pytest.raises(ModelError, match="expected a discrete-time system"):
        w_plane(control.tf([1.0], [1.0, 1.0]))
    with pytest.raises(ConfigError, match="'dt': expected a positive sample time"):
        tustin(control.tf([1.0], [1.0, 1.0]), -1.0)


def test_a_badly_scaled_realization_has_no_false_pole_at_2_over_T(random_stable):
    # SB10AD's controllers come scaled over many decades; the raw cond(cI - A) then passes
    # 1e13 and the map took c = 2/T for a pole (issue 14: "K has a pole at s = 500")
    G = random_stable(np.random.default_rng(14), 4, 2, 2)
    S = np.diag([1e-6, 1e-2, 1e2, 1e6])
    Gb = control.ss(np.linalg.solve(S, G.A @ S), np.linalg.solve(S, G.B), G.C @ S, G.D)
    assert np.linalg.cond(2.0 / DT * np.eye(4) - Gb.A) > 1.0 / (1e3 * np.finfo(float).eps)
    w = np.logspace(-1, np.log10(0.999 * np.pi / DT), 60)
    np.testing.assert_allclose(freqresp(tustin(Gb, DT), w), freqresp(tustin(G, DT), w), rtol=1e-9)
    # returned in the given coordinates: the same similarity relates the two discrete realizations
    np.testing.assert_allclose(tustin(Gb, DT).A, np.linalg.solve(S, tustin(G, DT).A @ S), rtol=1e-9, atol=1e-12)
