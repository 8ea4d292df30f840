import control
import numpy as np
import pytest

from ilc.montecarlo import MonteCarloResult, monte_carlo, random_delta
from ilc.records import merge_arrays, split_arrays
from ilcbase.errors import ConfigError
from ilcbase.lti import freqresp, is_stable

DT = 0.004  # thesis sec. 5.6


@pytest.mark.parametrize("order", [0, 1, 2])
def test_random_delta_is_stable_with_the_stated_norm(order):
    rng = np.random.default_rng(7)
    w = np.concatenate([[0.0], np.logspace(-3, 6, 4000)])
    for _ in range(25):
        delta, norm = random_delta(rng, order)
        magnitude = np.abs(freqresp(delta, w)[:, 0, 0])
        assert is_stable(delta) and norm <= 1.0
        assert magnitude.max() <= norm * (1 + 1e-9)
        assert magnitude[-1] == pytest.approx(norm, rel=1e-6)  # attained as w -> inf


def test_random_delta_rejects_unknown_order():
    with pytest.raises(ConfigError, match="'order' = 3"):
        random_delta(np.random.default_rng(0), 3)


def test_thesis_controller_converges_for_every_sampled_delta(thesis, thesis_reference):
    # (5.1) holds for the thesis controller (peak 0.6312), so every ||Delta|| <= 1 must converge,
    # and the contraction of each true loop must stay below 1.
    result = monte_carlo(thesis["Gn"], thesis["C"], thesis["W1"], thesis["W2"], thesis_reference(DT), DT, 30,
                         samples=30, seed=3)
    assert result.fraction_converged == 1.0 and result.stable.all()
    assert np.all(result.contraction_peak < 1.0)
    assert result.worst_final_rms == result.rms[result.worst_index, -1] == result.rms[:, -1].max()
    assert sorted(set(result.orders.tolist())) == [0, 1, 2]
    again = monte_carlo(thesis["Gn"], thesis["C"], thesis["W1"], thesis["W2"], thesis_reference(DT)[:200], DT, 2,
                        samples=30, seed=3)
    assert all(a.num[0][0].tolist() == b.num[0][0].tolist() for a, b in zip(result.deltas, again.deltas))


def test_a_weight_beyond_the_design_does_not_converge_everywhere(thesis, thesis_reference):
    # W1 = 4/(0.1 s + 1) breaks (5.1): |W1 S_G| > 1 at low frequency for Delta near -1. Where it
    # contracts it does so slowly (0.77-0.95 per trial), hence 80 trials.
    result = monte_carlo(thesis["Gn"], thesis["C"], thesis["W1_high"], thesis["W2"], thesis_reference(DT), DT, 80,
                         samples=12, seed=5, orders=[0])
    assert 0.0 < result.fraction_converged < 1.0
    growing = result.contraction_peak > 1.0
    assert growing.any() and not result.converged[growing].any()


def test_monte_carlo_round_trips(thesis, thesis_reference):
    result = monte_carlo(thesis["Gn"], thesis["C"], thesis["W1"], thesis["W2"], thesis_reference(DT)[:300], DT, 3,
                         samples=4, seed=1)
    payload, arrays = split_arrays(result.to_dict())
    back = MonteCarloResult.from_dict(merge_arrays(payload, arrays))
    np.testing.assert_array_equal(back.rms, result.rms)
    assert back.fraction_converged == result.fraction_converged and payload["summary"]["samples"] == 4


def test_monte_carlo_validates(thesis, thesis_reference):
    with pytest.raises(ConfigError, match="'orders'"):
        monte_carlo(thesis["Gn"], thesis["C"], thesis["W1"], thesis["W2"], thesis_reference(DT), DT, orders=[5])
    with pytest.raises(ConfigError, match="'samples' = 0"):
        monte_carlo(thesis["Gn"], thesis["C"], thesis["W1"], thesis["W2"], thesis_reference(DT), DT, samples=0)


@pytest.fixture(scope="session")
def dk_controller(thesis_design):
    """The controller of the D-K issue (issue 4): the session's thesis design (tests/conftest.py)."""
    design, _ = thesis_design
    assert isinstance(design.controller, control.LTI) and design.rp_achieved
    return design.controller


def test_dk_controller_converges_for_200_random_delta(thesis, thesis_reference, dk_controller):
    # Acceptance: with the mu-synthesis controller, 200 random admissible Delta all converge,
    # as the robust performance condition guarantees.
    result = monte_carlo(thesis["Gn"], dk_controller, thesis["W1"], thesis["W2"], thesis_reference(DT), DT, 30,
                         samples=200, seed=2026)
    assert result.fraction_converged == 1.0
    assert np.all(result.contraction_peak < 1.0)


def test_the_exported_controller_runs_its_digital_loop_for_every_delta(thesis, thesis_reference):
    from robust import discretize, learning_law

    exported, law = discretize(thesis["C"], DT), learning_law(thesis["W1"], DT)
    yd = thesis_reference(DT)[:1500]
    result = monte_carlo(thesis["Gn"], exported.implementation, law, thesis["W2"], yd, DT, 20, samples=6, seed=5)
    assert result.stable.all() and result.fraction_converged == 1.0
    # the thesis controller at 4 ms keeps |W1 S_G| < 1 on every sampled true loop
    assert np.all(result.contraction_peak < 1.0)
    # each row is the digital trials of that Delta
    from ilc import robust_ilc
    from robust import perturbed_plant
    first = robust_ilc(perturbed_plant(thesis["Gn"], thesis["W2"], result.deltas[0]), exported.implementation, law,
                       yd, DT, 20)
    np.testing.assert_allclose(result.rms[0], first.rms, rtol=1e-10)


def test_the_sampled_set_is_the_zoh_plant_perturbed_at_the_w_plane_frequencies(thesis, thesis_reference):
    """uncertainty="sampled": G(z) = ZOH(Gn) (1 + Delta W2) with Delta and W2 read at the w-plane
    frequency w = (2/T) tan(omega T/2) (their Tustin images on the unit circle), the set a design
    at T covers; checked through each sample's contraction peak max |W1 S| on an independent grid
    evaluation."""
    from ilc.sampled import hold_equivalent
    from robust import discretize, learning_law

    exported, law = discretize(thesis["C"], DT), learning_law(thesis["W1"], DT)
    yd = thesis_reference(DT)[:500]
    result = monte_carlo(thesis["Gn"], exported.implementation, law, thesis["W2"], yd, DT, 3, samples=6, seed=2,
                         uncertainty="sampled")
    assert result.uncertainty == "sampled" and MonteCarloResult.from_dict(result.to_dict()).uncertainty == "sampled"
    assert result.stable.all()
    omega = np.logspace(-3, np.log10(np.pi / DT), 400)
    w = 2 / DT * np.tan(omega * DT / 2)
    Gd = freqresp(hold_equivalent(thesis["Gn"], DT), omega)[:, 0, 0]
    C, W1 = freqresp(exported.implementation, omega)[:, 0, 0], freqresp(law.implementation, omega)[:, 0, 0]
    W2 = freqresp(thesis["W2"], w)[:, 0, 0]
    for delta, peak in zip(result.deltas, result.contraction_peak):
        G = Gd * (1 + freqresp(delta, w)[:, 0, 0] * W2)
        # same grid as the result's: agreement to rounding of two evaluations of one response
        assert np.isclose(np.max(np.abs(W1 / (1 + G * C))), peak, rtol=1e-8)


def test_the_sampled_set_needs_a_discrete_controller(thesis, thesis_reference):
    with pytest.raises(ConfigError, match="'uncertainty' = 'sampled' needs a discrete controller"):
        monte_carlo(thesis["Gn"], thesis["C"], thesis["W1"], thesis["W2"], thesis_reference(DT)[:100], DT, 2,
                    samples=2, uncertainty="sampled")
    with pytest.raises(ConfigError, match="'uncertainty'"):
        monte_carlo(thesis["Gn"], thesis["C"], thesis["W1"], thesis["W2"], thesis_reference(DT)[:100], DT, 2,
                    samples=2, uncertainty="other")


def test_recursive_monte_carlo_matches_the_fft_path(thesis, thesis_reference):
    # Same draws, the trials draw by draw by FFT convolution or by recursion (the digital learning
    # law by its sections' state space or by sosfilt), or all draws together ("auto" = "batch"):
    # equal to rounding; 1e-9 is the
    # issue's bound. W2 scaled by 10 makes some draws' loops unstable: both paths must see the same.
    from robust import discretize, learning_law

    yd = thesis_reference(DT)[:500]
    digital, law = discretize(thesis["C"], DT).implementation, learning_law(thesis["W1"], DT)
    for controller, W1, uncertainty in [(thesis["C"], thesis["W1"], "continuous"), (digital, law, "sampled")]:
        fft, *others = [monte_carlo(thesis["Gn"], controller, W1, 10 * thesis["W2"], yd, DT, 4, samples=6, seed=2,
                                    uncertainty=uncertainty, method=method) for method in ("fft", "recursive", "auto")]
        assert 0 < fft.stable.sum() < 6
        for run in others:
            np.testing.assert_array_equal(run.stable, fft.stable)
            np.testing.assert_allclose(run.rms, fft.rms, rtol=1e-9)   # NaN rows where unstable, on both
            np.testing.assert_allclose(run.contraction_peak, fft.contraction_peak, rtol=1e-9)
            np.testing.assert_array_equal(run.converged, fft.converged)
    with pytest.raises(ConfigError, match="'method' = 'lfilter'"):
        monte_carlo(thesis["Gn"], thesis["C"], thesis["W1"], thesis["W2"], yd, DT, samples=2, method="lfilter")


def test_batched_trials_with_a_foh_held_learned_input(thesis, thesis_reference):
    # With hold = "foh" the learned path has the FOH equivalent's initial-state term, which the
    # batched convolution adds separately: it must still give the draw-by-draw FFT results.
    yd = thesis_reference(DT)[:300]
    runs = [monte_carlo(thesis["Gn"], thesis["C"], thesis["W1"], thesis["W2"], yd, DT, 3, samples=3, seed=4,
                        hold="foh", method=method) for method in ("fft", "batch")]
    np.testing.assert_allclose(runs[1].rms, runs[0].rms, rtol=1e-9)


def test_convolution_trials_are_the_trial_by_trial_loop(thesis, thesis_reference):
    # The commuting-convolution form (one convolution per trial) against the trial-by-trial loop
    # (loop convolution, then the learning law's sections) on the same digital loops, 30 trials:
    # the same trials to rounding. The map is a contraction (peak < 1), so rounding does not grow
    # from trial to trial; 1e-11 of the RMS leaves three orders over the ~1e-14 of a 5,001-sample run.
    import scipy.signal

    from ilc.montecarlo import _batch_trials
    from ilc.sampled import digital_loop
    from robust import discretize, learning_law, perturbed_plant

    yd = thesis_reference(DT)[:800]
    C, law = discretize(thesis["C"], DT).implementation, learning_law(thesis["W1"], DT)
    loops = [digital_loop(perturbed_plant(thesis["Gn"], thesis["W2"], d), C, DT, yd.size, method="recursive")
             for d in (-0.4, 0.0, 0.5)]
    learn = lambda u: scipy.signal.sosfilt(law.sos, u, axis=-1)  # noqa: E731
    commuting = _batch_trials(loops, learn, yd, 30, toeplitz=True)
    stepwise = _batch_trials(loops, learn, yd, 30, toeplitz=False)
    np.testing.assert_allclose(commuting[0], stepwise[0], rtol=1e-11)
    np.testing.assert_allclose(commuting[1], stepwise[1], rtol=0, atol=1e-11 * stepwise[0][:, :1].ravel().max())
    assert np.all(stepwise[0][:, -1] < 0.1 * stepwise[0][:, 0])   # the trials did learn


def test_a_sampled_set_member_is_the_perturbed_zoh_plant(thesis):
    # _sampled_set assembles G(z) = ZOH(Gn)(z) (1 + Delta(z) W2(z)) from the factors' matrices;
    # against the factors' responses multiplied on a grid (Delta and W2 at the w-plane frequency):
    # one response evaluated two ways, 1e-10 relative for a Delta with w0 up to 10^3 rad/s
    # (coefficients ~10^6) over a loop with poles near z = 1.
    from ilc.montecarlo import _sampled_set
    from ilc.sampled import hold_equivalent

    plant = _sampled_set(thesis["Gn"], thesis["W2"], DT)
    omega = np.logspace(-3, np.log10(np.pi / DT), 300)
    w = 2 / DT * np.tan(omega * DT / 2)
    Gd, W2 = freqresp(hold_equivalent(thesis["Gn"], DT), omega)[:, 0, 0], freqresp(thesis["W2"], w)[:, 0, 0]
    deltas = [random_delta(np.random.default_rng(s), order) for s in range(4) for order in (0, 1, 2)]
    deltas.append((control.tf([-0.9, 2 * -0.9 * -0.04 * 1e3, -0.9 * 1e6], [1.0, 2 * 0.05 * 1e3, 1e6]), 0.9))
    for delta, _ in deltas:
        G = plant(delta)
        states = hold_equivalent(thesis["Gn"], DT).nstates + control.ss(thesis["W2"]).nstates + np.size(delta.poles())
        assert G.dt == DT and G.nstates == states
        expected = Gd * (1 + freqresp(delta, w)[:, 0, 0] * W2)
        np.testing.assert_allclose(freqresp(G, omega)[:, 0, 0], expected, rtol=1e-10)
