import json

import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp
from robust import check_stabilizing, robust_performance
from robust.rilc import RilcDesign, design_rilc

DENSE = np.logspace(-3, 5, 3000)
THESIS_PEAK = 0.6312       # thesis sec. 5.5, fig. 5.18 (reference/thesis-numbers.md: checked)
LOWER_BOUND = 0.5          # |W1 S| + |W2 T| >= |W2(0)| = 0.5 at w -> 0 for every controller


def _models(*names):
    return [ilcdata.load_model(n) for n in names]


def test_full_controller_beats_the_thesis(thesis_design):
    design, history = thesis_design
    # Issue 4 acceptance: <= 0.575 on the dense grid (the thesis reached 0.6312).
    assert LOWER_BOUND < design.mu_peak_full <= 0.575 < THESIS_PEAK
    assert np.array_equal(design.performance_full.omega, DENSE)
    # mu of M1 and the direct formula agree (rank-one M1), and the D-K run saw the same peak.
    assert design.performance_full.agreement < 1e-6
    assert design.synthesis.mu_peak_check == pytest.approx(design.mu_peak_full, rel=1e-6)
    assert np.all(design.performance_full.closed_loop_poles.real < 0)
    assert [it.index for it in history] == [it.index for it in design.synthesis.history]


def test_reduced_controller_is_the_lowest_order_within_two_percent(thesis_design):
    design, _ = thesis_design
    # Issue 4 acceptance: order <= 4 with peak <= 0.585 on the same grid, internally stable.
    assert design.reduced_order is not None and design.controller.nstates == design.reduced_order <= 4
    assert design.mu_peak <= 0.585 and design.mu_peak <= design.mu_peak_full * 1.02
    check_stabilizing(design.controller, design.plant)
    assert design.rp_achieved
    for tried in design.reductions[:-1]:
        assert not tried.stabilizing or tried.peak > design.mu_peak_full * 1.02
    assert design.reductions[-1].order == design.reduced_order
    # The reported peak is the independent robust-performance analysis of that controller.
    again = robust_performance(design.controller, design.plant, design.W1, design.W2, DENSE)
    assert again.peak == pytest.approx(design.mu_peak, rel=1e-9)


def test_full_controller_is_the_youla_map_of_q(thesis_design):
    design, _ = thesis_design
    # Stable plant: N1 = Gn, N2 = 1, X = 0, Y = 1, so (5.3) is C = Q / (1 - Gn Q).
    w = np.logspace(-2, 4, 200)
    q, g = freqresp(design.Q, w)[:, 0, 0], freqresp(design.plant, w)[:, 0, 0]
    np.testing.assert_allclose(freqresp(design.full, w)[:, 0, 0], q / (1 - g * q), rtol=1e-6)
    assert design.noise_weight == 0.0      # (4.11) has D = 8.728e-4: M_Q's D21 is nonsingular


def test_round_trip(thesis_design):
    design, _ = thesis_design
    back = RilcDesign.from_dict(json.loads(json.dumps(design.to_dict())))
    assert back.mu_peak == design.mu_peak and back.reduced_order == design.reduced_order
    assert back.synthesis.history == design.synthesis.history
    np.testing.assert_array_equal(back.controller.A, design.controller.A)
    assert back.reductions == design.reductions and back.filter is None


@pytest.mark.parametrize("w1, expect_rp", [("thesis-w1-unity", False), ("thesis-w1-high", True)])
def test_the_other_weights_of_section_5_5_design_and_report(w1, expect_rp):
    Gn, W1, W2 = _models("thesis-g2r", w1, "thesis-w2")
    design = design_rilc(Gn, W1, W2, omega_check=DENSE)
    check_stabilizing(design.controller, Gn)
    assert design.rp_achieved is expect_rp
    if not expect_rp:
        # W1 = 1: wherever |W2| >= 1 (w >~ 100 rad/s), |S| + |W2 T| >= |S + T| = 1, so no
        # controller satisfies (5.1); the design gets to that bound.
        assert 1.0 - 1e-9 <= design.mu_peak_full <= 1.001
    else:
        assert LOWER_BOUND < design.mu_peak_full < 1.0


def test_link1_designs_and_reports_its_peak():
    Gn, W1, W2 = _models("thesis-g1r", "thesis-w1", "thesis-w2")
    design = design_rilc(Gn, W1, W2, omega_check=DENSE)
    assert LOWER_BOUND < design.mu_peak_full < 1.0 and design.rp_achieved
    check_stabilizing(design.controller, Gn)
    assert design.noise_weight == 0.0    # (4.10): |D| / peak |Gn| = 7.5e-5, far from strictly proper


def test_a_filter_in_the_loop_is_designed_for():
    # Sec. 5.6: the thesis controller with the 10 rad/s filter added afterwards reaches 1.0781;
    # designed with the filter in the loop (F Gn strictly proper: the noise remedy applies).
    Gn, W1, W2, F = _models("thesis-g2r", "thesis-w1", "thesis-w2", "thesis-filter")
    design = design_rilc(Gn, W1, W2, filter=F, omega_check=DENSE, max_iterations=6)
    assert design.noise_weight > 0
    assert design.performance.filtered and design.rp_achieved and design.mu_peak < 1.0781
    check_stabilizing(design.controller, Gn, F)


def test_bad_inputs():
    Gn, W1, W2 = _models("thesis-g2r", "thesis-w1", "thesis-w2")
    with pytest.raises(ModelError, match="'Gn': the robust ILC design works in continuous time unless a sample "
                                         "time is given; .* pass dt=0.004"):
        design_rilc(control.c2d(Gn, 0.004), W1, W2)
    with pytest.raises(ModelError, match="'Gn' is discrete with dt=0.01, but the design asks for dt=0.004"):
        design_rilc(control.c2d(Gn, 0.01), W1, W2, dt=0.004)
    with pytest.raises(ConfigError, match="'dt': expected a positive sample time in seconds"):
        design_rilc(Gn, W1, W2, dt=0)
    with pytest.raises(ModelError, match="W2"):
        design_rilc(Gn, W1, control.tf([1, 0, 0], [1, 1]))
    with pytest.raises(ConfigError, match="'reduce_rtol': expected a fraction in \\[0, 1\\), got 2"):
        design_rilc(Gn, W1, W2, reduce_rtol=2)
    with pytest.raises(ConfigError, match="'noise_weight': expected a nonnegative number"):
        design_rilc(Gn, W1, W2, noise_weight=-1.0)


@pytest.mark.parametrize("plant, pole", [
    (control.tf([74.27, 2260], [1, 64.89, 574, 0]), "0"),           # an integrator
    (control.tf([1.0], [1.0, 0.0, 4.0]), r"0 \+/- 2j"),                   # an undamped mode at 2 rad/s
])
def test_a_pole_on_the_imaginary_axis_is_named_with_the_remedy(plant, pole):
    # Issue 12: this used to fail in the K-step with "D12 must have full column rank".
    _, W1, W2 = _models("thesis-g2r", "thesis-w1", "thesis-w2")
    with pytest.raises(ModelError, match=rf"'Gn' has a pole at s = {pole} on the imaginary axis .*Remedy: move "
                                         r"the pole slightly into the stable region \(e.g. s \+ 1e-4 instead of s\)"):
        design_rilc(plant, W1, W2)


@pytest.mark.parametrize("grid, message", [
    ([], "'omega': expected at least 8 increasing, positive, finite frequencies .*got 0 values"),
    (np.r_[np.logspace(-2, 3, 20), np.nan], "'omega': .* with NaN or inf"),
])
def test_empty_or_nan_grids_are_named(grid, message):
    Gn, W1, W2 = _models("thesis-g2r", "thesis-w1", "thesis-w2")
    with pytest.raises(ConfigError, match=message):
        design_rilc(Gn, W1, W2, omega=grid)
    with pytest.raises(ConfigError, match=message.replace("omega", "omega_check")):
        design_rilc(Gn, W1, W2, omega_check=grid)


def test_a_digital_grid_must_stay_below_nyquist():
    Gn, W1, W2 = _models("thesis-g2r", "thesis-w1", "thesis-w2")
    with pytest.raises(ConfigError, match="'omega': a digital design's frequencies lie below the Nyquist frequency "
                                          "785.398 rad/s; the grid ends at 1000"):
        design_rilc(Gn, W1, W2, dt=0.004, omega=np.logspace(-2, 3, 50))


# ----- the digital design (issue 9) -----------------------------------------------------------

DT = 0.004


def _unit_circle_rp(Cd, Gn, W1, W2, dt, points=50001):
    """|W1(z) S(z)| + |W2(z) T(z)| on a dense linear grid up to Nyquist: transfer functions from
    python-control's own c2d (ZOH plant, Tustin weights), evaluated with numpy's polyval; shares
    nothing with robust.performance or robust.sampled."""
    w = np.linspace(1e-3, np.pi / dt, points)
    z = np.exp(1j * w * dt)

    def value(sys):
        tf = control.tf(sys)
        return np.polyval(tf.num[0][0], z) / np.polyval(tf.den[0][0], z)

    L = value(Cd) * value(control.c2d(Gn, dt, "zoh"))
    W1d, W2d = value(control.c2d(W1, dt, "tustin")), value(control.c2d(W2, dt, "tustin"))
    return w, np.abs(W1d / (1 + L)) + np.abs(W2d * L / (1 + L)), np.abs(1 + L)


def test_digital_design_meets_the_issue_9_acceptance(thesis_digital_design):
    design = thesis_digital_design
    Cd = design.controller
    assert design.dt == DT and Cd.dt == DT and design.full.dt == DT
    assert Cd.nstates <= 4 and design.reduced_order == Cd.nstates
    Gn, W1, W2, G5 = _models("thesis-g2r", "thesis-w1", "thesis-w2", "thesis-g2")
    w, rp, distance = _unit_circle_rp(Cd, Gn, W1, W2, DT)
    # grid step 0.016 rad/s against peaks of width > 10 rad/s: the sampled maximum is within 1e-6
    assert rp.max() <= 0.600
    assert design.mu_peak == pytest.approx(rp.max(), rel=1e-5)
    assert np.min(distance) >= 0.5
    for plant in (Gn, G5):   # (4.11) and (4.5), closed by python-control's feedback
        poles = control.feedback(control.ss(Cd) * control.c2d(plant, DT, "zoh"), 1).poles()
        assert np.max(np.abs(poles)) < 1.0


def test_digital_design_record(thesis_digital_design):
    design = thesis_digital_design
    # the full controller's mu (the D-K check on the unit circle) and the direct formula agree
    assert design.synthesis.mu_peak_check == pytest.approx(design.mu_peak_full, rel=1e-6)
    assert design.synthesis.omega_check[-1] == pytest.approx(np.pi / DT)
    assert design.synthesis.controller.dt == DT and design.Q.dt == DT
    assert np.all(np.abs(design.performance.closed_loop_poles) < 1)
    assert design.mu_peak <= design.mu_peak_full * (1 + design.reduce_rtol)
    for tried in design.reductions[:-1]:
        assert not tried.stabilizing or tried.peak > design.mu_peak_full * (1 + design.reduce_rtol)
    G, V1, V2, F = design.loop_systems()
    assert G.dt == DT and V1.dt == DT and F is None
    back = RilcDesign.from_dict(json.loads(json.dumps(design.to_dict())))
    assert back.dt == DT and back.controller.dt == DT and back.mu_peak == design.mu_peak
