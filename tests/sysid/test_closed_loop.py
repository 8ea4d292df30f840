"""The indirect method (4.1) in state space, and the direct method."""

import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ModelError
from ilcbase.lti import freqresp
from sysid.closed_loop import IndirectResult, direct, indirect
from sysid.controller import PDController
from sysid.excitation import square_wave
from sysid.rig import VirtualRig

OMEGA = np.logspace(-1, 2.5, 60)


def _rel(a, b, omega):
    fa, fb = freqresp(a, omega)[:, 0, 0], freqresp(b, omega)[:, 0, 0]
    return np.max(np.abs(fa / fb - 1))


def test_indirect_recovers_the_discrete_plant_exactly():
    G, pd = ilcdata.load_model("thesis-g2"), PDController(1.5, 0.1, 30.0)
    Gd = control.c2d(control.ss(G), 0.004)
    Cd = pd.discrete(0.004)
    T = control.feedback(Gd * control.ss(Cd), 1)
    result = indirect(T, Cd)
    # T/(1-T) C^-1 has 7 states; the controller's pole and zero cancel exactly -> G(z), 5 states
    assert result.order_before == 7 and result.order == 5
    assert _rel(result.system, Gd, OMEGA) < 1e-9
    assert result.residual < 1e-10


def test_indirect_in_continuous_time_on_the_ill_scaled_link1_plant():
    G1 = ilcdata.load_model("thesis-g1")  # eq. (4.4): coefficients from 3.3 to 7.9e17
    C1 = ilcdata.load_model("thesis-pd-link1")
    T = control.feedback(control.ss(G1) * control.ss(C1), 1)
    result = indirect(T, C1)
    assert result.order == 9
    assert _rel(result.system, G1, OMEGA) < 1e-8
    np.testing.assert_allclose(np.sort_complex(result.system.poles()), np.sort_complex(G1.poles()), rtol=1e-7)


def test_indirect_errors():
    Cd = PDController(1.5, 0.1, 30.0).discrete(0.004)
    T = control.tf([0.1], [1, -0.8], 0.004)
    with pytest.raises(ModelError, match=r"'C': sample time 0.0 s but 'T' has 0.004 s; expected the same domain"):
        indirect(T, PDController(1.5, 0.1, 30.0).continuous())
    with pytest.raises(ModelError, match=r"'T': feedthrough 1 makes 1 - T strictly proper"):
        indirect(control.tf([1, 0], [1, -0.5], 0.004), Cd)
    with pytest.raises(ModelError, match=r"'C': strictly proper, so 1/C is improper"):
        indirect(T, control.tf([0.1], [1, -0.5], 0.004))


def test_result_round_trip():
    Cd = PDController(1.5, 0.1, 30.0).discrete(0.004)
    result = indirect(control.tf([0.1, 0.05], [1, -1.1, 0.3], 0.004), Cd)
    back = IndirectResult.from_dict(result.to_dict())
    assert back.to_dict() == result.to_dict()


def test_direct_method_on_noise_free_data():
    G = ilcdata.load_model("thesis-g2")
    rec = VirtualRig(G, PDController(1.5, 0.1, 30.0)).run(square_wave(4.0, 0.004)[1])
    model = direct(rec, 5)
    Gd = control.c2d(control.ss(G), 0.004)
    # noise-free closed-loop data: no feedback bias, the ARX plant is G(z) itself
    assert _rel(model.model, Gd, OMEGA) < 1e-6


def test_cancellation_order_does_not_depend_on_the_realization():
    # another machine rounds differently; a random orthogonal change of T's coordinates does the
    # same here. The order comes from Hankel singular values (invariants), relative tolerance 1e-13
    G, pd = ilcdata.load_model("thesis-g2"), PDController(1.5, 0.1, 30.0)
    Gd = control.c2d(control.ss(G), 0.004)
    Cd = pd.discrete(0.004)
    T = control.feedback(Gd * control.ss(Cd), 1)
    rng = np.random.default_rng(0)
    for _ in range(20):
        Q, _ = np.linalg.qr(rng.standard_normal((T.nstates, T.nstates)))
        moved = control.ss(Q.T @ T.A @ Q, Q.T @ T.B, T.C @ Q, T.D, T.dt)
        result = indirect(moved, Cd)
        assert result.order == 5
        # the cancelled states are at rounding level, the kept ones far above the tolerance
        assert result.hsv[5] < 1e-14 and result.hsv[4] > 1e-12
        assert _rel(result.system, Gd, OMEGA) < 1e-9 and result.bound < 1e-14


def test_unstable_controller_poles_cancel_too():
    # a PI controller's pole at z = 1 (integral action) is cancelled the same way
    G = control.c2d(control.ss(control.tf([5.0], [1.0, 3.0, 2.0])), 0.004)
    C = control.c2d(control.tf([2.0, 1.0], [1.0, 0.0]), 0.004, "tustin")   # 2 + 1/s
    T = control.feedback(G * control.ss(C), 1)
    result = indirect(T, C)
    assert result.order == 2 and _rel(result.system, G, OMEGA) < 1e-8
