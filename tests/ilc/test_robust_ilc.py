import control
import numpy as np
import pytest
import scipy.linalg

from ilc.records import merge_arrays, split_arrays
from ilc.norms import rms
from ilc.robust_ilc import RobustILCResult, frequency_contraction, limit_error, robust_ilc
from ilcbase.errors import ConfigError, DataError, ModelError

DT = 0.004  # the rig's sampling period, thesis sec. 5.6


@pytest.fixture(scope="module")
def thesis_run(thesis, thesis_reference):
    return robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], thesis_reference(DT), DT, 30)


def test_error_converges_to_the_lifted_sampled_data_fixed_point(thesis_run, lifted_fixed_point):
    # Acceptance: the simulator's own fixed point, solved independently as an N x N system.
    e30 = thesis_run.errors[-1]
    assert rms(e30 - lifted_fixed_point) <= 1e-6 * rms(lifted_fixed_point)


@pytest.mark.parametrize("w1_key, iterations", [("W1", 30), ("W1_high", 150)])
def test_rms_matches_the_continuous_limit_and_the_gap_shrinks_with_dt(thesis, w1_key, iterations, thesis_reference):
    # (5.2) in continuous time vs the sampled-data loop: the gap is sampling (ZOH of V and
    # W1), so 5 % at 4 ms, 1 % at 1 ms (issue 5 acceptance), and smaller at the finer step.
    gaps = {}
    for dt, tolerance in [(0.004, 0.05), (0.001, 0.01)]:
        run = robust_ilc(thesis["G_half"], thesis["C"], thesis[w1_key], thesis_reference(dt), dt, iterations)
        gaps[dt] = abs(run.rms[-1] / run.limit_rms - 1.0)
        assert gaps[dt] <= tolerance
        assert run.final_change < 1e-6  # converged: the comparison is with the fixed point
    assert gaps[0.001] < 0.5 * gaps[0.004]


def test_high_w1_trial_30_is_short_of_its_limit_by_the_contraction(thesis, thesis_reference):
    # W1 = 4/(0.1 s + 1): |W1 S_G| = 0.885 at the reference frequency, so trial 30 still
    # differs from the nonzero limit by about 0.885^29 |W1 T / (1 - W1)| ~ 3 %, whatever dt.
    run = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1_high"], thesis_reference(DT), DT, 30)
    assert run.limit_rms > 100  # the nonzero limit of sec. 5.5
    gap = 1.0 - run.rms[-1] / run.limit_rms
    assert 0.02 < gap < 0.05
    assert run.contraction.peak == pytest.approx(0.885, abs=2e-3)


def test_unity_w1_falls_by_two_orders_then_grows(thesis, thesis_reference):
    # W1 = 1: (5.2) promises zero error, but max |S_G| > 1 for Delta = 0.5 (the controller was
    # designed for W1 = 1/(0.09 s + 1)), so the band where |W1 S_G| > 1 grows every trial.
    run = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1_unity"], thesis_reference(DT), DT, 40)
    assert run.limit_rms == 0.0
    best = int(np.argmin(run.rms))
    assert run.rms[best] < run.rms[0] / 100
    assert run.rms[-1] > 10 * run.rms[best] and best < 20
    c = run.contraction
    assert c.peak > 1.1 and any(lo <= c.peak_omega <= hi for lo, hi in c.growing)
    assert c.continuous[-1] > 0.95  # |W1 S| -> 1 at high frequency: (5.1) cannot hold strictly
    assert "exceeds 1" in run.diagnosis and "grows" in run.diagnosis


def test_designed_w1_contracts_everywhere(thesis_run):
    c = thesis_run.contraction
    assert c.peak < 0.25 and c.growing == []
    assert "stays below 1" in thesis_run.diagnosis
    # continuous factor checked against python-control's own frequency response
    G, C, W1 = thesis_run.systems["plant"], thesis_run.systems["controller"], thesis_run.systems["W1"]
    w = c.omega[::400]
    expected = np.abs([complex(W1(1j * x) / (1 + C(1j * x) * G(1j * x))) for x in w])
    np.testing.assert_allclose(c.continuous[::400], expected, rtol=1e-9)


def _forced_response_trials(G, C, W1, yd, dt, K, hold):
    """Reference implementation: python-control forced_response per trial."""
    S = control.feedback(control.ss([], [], [], [[1.0]]), control.ss(C) * control.ss(G))
    r_to = [S, control.ss(C) * S]
    v_to = [-control.ss(G) * S, S]
    t = np.arange(yd.size) * dt
    if hold == "zoh":
        r_to = [control.c2d(s, dt, "foh") for s in r_to]
        v_to = [control.c2d(s, dt, "zoh") for s in v_to]
        W = control.c2d(control.ss(W1), dt, "zoh")
    else:
        W = control.ss(W1)

    def sim(sys, u):
        return np.asarray(control.forced_response(sys, t, u).outputs).reshape(-1)

    e_r, u_r = sim(r_to[0], yd), sim(r_to[1], yd)
    V, errors = np.zeros(yd.size), []
    for _ in range(K):
        e, u = e_r + sim(v_to[0], V), u_r + sim(v_to[1], V)
        errors.append(e)
        V = sim(W, u)
    return np.array(errors)


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_trials_agree_with_forced_response_trials(thesis, hold, thesis_reference):
    dt, yd = 0.004, thesis_reference(0.004)[:1001]
    ours = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], yd, dt, 5, hold=hold).errors
    theirs = _forced_response_trials(thesis["G_half"], thesis["C"], thesis["W1"], yd, dt, 5, hold)
    assert np.max(np.abs(ours - theirs)) <= 1e-8 * np.max(np.abs(theirs))


def test_implementation_filter_is_in_the_loop(thesis, thesis_reference):
    # sec. 5.6: a 10 rad/s first-order low-pass in series with C; its limit (5.2) uses F C G.
    yd = thesis_reference(DT)
    run = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], yd, DT, 30, filter=thesis["F"])
    G, C, W1, F = thesis["G_half"], thesis["C"], thesis["W1"], thesis["F"]
    w = 17.7  # where the filtered design violates (5.1) (thesis: peak 1.0781 near 17.7 rad/s)
    expected = abs(complex(W1(1j * w) / (1 + F(1j * w) * C(1j * w) * G(1j * w))))
    assert np.interp(w, run.contraction.omega, run.contraction.continuous) == pytest.approx(expected, rel=1e-3)
    assert run.limit_rms == pytest.approx(rms(limit_error(G, C, W1, yd, DT, filter=F)))
    assert abs(run.rms[-1] / run.limit_rms - 1) < 0.05
    unfiltered = limit_error(G, C, W1, yd, DT)
    assert not np.allclose(run.limit_error, unfiltered, rtol=1e-3)


def test_higher_order_truth_plant(thesis, thesis_reference):
    # The identified (4.5) as the "truth" under the controller designed on its reduction.
    run = robust_ilc(thesis["G"], thesis["C"], thesis["W1"], thesis_reference(DT), DT, 10)
    assert run.stability_margin > 0 and run.rms[-1] < run.rms[0] / 20


def test_result_round_trips_exactly(thesis, thesis_reference):
    yd = thesis_reference(DT)[:501]
    run = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], yd, DT, 3, filter=thesis["F"])
    payload, arrays = split_arrays(run.to_dict())
    back = RobustILCResult.from_dict(merge_arrays(payload, arrays))
    for name in ("reference", "errors", "inputs", "learned", "rms", "sup", "limit_error"):
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name))
    assert back.contraction.peak == run.contraction.peak and back.diagnosis == run.diagnosis
    assert back.systems["filter"].dcgain() == pytest.approx(1.0)
    assert "errors" in arrays and all(isinstance(v, np.ndarray) for v in arrays.values())


def test_bad_inputs_raise_clear_errors(thesis, thesis_reference):
    G, C, W1 = thesis["G_half"], thesis["C"], thesis["W1"]
    yd = thesis_reference(DT)[:100]
    with pytest.raises(DataError, match="'reference': expected a 1-D signal of at least two samples"):
        robust_ilc(G, C, W1, [1.0], DT)
    with pytest.raises(DataError, match="'reference': sample 3 is nan"):
        robust_ilc(G, C, W1, [0.0, 1.0, 2.0, np.nan], DT)
    with pytest.raises(ConfigError, match="'dt' = 0.0: expected a finite sample time > 0"):
        robust_ilc(G, C, W1, yd, 0.0)
    with pytest.raises(ConfigError, match="'dt' = -0.004"):
        robust_ilc(G, C, W1, yd, -0.004)
    with pytest.raises(ModelError, match="W1 has poles .*10.* outside the stability region"):
        robust_ilc(G, C, control.tf([1], [1, -10]), yd, DT)
    with pytest.raises(ModelError, match="W1 is improper"):
        robust_ilc(G, C, control.tf([1, 0], [1]), yd, DT)
    with pytest.raises(ConfigError, match="'iterations' = 0"):
        robust_ilc(G, C, W1, yd, DT, 0)
    with pytest.raises(ModelError, match="unstable \\(closed-loop pole"):
        robust_ilc(G, -C, W1, yd, DT)
    with pytest.raises(ModelError, match="'plant': expected a continuous-time system"):
        robust_ilc(control.c2d(G, DT), C, W1, yd, DT)
    with pytest.raises(ConfigError, match="'hold' = 'tustin'"):
        robust_ilc(G, C, W1, yd, DT, hold="tustin")


def test_frequency_contraction_validates(thesis):
    with pytest.raises(ModelError, match="W1 has poles"):
        frequency_contraction(thesis["Gn"], thesis["C"], control.tf([1], [1, -1]), [1.0], dt=DT)


def test_limit_5_2_without_a_stable_meaning(thesis, thesis_reference):
    # W1 = 4/(0.1 s + 1) on the nominal plant: 1 - W1 + C Gn < 0 at s = 0, so (1 - W1)/(1 - W1 + C Gn)
    # has a real right half-plane pole; the API raises, the trial result says None.
    yd = thesis_reference(DT)[:500]
    with pytest.raises(ModelError, match=r"\(5.2\) is unstable: 1 - W1 \+ F C G has a zero at"):
        limit_error(thesis["Gn"], thesis["C"], thesis["W1_high"], yd, DT)
    run = robust_ilc(thesis["Gn"], thesis["C"], thesis["W1_high"], yd, DT, 2)
    assert run.limit_error is None and run.limit_rms is None
    assert run.contraction.peak > 1.0  # and its learning does not contract at low frequency


def test_reference_must_be_numbers(thesis):
    with pytest.raises(DataError, match="'reference': expected an array of numbers"):
        robust_ilc(thesis["Gn"], thesis["C"], thesis["W1"], ["a", "b"], DT)


# ----- the digital loop (issue 9): the exported controller and learning law ----------------------

import ctypes  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402

from robust import discretize, export_controller  # noqa: E402

COMPILER = shutil.which("cc") or shutil.which("gcc")


def _lifted_digital_fixed_point(G, controller, law, yd):
    """V = T_w (T_uv V + T_ur y_d) solved as an N x N system from python-control's own discrete closed
    loops (ZOH plant by c2d): independent of ilc.sampled and of the limit's transfer function."""
    Gd = control.c2d(control.ss(G), DT, "zoh")
    one = control.ss([], [], [], [[1.0]], DT)
    S = control.feedback(one, controller * Gd)
    n = yd.size
    toeplitz = lambda sys: scipy.linalg.toeplitz(_pulse(sys, n), np.zeros(n))  # noqa: E731
    T_w, T_uv, T_ur = toeplitz(law.system), toeplitz(S), toeplitz(controller * S)
    V = np.linalg.solve(np.eye(n) - T_w @ T_uv, T_w @ (T_ur @ yd))
    return toeplitz(S) @ yd - toeplitz(Gd * S) @ V


def _pulse(sys, n):
    pulse = np.zeros(n)
    pulse[0] = 1.0
    return np.asarray(control.forced_response(sys, np.arange(n) * DT, pulse).outputs).reshape(-1)


def test_digital_trials_converge_to_the_digital_loops_fixed_point(thesis, exported, thesis_reference):
    discrete, law = exported
    yd = thesis_reference(DT)[:600]
    run = robust_ilc(thesis["G_half"], discrete.implementation, law, yd, DT, 40)
    assert run.digital and run.contraction.continuous is None and run.hold == "zoh"
    fixed = _lifted_digital_fixed_point(thesis["G_half"], discrete.system, law, yd)
    # the limit is the lifted fixed point (to the conditioning of the 600 x 600 solve) ...
    assert rms(run.limit_error - fixed) <= 1e-8 * rms(fixed)
    # ... and the trials reach it: the contraction peak 0.22 leaves 0.22^39 ~ 1e-26 of the start
    assert rms(run.errors[-1] - fixed) <= 1e-8 * rms(fixed)
    assert 0 < run.stability_margin < 0.01   # slow closed-loop pole near z = 1, inside the circle
    assert run.systems["learning"].dt == DT


def test_digital_and_continuous_limits_agree_at_4_ms_for_the_thesis_controller(thesis, exported, thesis_reference):
    # The thesis controller is slow against 4 ms: its digital loop's limit is within 5 % of (5.2).
    discrete, law = exported
    yd = thesis_reference(DT)
    digital = robust_ilc(thesis["G_half"], discrete.implementation, law, yd, DT, 30)
    continuous = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], yd, DT, 30)
    assert digital.rms[-1] == pytest.approx(digital.limit_rms, rel=1e-6)
    assert digital.limit_rms == pytest.approx(continuous.limit_rms, rel=0.05)


@pytest.mark.parametrize("plant_key", ["G", "G_half"])   # (4.5) strictly proper; (1 + 0.5 W2) Gn biproper
def test_rig_kernel_without_binding_effects_is_the_linear_loop(thesis, exported, thesis_reference, plant_key):
    discrete, law = exported
    yd = thesis_reference(DT)[:800]
    linear = robust_ilc(thesis[plant_key], discrete.implementation, law, yd, DT, 3)
    # a 1e9 V limit never binds; the loop equation with the plant's feedthrough is solved exactly
    kernel = robust_ilc(thesis[plant_key], discrete.implementation, law, yd, DT, 3, saturation=1e9)
    assert kernel.rig is not None and np.all(kernel.saturated == 0)
    np.testing.assert_allclose(kernel.errors, linear.errors, rtol=0, atol=1e-9 * np.abs(linear.errors).max())
    np.testing.assert_allclose(kernel.inputs, linear.inputs, rtol=0, atol=1e-9 * np.abs(linear.inputs).max())


def test_rig_effects(thesis, exported, thesis_reference):
    discrete, law = exported
    yd = thesis_reference(DT)[:1000]
    G, C = thesis["G_half"], discrete.implementation
    linear = robust_ilc(G, C, law, yd, DT, 2)
    coarse = robust_ilc(G, C, law, yd, DT, 2, quantization=0.05)
    gap = rms(coarse.errors[-1] - linear.errors[-1])
    assert 0 < gap < 0.05   # rounding to 0.05 deg: an error of the order of a count, not more
    limited = robust_ilc(G, C, law, yd, DT, 3, saturation=2.0)
    assert np.max(np.abs(limited.inputs)) <= 2.0 and limited.saturated[0] > 0
    # anti-windup: V is learned from the applied command, so it stays within |W1| x the limit
    assert np.max(np.abs(limited.learned)) <= 2.0 * (1 + 1e-12)
    noisy = [robust_ilc(G, C, law, yd, DT, 2, noise=0.02, seed=s).errors for s in (1, 1, 2)]
    np.testing.assert_array_equal(noisy[0], noisy[1])
    assert not np.array_equal(noisy[0], noisy[2])
    assert "saturated" in limited.diagnosis and limited.to_dict()["rig"]["saturation"] == 2.0


def test_digital_result_round_trips(thesis, exported, thesis_reference):
    discrete, law = exported
    run = robust_ilc(thesis["G_half"], discrete.implementation, law, thesis_reference(DT)[:300], DT, 2,
                     saturation=5.0, noise=0.01)
    back = RobustILCResult.from_dict(merge_arrays(*split_arrays(run.to_dict())))
    assert back.digital and back.rig == run.rig and back.contraction.continuous is None
    np.testing.assert_array_equal(back.saturated, run.saturated)
    np.testing.assert_array_equal(back.errors, run.errors)


def test_digital_loop_errors(thesis, exported, thesis_reference):
    discrete, law = exported
    yd = thesis_reference(DT)[:100]
    with pytest.raises(ConfigError, match="'quantization', 'noise' and 'saturation' are effects of the digital loop"):
        robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], yd, DT, saturation=10.0)
    with pytest.raises(ConfigError, match="'hold' = 'foh': a digital controller's command is held by the DAC"):
        robust_ilc(thesis["G_half"], discrete.implementation, law, yd, DT, hold="foh")
    with pytest.raises(ModelError, match="expected a discrete controller with sample time dt = 0.002"):
        robust_ilc(thesis["G_half"], discrete.implementation, thesis["W1"], yd, 0.002)
    with pytest.raises(ModelError, match="the learning law was exported for dt = 0.004 s, the trials run at 0.002"):
        robust_ilc(thesis["G_half"], discretize(thesis["C"], 0.002).implementation, law, yd, 0.002)
    with pytest.raises(ModelError, match=r"digital loop .* is unstable at dt = 0.004 s \(closed-loop pole at z = "):
        robust_ilc(thesis["G_half"], -discrete.implementation, law, yd, DT)
    with pytest.raises(ConfigError, match="'saturation' = -1: expected a positive number or None"):
        robust_ilc(thesis["G_half"], discrete.implementation, law, yd, DT, saturation=-1)
    with pytest.raises(ConfigError, match=r"'iterations' = 1000000000 trials of 100 samples need about 2.18 TiB"):
        robust_ilc(thesis["G_half"], discrete.implementation, law, yd, DT, 10**9)


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc or gcc) on this machine: the exported C code "
                                             "cannot be compiled here")
def test_trials_through_the_exported_c_code_match_the_python_trials(thesis, exported, thesis_reference, tmp_path):
    """Issue 9 acceptance: the C step and learning functions, compiled and called through ctypes,
    closing the loop around the ZOH plant (4.5), reproduce the simulator's digital trials."""
    discrete, law = exported
    paths = export_controller(discrete, tmp_path / "link2", ("c",), c_name="link2", learning=law)
    library = tmp_path / "liblink2.so"
    subprocess.run([COMPILER, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-shared", "-fPIC",
                    str(paths["c"]), "-o", str(library)], check=True, capture_output=True)
    lib = ctypes.CDLL(str(library))
    state = (ctypes.c_double * (2 * discrete.sos.shape[0]))()
    lib.link2_step.restype = ctypes.c_double
    lib.link2_step.argtypes = [ctypes.c_void_p, ctypes.c_double]
    lib.link2_reset.argtypes = [ctypes.c_void_p]
    buffer = ctypes.POINTER(ctypes.c_double)
    lib.link2_learn.argtypes = [buffer, buffer, buffer, ctypes.c_long]

    G = thesis["G"]   # (4.5): strictly proper, so the sample is read before the command it produces
    Gd = control.c2d(control.ss(G), DT, "zoh")
    Phi, Gamma, Cg = Gd.A, Gd.B[:, 0], Gd.C[0]
    yd = thesis_reference(DT)[:1500]
    n, trials = yd.size, 4
    V, c_errors = np.zeros(n), []
    for _ in range(trials):
        lib.link2_reset(state)
        x, e, U = np.zeros(Phi.shape[0]), np.empty(n), np.empty(n)
        for k in range(n):
            e[k] = yd[k] - Cg @ x
            U[k] = lib.link2_step(state, float(e[k]))
            x = Phi @ x + Gamma * (U[k] + V[k])
        c_errors.append(e)
        nxt = np.empty(n)
        lib.link2_learn(V.ctypes.data_as(buffer), U.ctypes.data_as(buffer), nxt.ctypes.data_as(buffer), n)
        np.testing.assert_allclose(nxt, law.update(V, U), rtol=0, atol=1e-12 * np.abs(nxt).max())
        V = nxt
    python = robust_ilc(G, discrete.implementation, law, yd, DT, trials)
    # Same recursions, other realizations (c2d's ZOH of a tf vs ours of a balanced ss) and
    # operation order: rounding differences of ~1e-13, bounded by the stable loop -> 1e-9 of the scale.
    np.testing.assert_allclose(np.array(c_errors), python.errors, rtol=0, atol=1e-9 * np.abs(python.errors).max())


@pytest.mark.parametrize("omega, message", [([], "got 0 values"), ([1.0, np.nan], "with NaN or inf"),
                                            ([-1.0, 2.0], "")])
def test_an_empty_or_nan_contraction_grid_is_named(thesis, thesis_reference, omega, message):
    # issue 12: these used to end in numpy's "attempt to get argmax of an empty sequence"
    with pytest.raises(ConfigError, match=f"'omega': expected at least one positive, finite frequency.*{message}"):
        robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], thesis_reference(DT)[:50], DT, 1, omega=omega)


@pytest.mark.parametrize("digital", [False, True])
def test_recursive_trials_and_limit_match_the_fft_path(thesis, exported, thesis_reference, digital):
    # Acceptance (issue 13 item 6): the recursion and the FFT/forced_response path compute the
    # same samples by different summations: 1e-9 relative is the bound, rounding is ~1e-13.
    yd = thesis_reference(DT)[:800]
    controller, W1 = (exported[0].implementation, exported[1]) if digital else (thesis["C"], thesis["W1"])
    fft = robust_ilc(thesis["G_half"], controller, W1, yd, DT, 6, method="fft")
    rec = robust_ilc(thesis["G_half"], controller, W1, yd, DT, 6, method="recursive")
    for name in ("errors", "inputs", "learned", "limit_error"):
        a, b = getattr(rec, name), getattr(fft, name)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(b).max(), err_msg=name)
    np.testing.assert_allclose(rec.rms, fft.rms, rtol=1e-9)
    assert rec.final_change == pytest.approx(fft.final_change, rel=1e-6)   # a difference of near-equal trials


def test_keep_norms_stores_the_chosen_trials_and_every_norm(thesis, thesis_reference):
    yd = thesis_reference(DT)[:400]
    full = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], yd, DT, 5, method="recursive")
    lean = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], yd, DT, 5, keep="norms", keep_trials=(4, 2))
    assert lean.errors.shape == (2, yd.size) and lean.trials.tolist() == [2, 4] and lean.iterations == 5
    np.testing.assert_array_equal(lean.rms, full.rms)   # same method, same arithmetic
    np.testing.assert_array_equal(lean.sup, full.sup)
    np.testing.assert_array_equal(lean.error(4), full.errors[3])
    np.testing.assert_array_equal(lean.learned[0], full.learned[1])
    assert lean.final_change == full.final_change and lean.monotone == full.monotone
    back = RobustILCResult.from_dict(merge_arrays(*split_arrays(lean.to_dict())))
    assert back.trials.tolist() == [2, 4] and back.iterations == 5
    with pytest.raises(ConfigError, match="trial 3: its signals were not kept"):
        lean.error(3)
    default = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], yd, DT, 5, keep="norms")
    assert default.trials.tolist() == [1, 5]


def test_keep_norms_with_rig_effects(thesis, exported, thesis_reference):
    discrete, law = exported
    yd = thesis_reference(DT)[:300]
    full = robust_ilc(thesis["G_half"], discrete.implementation, law, yd, DT, 3, quantization=0.01, saturation=10.0)
    lean = robust_ilc(thesis["G_half"], discrete.implementation, law, yd, DT, 3, quantization=0.01, saturation=10.0,
                      keep="norms", keep_trials=[3], method="fft")
    np.testing.assert_array_equal(lean.rms, full.rms)
    np.testing.assert_array_equal(lean.saturated, full.saturated)
    np.testing.assert_array_equal(lean.inputs[0], full.inputs[2])


@pytest.mark.parametrize("options, message", [
    ({"keep": "some"}, "'keep' = 'some'"),
    ({"keep_trials": [1]}, "'keep_trials' chooses the trials kept with keep='norms'"),
    ({"keep": "norms", "keep_trials": [0, 2]}, r"'keep_trials' = \[0, 2\]: expected trial numbers from 1 to 3"),
    ({"keep": "norms", "keep_trials": [1.5]}, "expected trial numbers from 1 to 3, got 1.5"),
    ({"method": "lfilter"}, "'method' = 'lfilter'"),
])
def test_keep_and_method_are_validated(thesis, thesis_reference, options, message):
    with pytest.raises(ConfigError, match=message):
        robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], thesis_reference(DT)[:50], DT, 3, **options)


def test_the_error_plot_of_a_lean_run_shows_the_kept_trials(thesis, thesis_reference):
    import matplotlib

    matplotlib.use("Agg")
    lean = robust_ilc(thesis["G_half"], thesis["C"], thesis["W1"], thesis_reference(DT)[:200], DT, 4, keep="norms",
                      keep_trials=[2, 4])
    plot = lean.plot("error")
    labels = [line.get_label() for line in plot.axes[0, 0].get_lines()]
    assert "trial 2" in labels and "trial 4" in labels and "trial 1" not in labels
    with pytest.raises(ConfigError, match="trial 3: its signals were not kept"):
        lean.plot("error", trials=3)
