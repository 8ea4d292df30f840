"""plot() and to_frd() of the robust results (python-control conventions, issue 11 item 7).

Plots are checked on the data their lines carry; frequency data against
control.frequency_response of the same systems, built here with python-control arithmetic.
"""

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError
from robust import balred, musyn, mussv, robust_performance, sampled_loop
from tests.robust.conftest import thesis_mq_by_hand

# a loop of our own: a lag plant, a PI controller, weights whose sum exceeds 1 in a band
GN = control.tf([20.0], [1.0, 3.0, 2.0])
C = control.tf([0.5, 1.0], [1.0, 0.0])
W1 = control.tf([0.9], [0.5, 1.0])
W2 = control.tf([0.5, 0.25], [0.02, 1.0])
OMEGA = np.logspace(-2, 3, 200)
DT = 0.01


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def _labels(out):
    return [[line.get_label() for line in lines] for lines in out.lines.flat]


def _line(out, label, index=(0, 0)):
    return next(line for line in out.lines[index] if line.get_label() == label)


def _close(a, b, rtol=1e-10):
    # responses of one small, well-conditioned rational function by two routes: rounding level
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) <= rtol * np.max(np.abs(b))


@pytest.fixture(scope="module")
def rp():
    return robust_performance(C, GN, W1, W2, OMEGA)


def test_the_robust_performance_plot_draws_the_curves_of_5_1_and_its_violations(rp):
    assert rp.violations   # the weights were chosen so that (5.1) fails somewhere
    out = rp.plot()
    assert isinstance(out, control.ControlPlot) and out.axes.shape == (1, 1)
    assert np.array_equal(_line(out, "|W1 S| + |W2 T|").get_ydata(), rp.direct)
    assert np.array_equal(_line(out, "|W1 S| + |W2 T|").get_xdata(), rp.omega)
    assert np.array_equal(_line(out, "|W1 S| (nominal performance)").get_ydata(), rp.nominal)
    assert np.array_equal(_line(out, "|W2 T| (robust stability)").get_ydata(), rp.stability)
    peak = _line(out, f"peak {rp.peak:.4g} at {rp.peak_frequency:.4g} rad/s")
    assert peak.get_ydata().tolist() == [rp.peak]
    spans = out.axes[0, 0].patches
    assert len(spans) == len(rp.violations)
    assert [spans[0].get_x(), spans[0].get_x() + spans[0].get_width()] == pytest.approx(rp.violations[0], rel=1e-12)


def test_the_mu_plot_draws_both_bounds_and_accepts_given_axes(rp):
    import matplotlib.pyplot as plt

    figure, ax = plt.subplots()
    out = rp.mu.plot(ax=ax)
    assert out.axes[0, 0] is ax and out.figure is figure
    assert np.array_equal(_line(out, "upper bound sigma(D M D^-1)").get_ydata(), rp.mu.upper)
    assert np.array_equal(_line(out, "lower bound rho(M Delta)").get_ydata(), rp.mu.lower)
    assert ax.get_xscale() == "log"
    without = mussv(np.ones((4, 2, 2)), [[1, 1], [1, 1]])
    assert _line(without.plot(), "upper bound sigma(D M D^-1)").get_xdata().tolist() == [0, 1, 2, 3]
    with pytest.raises(ConfigError, match="'ax'.*expected one matplotlib Axes"):
        rp.mu.plot(ax=np.array([ax, ax]))


@pytest.fixture(scope="module")
def loop():
    return sampled_loop(C, GN, DT, W1, W2)


def test_the_digital_loops_responses_are_frd_on_its_grid(loop):
    # state-space arithmetic: the product of the polynomials of an integrating loop would lose
    # digits near z = 1 that the comparison is not about
    Ld = loop.controller * loop.plant
    expected = {"loop": Ld, "sensitivity": control.feedback(1, Ld), "complementary": control.feedback(Ld, 1)}
    for which, system in expected.items():
        data = loop.to_frd(which)
        assert data.frdata.shape == (1, 1, loop.omega.size) and data.dt == DT
        assert np.array_equal(data.omega, loop.omega)
        assert _close(data.frdata, control.frequency_response(system, loop.omega).frdata, rtol=1e-8)
    assert np.allclose(np.abs(loop.to_frd("sensitivity").frdata[0, 0]), loop.sensitivity, rtol=1e-12)
    with pytest.raises(ConfigError, match="'which': 'rp'; expected one of 'loop', 'sensitivity', 'complementary'"):
        loop.to_frd("rp")


def test_the_digital_loop_plot_draws_s_the_rp_curve_and_the_nyquist_frequency(loop):
    out = loop.plot()
    assert np.array_equal(_line(out, "|S|").get_ydata(), loop.sensitivity)
    assert np.array_equal(_line(out, "|W1 S| + |W2 T|").get_ydata(), loop.rp)
    assert np.asarray(_line(out, f"Nyquist {np.pi / DT:.4g} rad/s").get_xdata()).tolist() == [np.pi / DT] * 2
    bare = sampled_loop(C, GN, DT)
    assert [label for label in _labels(bare.plot())[0] if "W1" in label or "bound" in label] == []
    bode = loop.plot("bode")
    assert bode.axes.shape == (2, 1)
    magnitude = bode.lines[0, 0][0]
    assert np.allclose(magnitude.get_ydata(), np.abs(loop.to_frd("loop").frdata[0, 0]), rtol=1e-12)


def test_a_reduction_gives_frd_of_both_models_and_their_error(random_stable):
    G = random_stable(np.random.default_rng(7), 6, 1, 1)
    result = balred(G, 3)
    full, reduced, error = (result.to_frd(w) for w in ("full", "reduced", "error"))
    assert np.array_equal(reduced.omega, result.omega)
    assert _close(full.frdata, control.frequency_response(G, result.omega).frdata, rtol=1e-9)
    assert _close(reduced.frdata, control.frequency_response(result.system, result.omega).frdata, rtol=1e-9)
    # the stored H-infinity error is the largest |G - Gr| over the same grid
    assert np.max(np.abs(error.frdata)) == pytest.approx(result.error, rel=1e-9)


def test_the_reduction_plots_bode_of_full_and_reduced_and_the_hankel_values(random_stable):
    G = random_stable(np.random.default_rng(7), 6, 1, 1)
    result = balred(G, 3)
    out = result.plot()
    assert out.axes.shape == (2, 1)
    assert _labels(out)[0] == ["G (order 6)", "Gr (order 3), spa"]
    positive = result.omega > 0
    assert np.allclose(out.lines[0, 0][1].get_ydata(), np.abs(result.to_frd().frdata[0, 0][positive]), rtol=1e-12)
    hsv = result.plot("hsv")
    assert np.array_equal(_line(hsv, "kept (3)").get_ydata(), result.hsv[:3])
    assert np.array_equal(_line(hsv, "discarded (3)").get_ydata(), result.hsv[3:])
    assert _line(hsv, f"bound 2 sum discarded = {result.bound:.3g}").get_ydata()[0] == result.bound


def test_a_mimo_reduction_is_drawn_in_python_controls_bode_layout(random_stable):
    G = random_stable(np.random.default_rng(11), 5, 2, 3)
    out = balred(G, 4).plot()
    assert out.axes.shape == (4, 3)   # magnitude and phase rows per output, one column per input


@pytest.fixture(scope="module")
def design():
    return musyn(thesis_mq_by_hand(), 1, 1, [[1, 1], [1, 1]], np.logspace(-3, 5, 40),
                 omega_check=np.logspace(-3, 5, 200), max_iterations=2)


def test_musyn_gives_the_closed_loop_and_controller_as_frd(design):
    N = design.to_frd()
    assert N.frdata.shape == (design.closed_loop.noutputs, design.closed_loop.ninputs, 200)
    assert np.array_equal(N.omega, design.omega_check)
    assert _close(N.frdata, control.frequency_response(design.closed_loop, design.omega_check).frdata, rtol=1e-8)
    points = np.array([1.0, 10.0])   # an array: python-control reads a 2-element list as limits
    K = design.to_frd("controller", omega=points)
    assert _close(K.frdata, control.frequency_response(design.controller, points).frdata, rtol=1e-8)
    # the largest singular value of N's frequency data bounds mu of N from above
    sigma = np.linalg.norm(np.moveaxis(N.frdata, -1, 0), ord=2, axis=(1, 2))
    assert np.all(sigma >= design.mu_upper_check * (1 - 1e-9))


def test_musyn_plots_the_mu_bounds_and_the_iterations(design):
    out = design.plot()
    assert np.array_equal(_line(out, "mu upper bound").get_ydata(), design.mu_upper_check)
    assert np.array_equal(_line(out, "mu lower bound").get_ydata(), design.mu_lower_check)
    assert np.array_equal(_line(out, "upper bound, design grid").get_xdata(), design.omega)
    history = design.plot("history")
    assert _line(history, "mu peak (design grid)").get_ydata().tolist() == [it.mu_peak for it in design.history]
    star = _line(history, f"returned: iteration {design.best_iteration}")
    assert star.get_xdata().tolist() == [design.best_iteration]
    with pytest.raises(ConfigError, match="'plot_type': 'bode'; expected one of 'mu', 'history'"):
        design.plot("bode")
