"""Multi-channel identification: G = T (I - T)^-1 C^-1 with a scale-aware cancellation, set-point
following per output, coupling measures, and the whole chain on a linear 2 x 2 rig."""

import control
import numpy as np
import pytest

import ilcdata
from ilc.linearize import linearize
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp
from sysid.closed_loop import indirect
from sysid.controller import PDController
from sysid.mimo import (
    Coupling, MimoIdentification, MimoIndirectResult, controller_system, coupling, identify_mimo, indirect_mimo,
    record_controllers, setpoint_following_mimo,
)
from sysid.mimo_pem import MimoOEModel
from sysid.mimo_record import read_mimo_record
from sysid.nonlinear_rig import NonlinearPlant, NonlinearRig

DT = 0.004
PDS = (PDController(1.0, 0.25, 20.0), PDController(0.6, 0.08, 30.0))
# A coupled 2 x 2 mechanical plant (deg/V): x'' = M^-1 (K u - B x'), inertia with off-diagonal terms
MINV = np.linalg.inv(np.array([[1.28, 0.061], [0.061, 0.19]]))
A_C = np.block([[np.zeros((2, 2)), np.eye(2)], [np.zeros((2, 2)), -MINV * 0.13]])
B_C = np.vstack([np.zeros((2, 2)), MINV * 0.5 * 180 / np.pi])
C_C = np.hstack([np.eye(2), np.zeros((2, 2))])
G_C = control.ss(A_C, B_C, C_C, 0)
OMEGA = np.logspace(-1, np.log10(30), 60)


def _closed_loop(G, pds=PDS):
    C = controller_system(pds, DT)
    return control.feedback(control.c2d(G, DT, "zoh") * C, np.eye(2)), C


def _error(a, b, omega=OMEGA):
    ra, rb = freqresp(a, omega), freqresp(b, omega)
    return float(np.max(np.abs(ra - rb) / np.abs(rb)))


def test_indirect_recovers_the_plant_exactly_and_cancels_the_controller():
    T, C = _closed_loop(G_C)
    result = indirect_mimo(T, C)
    Gd = control.c2d(G_C, DT, "zoh")
    # T has 4 plant + 2 controller states; C^-1 adds 2; both controller pairs cancel exactly
    assert (result.order_before, result.order) == (8, 4)
    # exact to rounding; the double integrator at z = 1 magnifies rounding near DC (~1e-12 / (w dt)),
    # and the small coupling elements carry it relative to their own size
    assert _error(result.system, Gd) < 1e-6
    assert result.residual < 1e-10 and result.rtol == 1e-9


@pytest.mark.parametrize("spread", [1e3, 1e6, 1e9])
def test_cancellation_is_the_same_for_a_badly_scaled_realization(spread):
    T, C = _closed_loop(G_C)
    S = np.diag(np.logspace(0, np.log10(spread), T.nstates))  # state coordinates scaled over `spread`
    scaled = control.ss(np.linalg.solve(S, T.A @ S), np.linalg.solve(S, T.B), T.C @ S, T.D, DT)
    result = indirect_mimo(scaled, C)
    assert result.order == 4
    assert _error(result.system, control.c2d(G_C, DT, "zoh")) < 1e-6


def test_near_cancellations_of_an_estimate_are_kept():
    T, C = _closed_loop(G_C)
    # perturb every entry of T by 1e-5 relative: T is no longer G C (I + G C)^-1 for any 4-state G,
    # so the controller's poles and zeros cancel only approximately and must stay
    rng = np.random.default_rng(7)
    A = np.asarray(T.A, float) * (1.0 + 1e-5 * rng.standard_normal(T.A.shape))
    result = indirect_mimo(control.ss(A, T.B, T.C, T.D, DT), C)
    assert result.order == 8


def test_one_channel_agrees_with_the_siso_route():
    G = control.tf([150.0], [1.0, 0.7, 0.0])
    C = PDS[1].discrete(DT)
    T = control.feedback(control.c2d(G, DT, "zoh") * C, 1)
    ours, siso = indirect_mimo(T, C), indirect(T, C)
    assert ours.order == siso.order == 2
    assert _error(ours.system, siso.system) < 1e-8


def test_indirect_errors():
    T, C = _closed_loop(G_C)
    with pytest.raises(ModelError, match=r"'T': 2 outputs x 1 inputs; expected a square closed loop"):
        indirect_mimo(T[:, 0], C)
    with pytest.raises(ModelError, match=r"'C': 1 outputs x 2 inputs; expected 2 x 2"):
        indirect_mimo(T, C[0, :])
    with pytest.raises(ModelError, match=r"'C': sample time 0.0 s but 'T' has 0.004 s"):
        indirect_mimo(T, control.ss(-np.eye(2), np.eye(2), np.eye(2), np.eye(2)))
    strictly_proper = control.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)), DT)
    with pytest.raises(ModelError, match=r"'C': C\(inf\) is singular, so C\^-1 is improper"):
        indirect_mimo(T, strictly_proper)
    with pytest.raises(ModelError, match=r"'T': I - T\(inf\) is singular"):
        indirect_mimo(control.ss([], [], [], np.eye(2), DT), C)
    with pytest.raises(ConfigError, match=r"'rtol': 2.0; expected a relative tolerance in \(0, 1\)"):
        indirect_mimo(T, C, rtol=2.0)


def test_result_round_trip():
    result = indirect_mimo(*_closed_loop(G_C))
    back = MimoIndirectResult.from_dict(result.to_dict())
    assert back.order == 4 and _error(back.system, result.system) == 0.0


def _exact_stepper(period, substeps):
    Gd = control.c2d(G_C, period, "zoh")
    Ad, Bd = np.asarray(Gd.A), np.asarray(Gd.B)
    return lambda x, u: Ad @ np.asarray(x) + Bd @ np.asarray(u)


def _rig(**options):
    plant = NonlinearPlant(lambda x, u: A_C @ x + B_C @ u, lambda x: C_C @ np.asarray(x), 4, 2, 2,
                           x0=[10.0, -20.0, 0.0, 0.0], stepper=_exact_stepper)
    return NonlinearRig(plant, PDS, **options)


@pytest.fixture(scope="module")
def records():
    """Estimation (varying squares on both channels) and validation (squares), linear truth, no noise."""
    return (_rig().experiment("varying", 6.0, amplitude=1.0, seed=1, name="est"),
            _rig().experiment("square", 4.0, amplitude=1.0, name="val"))


def test_setpoint_following_of_the_truth_fits_every_output(records):
    _, val = records
    follow = setpoint_following_mimo(G_C, None, val)
    # the rig steps the truth by exact ZOH: only rounding separates the two simulations
    np.testing.assert_allclose(follow.fit, 100.0, atol=1e-8)
    assert follow.yhat.shape == (val.n, 2) and follow.record == "val"
    np.testing.assert_allclose(follow.yhat[0], [10.0, -20.0])  # about the record's operating point
    wrong = setpoint_following_mimo(control.ss(A_C, 1.3 * B_C, C_C, 0), PDS, val)
    assert np.all(wrong.fit < 99.0)


def test_identification_of_a_linear_rig_recovers_the_plant(records):
    est, val = records
    result = identify_mimo(est, val, "1:3")
    # noise-free data of a closed loop with 6 states: order 3 (2 x 3 states) is exact
    assert result.order == 3
    assert _error(result.plant, G_C) < 1e-4
    np.testing.assert_allclose(result.validation.fit, 100.0, atol=1e-3)
    assert result.rows[0].validation_fit[0] < result.selected.validation_fit[0]
    back = MimoIdentification.from_dict(result.to_dict())
    assert back.order == 3 and back.controller == [pd.to_dict() for pd in PDS]


def test_controllers_from_the_sidecar(records):
    est, _ = records
    assert record_controllers(est) == PDS
    with pytest.raises(ConfigError, match=r"sidecar of 'est', field 'controller': expected a list of 2"):
        record_controllers(type(est).from_dict({**est.to_dict(), "metadata": {"controller": [PDS[0].to_dict()]}}))


def test_coupling_of_a_decoupled_and_a_static_plant():
    decoupled = control.append(control.tf([1.0], [1.0, 1.0]), control.tf([2.0], [1.0, 0.5]))
    c = coupling(decoupled, [0.1, 1.0, 10.0])
    np.testing.assert_allclose(c.rga, np.broadcast_to(np.eye(2), (3, 2, 2)), atol=1e-14)
    assert np.all(c.ratio[:, 0, 1] == 0) and np.all(c.rga_number < 1e-14)
    K = np.array([[2.0, 1.0], [0.5, 1.0]])
    c = coupling(control.ss([], [], [], K), [1.0])
    lam = 1.0 / (1.0 - K[0, 1] * K[1, 0] / (K[0, 0] * K[1, 1]))  # Skogestad & Postlethwaite (3.58)
    np.testing.assert_allclose(c.rga[0].real, [[lam, 1 - lam], [1 - lam, lam]], rtol=1e-12)
    np.testing.assert_allclose(c.ratio[0], [[1.0, 0.5], [0.5, 1.0]])
    assert c.summary()["ratio"]["G12/G11"]["peak_db"] == pytest.approx(20 * np.log10(0.5))


def test_coupling_of_the_mechanical_plant():
    c = coupling(G_C, np.logspace(-2, 3, 200))
    np.testing.assert_allclose(c.rga.sum(axis=2), 1.0, atol=1e-10)  # rows of an RGA sum to 1
    # at high frequency G ~ M^-1 K / s^2: |G12 / G11| = m12 / m22
    assert c.ratio[-1, 0, 1] == pytest.approx(0.061 / 0.19, rel=1e-3)
    assert c.ratio[-1, 1, 0] == pytest.approx(0.061 / 1.28, rel=1e-3)
    back = Coupling.from_dict(c.to_dict())
    np.testing.assert_array_equal(back.rga, c.rga)


def test_coupling_errors():
    with pytest.raises(ModelError, match=r"'G': 2 outputs x 1 inputs; expected a square plant"):
        coupling(G_C[:, 0])
    with pytest.raises(ModelError, match=r"a diagonal element has zero gain"):
        coupling(control.ss([], [], [], [[0.0, 1.0], [1.0, 0.0]]), [1.0])


def test_controller_system_and_sidecar_errors(records):
    est, _ = records
    with pytest.raises(ConfigError, match=r"'dt': 0; expected a positive sample time"):
        controller_system(PDS, 0)
    with pytest.raises(ModelError, match=r"'controller': discrete with dt = 0.01 s; expected dt = 0.004 s"):
        controller_system(control.ss([], [], [], np.eye(2), 0.01), DT)
    with pytest.raises(ConfigError, match=r"'controller': expected PDController objects"):
        controller_system(["pd"], DT)
    continuous = control.ss(-np.eye(2), np.eye(2), np.eye(2), np.eye(2))
    assert controller_system(continuous, DT).dt == DT  # Tustin
    bare = type(est).from_dict({**est.to_dict(), "metadata": {}})
    with pytest.raises(ConfigError, match=r"experiment 'est': its sidecar has no field 'controller'"):
        record_controllers(bare)
    lti = type(est).from_dict({**est.to_dict(), "metadata": {"controller": {"type": "lti", "system": {
        "form": "ss", "nstates": 0, "ninputs": 2, "noutputs": 2, "A": [], "B": [], "C": [], "D": np.eye(2).tolist(),
        "dt": DT}}}})
    assert record_controllers(lti).nstates == 0


def test_identification_needs_square_records(records):
    est, val = records
    narrow = type(est)(est.t, est.r, est.u[:, :1], est.y, est.dt, est.metadata, "narrow")
    with pytest.raises(ModelError, match=r"experiment 'narrow': 2 outputs but 1 commands"):
        identify_mimo(narrow, val, "1:2")
    with pytest.raises(ModelError, match=r"'G': 2 outputs x 2 inputs; record 'narrow' has 2 outputs and 1 commands"):
        setpoint_following_mimo(G_C, None, narrow)
    with pytest.raises(ModelError, match=r"'G': sample time 0.01 s; expected continuous or the record's dt"):
        setpoint_following_mimo(control.c2d(G_C, 0.01), None, val)


def test_coupling_of_a_singular_plant():
    with pytest.raises(ModelError, match=r"singular at some frequency"):
        coupling(control.ss([], [], [], [[1.0, 1.0], [1.0, 1.0]]), [1.0])


def test_direct_route_on_the_bundled_encoder_records():
    """issue 14: the direct route (MIMO OE from u) meets the bounds where the indirect ARX is 35 dB off."""
    est, val = (read_mimo_record(ilcdata.path(f"arm-{kind}.csv")) for kind in ("square", "varying"))
    result = identify_mimo(est, val, "2:2", route="direct", integrators=[[1, 0], [0, 1]])
    assert result.route == "direct" and result.selected.residual is None
    truth = freqresp(linearize(q=est.operating_point()[0]), OMEGA)
    error = np.abs(20 * np.log10(np.abs(freqresp(result.plant, OMEGA)) / np.abs(truth)))
    assert error[:, 0, 0].max() < 2.0 and error[:, 1, 1].max() < 2.0   # G(s) after d2c, not only G(z)
    strong = np.abs(truth[:, 0, 1]) > 0.1 * np.abs(truth[:, 0, 0])      # above -20 dB of the diagonal
    assert strong.any() and error[strong, 0, 1].max() < 6.0
    # set-point following on the other record: the encoder's 0.01 deg is the floor
    assert min(result.validation.fit) > 98.0
    back = MimoIdentification.from_dict(result.to_dict())
    assert back.route == "direct" and isinstance(back.arx, MimoOEModel)
    with pytest.raises(ConfigError, match="'route': 'both'; expected one of indirect, direct"):
        identify_mimo(est, val, "2:2", route="both")
