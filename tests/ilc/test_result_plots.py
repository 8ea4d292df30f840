"""plot() of the ILC results: norms per trial and the error of chosen trials (issue 11 item 7).

Checked on the data each line carries, not on pixels.
"""

import control
import numpy as np
import pytest

from ilc import adaptive_ilc, classical_ilc, pd_type, robust_ilc, sine_reference
from ilcbase.errors import ConfigError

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


@pytest.fixture(scope="module")
def trials():
    # a first-order lag of our own under unity feedback, the thesis's W1 = 1/(0.09 s + 1): then
    # 1 - W1 + C G has stable zeros, so the limit (5.2) exists
    G = control.tf([10.0], [1.0, 2.0])
    t, yd = sine_reference(10.0, 0.5, 8.0, DT)
    return robust_ilc(G, control.tf([1.0], [1.0]), control.tf([1.0], [0.09, 1.0]), yd, DT, 6)


def test_the_convergence_plot_carries_rms_and_sup_per_trial_and_their_limits(trials):
    assert trials.limit_rms is not None
    out = trials.plot()
    assert isinstance(out, control.ControlPlot) and out.axes.shape == (1, 1)
    assert _labels(out)[0] == ["RMS", f"RMS: limit {trials.limit_rms:.4g}", "sup", f"sup: limit {trials.limit_sup:.4g}"]
    rms = _line(out, "RMS")
    assert rms.get_xdata().tolist() == [1, 2, 3, 4, 5, 6] and np.array_equal(rms.get_ydata(), trials.rms)
    assert np.array_equal(_line(out, "sup").get_ydata(), trials.sup)
    assert _line(out, f"RMS: limit {trials.limit_rms:.4g}").get_ydata()[0] == trials.limit_rms
    assert out.axes[0, 0].get_yscale() == "log"


def test_the_error_plot_draws_the_chosen_trials_and_the_limit_error(trials):
    out = trials.plot("error")
    assert _labels(out)[0] == ["trial 1", "trial 6", "limit e_inf"]
    last = _line(out, "trial 6")
    assert np.allclose(last.get_xdata(), DT * np.arange(trials.reference.size))
    assert np.array_equal(last.get_ydata(), trials.errors[5])
    assert np.array_equal(_line(out, "limit e_inf").get_ydata(), trials.limit_error)
    assert _labels(trials.plot("error", trials=[2, 4]))[0][:2] == ["trial 2", "trial 4"]
    with pytest.raises(ConfigError, match="'trials': 7; expected trial numbers from 1 to 6"):
        trials.plot("error", trials=7)


def test_the_contraction_plot_and_given_axes(trials):
    import matplotlib.pyplot as plt

    figure, ax = plt.subplots()
    out = trials.plot("contraction", ax=ax)
    assert out.axes[0, 0] is ax
    assert np.array_equal(_line(out, "|W1 S| of the sampled loop").get_ydata(), trials.contraction.sampled)
    assert np.array_equal(_line(out, "|W1 S_G| continuous").get_ydata(), trials.contraction.continuous)
    with pytest.raises(ConfigError, match="'plot_type': 'bode'; expected one of 'convergence', 'error', 'contraction'"):
        trials.plot("bode")


def test_classical_ilc_plots_each_outputs_norms_and_errors():
    # two decoupled first-order outputs, PD-type law (1.4)
    system = control.ss(-np.diag([1.0, 2.0]), np.eye(2), np.eye(2), np.zeros((2, 2)))
    t = DT * np.arange(200)
    reference = np.column_stack([np.sin(t), 1 - np.cos(t)])
    result = classical_ilc(system, pd_type(0.5 * np.eye(2), np.eye(2)), reference, DT, 4)
    out = result.plot()
    assert _labels(out)[0] == ["RMS y1", "sup y1", "RMS y2", "sup y2"]
    assert np.array_equal(_line(out, "RMS y2").get_ydata(), result.rms[:, 1])
    errors = result.plot("error", trials=[1, 4])
    assert errors.axes.shape == (2, 1) and errors.axes[1, 0].get_ylabel() == "error y2"
    assert np.array_equal(_line(errors, "trial 4", (1, 0)).get_ydata(), result.errors[3, :, 1])
    assert np.allclose(_line(errors, "trial 4", (1, 0)).get_xdata(), t)


def test_adaptive_ilc_plots_each_joints_norms_and_errors():
    result = adaptive_ilc(2)
    out = result.plot()
    assert _labels(out)[0] == ["RMS joint 1", "sup joint 1", "RMS joint 2", "sup joint 2"]
    assert np.array_equal(_line(out, "sup joint 1").get_ydata(), result.sup[:, 0])
    errors = result.plot("error")
    assert errors.axes.shape == (2, 1)
    assert np.array_equal(_line(errors, "trial 2", (1, 0)).get_ydata(), result.errors[1, :, 1])
    assert np.array_equal(_line(errors, "trial 1", (0, 0)).get_xdata(), result.reference.t)
