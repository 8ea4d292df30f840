import control
import numpy as np
import pytest

from ilc.sampled import Recursion, digital_loop, finite_response, hold_equivalent, sampled_loop
from ilcbase.errors import ConfigError, ModelError
from robust import tustin

DT = 0.004


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_hold_equivalent_matches_python_control_c2d(thesis, hold):
    ours, theirs = hold_equivalent(thesis["Gn"], DT, hold), control.c2d(thesis["Gn"], DT, hold)
    w = np.linspace(0.1, np.pi / DT, 50)
    a, b = ours.frequency_response(w).complex, theirs.frequency_response(w).complex
    # c2d works on python-control's unbalanced canonical realization -> ~1e-11 agreement
    np.testing.assert_allclose(a, b, rtol=1e-9)


def test_zoh_response_is_step_invariant(thesis):
    # ZOH equivalents reproduce the continuous step response at the samples exactly.
    t = np.arange(1500) * DT
    step = finite_response(thesis["G"], DT, t.size, "zoh")(np.ones(t.size))[:, 0]
    expected = control.step_response(thesis["G"], t).outputs.reshape(-1)
    np.testing.assert_allclose(step, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_foh_response_with_nonzero_first_sample_matches_forced_response(thesis):
    # forced_response assumes inputs linear between samples and the state at rest: the
    # initial-sample correction of the FOH equivalent is what makes u[0] != 0 exact.
    t = np.arange(2001) * DT
    u = 1.0 + np.sin(3 * t) + 0.3 * np.cos(20 * t)
    ours = finite_response(thesis["Gn"], DT, t.size, "foh")(u)[:, 0]
    theirs = control.forced_response(thesis["Gn"], t, u).outputs.reshape(-1)
    assert np.max(np.abs(ours - theirs)) <= 1e-12 * np.max(np.abs(theirs))


def test_loop_poles_are_the_closed_loop_poles(thesis):
    loop = sampled_loop(thesis["Gn"], thesis["C"], DT, 10)
    expected = control.feedback(thesis["C"] * thesis["Gn"], 1).poles()
    np.testing.assert_allclose(np.sort_complex(loop.poles), np.sort_complex(expected), rtol=1e-7)
    assert loop.reference.markov.shape == (10, 2, 1)


def test_loop_errors(thesis):
    with pytest.raises(ModelError, match="unstable \\(closed-loop pole at"):
        sampled_loop(thesis["Gn"], control.tf([-1.0], [1.0]), DT, 10)
    with pytest.raises(ModelError, match="ill-posed"):
        sampled_loop(control.tf([1.0], [1.0]), control.tf([-1.0], [1.0]), DT, 10)
    with pytest.raises(ConfigError, match="'hold' = 'linear'"):
        hold_equivalent(thesis["Gn"], DT, "linear")


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_recursion_gives_the_convolution_samples(thesis, hold):
    # Two computations of the same hold equivalent (Markov parameters by FFT vs the state
    # recursion): they differ by summation order only, so to rounding of the output's scale.
    u = np.sin(0.37 * np.arange(700)) + 0.5   # u[0] != 0: the FOH offset matters
    fft = finite_response(thesis["G_half"], DT, u.size, hold)(u)
    recursion = finite_response(thesis["G_half"], DT, u.size, hold, method="recursive")
    assert isinstance(recursion, Recursion)
    np.testing.assert_allclose(recursion(u), fft, rtol=0, atol=1e-11 * np.abs(fft).max())


def test_recursive_loops_give_the_convolution_loops(thesis):
    yd, v = 100 * np.sin(0.02 * np.arange(500)), np.cos(0.05 * np.arange(500))
    for build, controller in [(sampled_loop, thesis["C"]), (digital_loop, tustin(thesis["C"], DT))]:
        fft = build(thesis["G_half"], controller, DT, yd.size)
        recursive = build(thesis["G_half"], controller, DT, yd.size, method="recursive")
        assert recursive.method == "recursive" and isinstance(recursive.learned, Recursion)
        for a, b in [(recursive.reference(yd), fft.reference(yd)), (recursive.learned(v), fft.learned(v))]:
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-11 * np.abs(b).max())
    with pytest.raises(ConfigError, match="'method' = 'lfilter'"):
        sampled_loop(thesis["G_half"], thesis["C"], DT, 10, method="lfilter")
