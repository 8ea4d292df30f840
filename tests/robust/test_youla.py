import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ModelError
from ilcbase.lti import freqresp, is_stable
from robust.coprime import coprime_factors
from robust.lft import lft_lower, lft_upper
from robust.stability import check_stabilizing
from robust.youla import generalized_plant, m1_interconnection, youla_controller, youla_parameter

W = np.logspace(-2, 4, 300)
GN = ilcdata.load_model("thesis-g2r")
C_THESIS = ilcdata.load_model("thesis-controller")
W1, W2 = ilcdata.load_model("thesis-w1"), ilcdata.load_model("thesis-w2")


def _r(sys):
    return freqresp(sys, W)[:, 0, 0]


def test_thesis_controller_round_trips_through_q():
    f = coprime_factors(GN)
    Q = youla_parameter(f, C_THESIS)
    assert is_stable(Q) and Q.nstates == 7                         # n(Gn) + n(C)
    np.testing.assert_allclose(_r(Q), _r(C_THESIS) / (1 + _r(GN) * _r(C_THESIS)), rtol=1e-9)  # IMC, sec. 5.5
    back = youla_controller(f, Q)
    np.testing.assert_allclose(_r(back), _r(C_THESIS), rtol=1e-9)
    assert back.nstates == 4                                        # the cancellations are removed


def test_every_stable_q_stabilizes_an_unstable_plant():
    G = control.tf([1.0, 2.0, 3.0], [1.0, -1.0, -2.0, 0.5])
    f = coprime_factors(G, "lqr")
    for Q in (control.tf([0.0], [1.0]), control.tf([0.3, 1.0], [1.0, 4.0]), control.tf([-5.0], [1.0, 0.5])):
        C = youla_controller(f, Q)
        check_stabilizing(C, G)                       # raises if not
        # S = N2 (Y - N1 Q) and T = N1 (X + N2 Q): the closed loop is affine in Q.
        L = _r(C) * _r(G)
        np.testing.assert_allclose(1 / (1 + L), _r(f.N2) * (_r(f.Y) - _r(f.N1) * _r(Q)), rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(_r(youla_parameter(f, C)), _r(Q), rtol=1e-7, atol=1e-12)


def test_generalized_plant_is_eq_5_8_and_closes_to_m1():
    f = coprime_factors(GN)
    MQ = generalized_plant(f, W1, W2)
    assert (MQ.noutputs, MQ.ninputs, MQ.nstates) == (3, 3, 5)       # n(W1) + n(W2) + n(Gn)
    r = freqresp(MQ, W)
    np.testing.assert_allclose(r[:, 0, :2], 0.0, atol=1e-12)        # X = 0
    np.testing.assert_allclose(r[:, 0, 2], _r(W2), rtol=1e-10)
    np.testing.assert_allclose(r[:, 1, 1], _r(W1), rtol=1e-10)
    np.testing.assert_allclose(r[:, 2, 1], _r(GN), rtol=1e-10)
    Q = youla_parameter(f, C_THESIS)
    M1 = freqresp(m1_interconnection(f, Q, W1, W2), W)
    L = _r(C_THESIS) * _r(GN)
    S, T = 1 / (1 + L), L / (1 + L)
    np.testing.assert_allclose(M1[:, 0, 1], _r(W2) * T, rtol=1e-8)  # (5.5)
    np.testing.assert_allclose(M1[:, 1, 1], _r(W1) * S, rtol=1e-8)
    np.testing.assert_allclose(M1[:, :, 0], -M1[:, :, 1], rtol=1e-12)
    # (5.6): F_u(M1, Delta) = W1 S / (1 + Delta W2 T)
    delta = 0.5
    np.testing.assert_allclose(lft_upper(M1, np.array([[delta]]))[:, 0, 0],
                               _r(W1) * S / (1 + delta * _r(W2) * T), rtol=1e-10)
    np.testing.assert_allclose(lft_lower(freqresp(MQ, W), freqresp(Q, W)), M1, rtol=1e-8, atol=1e-14)


def test_errors():
    f = coprime_factors(GN)
    with pytest.raises(ModelError, match="'Q' is unstable"):
        youla_controller(f, control.tf([1.0], [1.0, -2.0]))
    with pytest.raises(ModelError, match="C does not stabilize the plant"):
        youla_parameter(f, control.tf([-10.0], [1.0]))
    with pytest.raises(ModelError, match="improper controller"):
        youla_controller(coprime_factors(control.tf([2.0, 1.0], [1.0, 3.0])), 0.5)
    with pytest.raises(ModelError, match="W2 is improper"):
        generalized_plant(f, W1, control.tf([1.0, 0.0], [1.0]))
