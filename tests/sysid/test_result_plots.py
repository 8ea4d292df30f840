"""plot() and to_frd() of the identification results (python-control conventions, issue 11 item 7).

The plots are checked on their data (the arrays each line carries, labels, axes shapes), not on
pixels; the frequency data against control.frequency_response of the same system.
"""

import warnings

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError, DataError
from sysid import PDController, VirtualRig, compare, identify, square_wave, varying_square_wave

# a third-order link of our own (not the thesis's): DC gain 400, poles 0.0125, ~3.3 and ~8.7 rad/s
PLANT = control.tf([200.0], [1.0, 12.0, 40.0, 0.5])
DT = 0.004


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture(scope="module")
def records():
    rig = VirtualRig(PLANT, PDController(kp=1.0, kd=0.05, fc=30.0), noise_std=0.01, seed=1)
    est = rig.run(square_wave(6.0, DT)[1], name="est.csv")
    val = rig.run(varying_square_wave(6.0, DT, rig.settling_time(), seed=3)[1], name="val.csv")
    return est, val


@pytest.fixture(scope="module")
def result(records):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(*records, "2:4", fits=("arx", "oe"), bootstrap=0, decimate=False)


def _evaluation_rtol(system, omega):
    """Pointwise relative accuracy of a double-precision evaluation of ``system`` at ``omega``.

    Both python-control and the toolkit are backward stable: a state-space response carries
    about eps cond(x I - A) relative error, a polynomial's eps sum|a_i||x|^i / |p(x)| (Horner's
    condition number). Near the slow pole of this link (0.0125 rad/s; z = 1 - 5e-5 at 4 ms)
    these are 1e-9 .. 1e-7, so a fixed tolerance would either fail there or mean nothing elsewhere.
    """
    dt = system.dt if system.dt else 0.0
    x = 1j * omega if not dt else np.exp(1j * omega * dt)
    if isinstance(system, control.TransferFunction):
        cond = sum(np.polyval(np.abs(c[0][0]), np.abs(x)) / np.abs(np.polyval(c[0][0], x))
                   for c in (system.num, system.den))
    else:
        A = np.asarray(system.A)
        cond = np.array([np.linalg.cond(xk * np.eye(A.shape[0]) - A) for xk in x])
    return 100 * np.finfo(float).eps * np.maximum(cond, 1.0)


def _labels(out):
    return [[line.get_label() for line in lines] for lines in out.lines.flat]


def _line(out, label, index=(0, 0)):
    return next(line for line in out.lines[index] if line.get_label() == label)


def test_the_order_sweep_plot_carries_each_fit_per_order_and_the_criterion(result):
    out = result.plot()
    assert isinstance(out, control.ControlPlot) and out.axes.shape == (2, 1)
    assert _labels(out)[0] == ["discrete arx", "discrete arx (estimation)", "discrete oe", "discrete oe (estimation)",
                               f"selected: discrete {result.fit} order {result.order}"]
    for fit in ("arx", "oe"):
        rows = sorted((r for r in result.rows if r.fit == fit), key=lambda r: r.order)
        validation = _line(out, f"discrete {fit}")
        assert validation.get_xdata().tolist() == [r.order for r in rows] == [2, 3, 4]
        assert np.array_equal(validation.get_ydata(), [r.validation_fit for r in rows])
        assert np.array_equal(_line(out, f"discrete {fit} (estimation)").get_ydata(), [r.estimation_fit for r in rows])
        assert np.array_equal(_line(out, f"discrete {fit}", (1, 0)).get_ydata(), [r.aic for r in rows])
    star = out.lines[0, 0][-1]
    assert star.get_xdata().tolist() == [result.order] and star.get_ydata().tolist() == [result.selected.validation_fit]
    assert out.axes[1, 0].get_ylabel() == "AIC"   # parsimony selects by fit: AIC below by default


def test_the_criterion_can_be_chosen_and_a_wrong_one_is_refused(result):
    out = result.plot(criterion="fpe")
    assert out.axes[1, 0].get_yscale() == "log" and out.axes[1, 0].get_ylabel() == "FPE"
    rows = sorted((r for r in result.rows if r.fit == "oe"), key=lambda r: r.order)
    assert np.array_equal(_line(out, "discrete oe", (1, 0)).get_ydata(), [r.fpe for r in rows])
    with pytest.raises(ConfigError, match="'criterion': 'bic'; expected one of 'aic', 'mdl', 'fpe'"):
        result.plot(criterion="bic")
    with pytest.raises(ConfigError, match="'plot_type': 'nyquist'; expected one of 'orders', 'bode', 'validation'"):
        result.plot("nyquist")


def test_the_plot_draws_into_given_axes(result):
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 1)
    out = result.plot(ax=axes)
    assert out.figure is figure and out.axes[0, 0] is axes[0] and len(axes[0].get_lines()) == 5
    with pytest.raises(ConfigError, match="'ax'.*expected an array of 2 x 1 matplotlib Axes"):
        result.plot(ax=axes[0])


def test_frequency_data_are_python_control_frd_of_the_chosen_systems(result):
    plant = result.to_frd()
    omega = plant.omega
    assert plant.frdata.shape == (1, 1, 400) and plant.dt == 0 and (omega[0], omega[-1]) == pytest.approx((1e-2, 1e4))
    for which, system in (("plant", result.plant), ("discrete", result.plant_discrete),
                          ("closed_loop", result.closed_loop)):
        data = result.to_frd(which)
        expected = control.frequency_response(system, data.omega).frdata[0, 0]
        assert np.all(np.abs(data.frdata[0, 0] - expected) <= _evaluation_rtol(system, data.omega) * np.abs(expected))
    discrete = result.to_frd("discrete")
    assert discrete.dt == DT and discrete.omega[-1] <= np.pi / DT
    given = result.to_frd(omega=[1.0, 10.0])
    assert given.omega.tolist() == [1.0, 10.0]
    with pytest.raises(ConfigError, match="'which': 'truth'"):
        result.to_frd("truth")


def test_the_bode_comparison_draws_the_identified_plant_and_the_references(result):
    out = result.plot("bode", reference={"truth": PLANT})
    assert out.axes.shape == (2, 1)
    identified = f"identified G(s) (discrete {result.fit} order {result.order})"
    assert _labels(out) == [[identified, "truth"]] * 2
    omega = result.to_frd().omega
    magnitude = _line(out, "truth").get_ydata()
    assert np.allclose(magnitude, np.abs(control.frequency_response(PLANT, omega).frdata[0, 0]), rtol=1e-9)
    assert np.allclose(_line(out, identified).get_ydata(), np.abs(result.to_frd().frdata[0, 0]), rtol=1e-9)
    assert _labels(result.plot("bode", reference=PLANT))[0] == [identified, "reference"]


def test_the_validation_plot_shows_measured_model_and_residual(result):
    out = result.plot("validation")
    follow = result.validation
    assert out.axes.shape == (2, 1)
    model = _line(out, f"set-point following, fit {follow.fit:.2f} %")
    assert np.array_equal(model.get_ydata(), follow.yhat)
    assert np.allclose(model.get_xdata(), DT * np.arange(follow.y.size))
    step = max(1, follow.y.size // 400)
    measured = next(line for line in out.lines[0, 0] if line.get_label().startswith("measured y"))
    assert np.array_equal(measured.get_ydata(), follow.y[::step]) and measured.get_linestyle() == "None"
    assert np.array_equal(_line(out, "set-point r").get_ydata(), follow.r)
    assert np.allclose(_line(out, "measured - model", (1, 0)).get_ydata(), follow.y - follow.yhat)


def test_a_comparison_is_plotted_against_its_record(result, records):
    _, val = records
    comparison = compare(result.closed_loop, val, input="r")
    out = comparison.plot(val)
    model = _line(out, f"simulated from r, fit {comparison.fit:.2f} %")
    assert np.array_equal(model.get_xdata(), val.t) and np.array_equal(model.get_ydata(), comparison.yhat)
    assert np.allclose(_line(out, "measured - model", (1, 0)).get_ydata(), val.y - comparison.yhat)
    est, _ = records
    with pytest.raises(DataError, match="'record': 'est.csv' with .* samples; expected the record compared, 'val.csv'"):
        comparison.plot(est)
