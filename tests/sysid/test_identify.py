"""The identification stage: issue 2's and issue 10's acceptance figures, on bundled and own links."""

import warnings

import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, DesignError
from ilcbase.lti import freqresp
from sysid import (IdentificationWarning, LTIController, PDController, VirtualRig, square_wave,
                   varying_square_wave)
from sysid.identify import Identification, identify
from sysid.record import Record

# issue 2 (noise records) and issue 10 (realistic records, route "auto") acceptance:
# truth, band (rad/s), magnitude (dB) and phase (deg) limits
ACCEPTANCE = {"link1": ("thesis-g1", 0.1, 30.0, 2.0, 10.0), "link2": ("thesis-g2", 0.1, 50.0, 1.0, 6.0),
              "link1-realistic": ("thesis-g1", 0.1, 30.0, 3.0, 15.0),
              "link2-realistic": ("thesis-g2", 0.1, 50.0, 2.0, 12.0)}


def _errors(plant, truth, omega):
    ratio = freqresp(plant, omega)[:, 0, 0] / freqresp(truth, omega)[:, 0, 0]
    return np.max(np.abs(20 * np.log10(np.abs(ratio)))), np.max(np.abs(np.angle(ratio, deg=True)))


def _plant_errors(plant, truth, low, high):
    return _errors(plant, ilcdata.load_model(truth), np.logspace(np.log10(low), np.log10(high), 400))


def _band_errors(plant, truth, T):
    """Errors over the band where |T| > 0.1 (issue 10: where the records carry the plant)."""
    omega = np.logspace(-3, np.log10(0.999 * np.pi / 0.004), 3000)
    band = omega[np.abs(freqresp(T, omega)[:, 0, 0]) > 0.1]
    return _errors(plant, truth, band)


@pytest.mark.parametrize("link", list(ACCEPTANCE))
def test_recovered_plant_matches_the_truth_within_the_acceptance_band(identified, link):
    truth, low, high, db, deg = ACCEPTANCE[link]
    result = identified(link)
    mag, phase = _plant_errors(result.plant, truth, low, high)
    assert mag < db and phase < deg
    assert result.selected.validation_fit >= 95.0


@pytest.mark.parametrize("link", [1, 2])
def test_noise_free_records_stay_within_the_first_release_bounds(link):
    # issue 10: the noise-free records keep issue 2's bounds (the ARX regressors of orders above the
    # loop's are rank deficient on such data: those orders are skipped, the others fitted)
    from ilcdata.reference import PD_GAINS

    truth, low, high, db, deg = ACCEPTANCE[f"link{link}"]
    rig = VirtualRig(ilcdata.load_model(truth), PDController(**PD_GAINS[link]))
    est = rig.run(square_wave(8.0, 0.004)[1], name="est.csv")
    val = rig.run(varying_square_wave(8.0, 0.004, rig.settling_time(), seed=3)[1], name="val.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        result = identify(est, val, "3:15")
    mag, phase = _plant_errors(result.plant, truth, low, high)
    assert mag < db and phase < deg and result.selected.validation_fit >= 99.0
    assert any("rank deficient" in note for note in result.notes)


@pytest.mark.parametrize("link", list(ACCEPTANCE))
def test_default_selection_is_parsimonious_and_within_half_a_point(identified, link):
    result = identified(link)
    row = result.selected
    same = [r for r in result.rows if (r.route, r.fit) == (row.route, row.fit) and r.validation_fit is not None]
    assert row.order < 15
    assert row.validation_fit >= max(r.validation_fit for r in same) - 0.5
    # no lower order of the same fit qualifies (within 0.5 points and residuals independent of the input)
    lower = [r for r in same if r.order < row.order and r.validation_fit >= max(x.validation_fit for x in same) - 0.5]
    assert all(not r.independent for r in lower)
    assert result.selection["rule"] == "parsimony" and "within 0.5 points" in result.selection["reason"]
    # every row carries the criteria users know
    assert all(np.isfinite([r.aic, r.fpe, r.mdl]).all() for r in result.rows if r.aic is not None)
    assert sum(r.aic is not None for r in result.rows) == len(result.rows)   # noisy data: every loss > 0


@pytest.mark.parametrize("link, route, fraction", [("link1", "discrete", 0.0), ("link1-realistic", "direct", 0.1225),
                                                   ("link2-realistic", "direct", 0.2265)])
def test_route_auto_reads_the_saturation_and_says_why(identified, link, route, fraction):
    result = identified(link)
    assert result.route == route
    assert result.saturation["estimation"]["fraction"] == pytest.approx(fraction, abs=1e-9)
    if fraction:
        assert "inconsistent" in result.route_reason and f"{100 * fraction:.1f} % of the samples" in result.route_reason
        # the realistic rig's Coulomb friction (0.3 V, data/README.md) is found within 20 %
        assert result.friction is not None and result.friction.level == pytest.approx(0.3, rel=0.2)
    else:
        assert "stays linear" in result.route_reason


def test_first_release_routes_remain_selectable(bundled):
    est, val = bundled("link2")
    result = identify(est, val, "6:8", route="thesis")
    mag, phase = _plant_errors(result.plant, "thesis-g2", 0.1, 50.0)
    assert result.route == "thesis" and result.fit == "arx" and mag < 1.0 and phase < 6.0
    discrete = identify(est, val, "6:8", route="discrete", fits=("arx",), select="fit", decimate=False)
    assert {(r.route, r.fit) for r in discrete.rows} == {("discrete", "arx")}


def test_round_trip_and_table(identified):
    result = identified("link2")
    back = Identification.from_dict(result.to_dict())
    assert back.to_dict() == result.to_dict()
    table = result.format_table()
    assert table.splitlines()[0].split()[:6] == ["route", "fit", "order", "est.", "fit", "%"]
    assert "AIC" in table and "MDL" in table and f"selected: order {result.order}" in table


def test_result_carries_the_uncertainty_set_and_the_advice(identified):
    result = identified("link2")
    kinds = [kind for _, kind, _ in result.uncertainty]
    assert kinds.count("selected") == 1 and kinds.count("sweep") >= 3
    omega, responses = result.uncertainty_response()
    assert responses.shape == (omega.size, len(kinds)) and omega[0] == 1e-2 and omega[-1] == 1e4
    # the advice comes from the identified slowest pole, (4.5)'s -0.789 rad/s within 5 %
    assert result.advice.slowest_pole == pytest.approx(0.789, rel=0.05)
    assert result.residuals is not None and result.residuals.bound == pytest.approx(2.5758 / np.sqrt(
        result.residuals.autocorrelation.size and result.model.rows), rel=0.02)


def test_bootstrap_adds_re_identified_plants(bundled):
    est, val = bundled("link2")
    result = identify(est, val, "3:4", fits=("oe",), decimate=False, bootstrap=3, seed=1)
    boot = [G for _, kind, G in result.uncertainty if kind == "bootstrap"]
    assert len(boot) == 3
    omega = np.logspace(-1, np.log10(50), 50)
    spread = [_errors(G, result.plant, omega)[0] for G in boot]
    # resampled residuals of a 0.02 deg noise perturb the plant, but only a little
    assert 0 < max(spread) < 0.5


def test_argument_errors(bundled):
    est, val = bundled("link2")
    bare = Record(est.t, est.r, est.u, est.y, est.dt, metadata={}, name="bare.csv")
    with pytest.raises(ConfigError, match=r"experiment 'bare.csv': its sidecar has no field 'controller'"):
        identify(bare, val, "3:4")
    with pytest.raises(ConfigError, match=r"'route': 'matlab'; expected one of auto, discrete, thesis, direct"):
        identify(est, val, "3:4", route="matlab")
    with pytest.raises(ConfigError, match=r"'select': 'best'; expected one of parsimony, fit, aic, mdl, fpe"):
        identify(est, val, "3:4", select="best")
    with pytest.raises(ConfigError, match=r"'fits': \['ss'\]; expected some of arx, oe, bj"):
        identify(est, val, "3:4", fits=["ss"])
    with pytest.raises(ConfigError, match=r"'friction': -1; expected 'auto', 'none' or a level >= 0"):
        identify(est, val, "3:4", friction=-1)
    with pytest.raises(ConfigError, match=r"'bootstrap': 1.5; expected a number of re-identifications >= 0"):
        identify(est, val, "3:4", bootstrap=1.5)


@pytest.mark.parametrize("value, message", [
    (None, r"'estimation': NoneType; expected a sysid.Record"),
    ([1, 2, 3], r"'estimation': list; expected a sysid.Record"),
    ("link2-square.csv", r"'estimation': the path 'link2-square.csv'; expected a sysid.Record, read it with "
                         r"sysid.read_record\(path\)"),
])
def test_identify_names_a_wrong_record_argument(bundled, value, message):
    _, val = bundled("link2")
    with pytest.raises(ConfigError, match=message):
        identify(value, val, "3:4")


def test_controller_argument_must_be_a_controller(bundled):
    est, val = bundled("link2")
    with pytest.raises(ConfigError, match=r"'controller': str 'pd'; expected a PDController, an LTIController"):
        identify(est, val, "3:4", controller="pd")


def test_a_sidecar_controller_the_rig_did_not_run_is_named(bundled):
    est, val = bundled("link2")
    # the validation sidecar claims twice the proportional gain the rig ran (a typing error in a
    # user's file; issue 12: the fit dropped from 99.4 % to 73.3 % without a word)
    meta = {**val.metadata, "controller": {"type": "pd", "kp": 3.0, "kd": 0.1, "fc": 30.0}}
    val2 = Record(val.t, val.r, val.u, val.y, val.dt, metadata=meta, name="val.csv")
    with pytest.warns(IdentificationWarning, match=r"validation fit .* is far below the estimation fit .*different "
                                                   r"controllers: 'link2-square.csv' has .*'val.csv' has .*'kp': 3.0"):
        result = identify(est, val2, "3:5", fits=("arx",), decimate=False)
    assert any("far below" in w for w in result.warnings)
    # the same rig's records with their true controller raise no such warning
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always", IdentificationWarning)
        identify(est, val, "3:5", fits=("arx",), decimate=False)
    assert not [w for w in seen if "far below" in str(w.message)]


def test_every_candidate_diverging_is_a_design_error(bundled):
    est, val = bundled("link2")
    rng = np.random.default_rng(0)
    # an output that grows without bound: every closed loop fitted is unstable
    y = 1.01 ** np.arange(est.n) + 0.01 * rng.standard_normal(est.n)
    diverging = Record(est.t, est.r, est.u, y, est.dt, metadata=est.metadata, name="diverging.csv")
    with pytest.raises(DesignError, match=r"experiment 'diverging.csv': every candidate of orders 3..4 diverges"):
        identify(diverging, val, "3:4", fits=("arx",), decimate=False)


def test_nyquist_pairs_are_counted(identified):
    # each ARX estimate splits G2's Nyquist-frequency pair into negative real poles of G(z)
    rows = [r for r in identified("link2").rows if r.fit == "arx"]
    assert sum(row.nyquist_pairs for row in rows) > 0
    assert all(row.plant_order == row.order + 1 + row.nyquist_pairs for row in rows)


def test_edge_of_the_range_is_warned(bundled):
    est, val = bundled("link2")
    with pytest.warns(IdentificationWarning, match=r"the chosen order 3 is the lowest of the range 3:4; a lower "
                                                   r"order may do as well"):
        identify(est, val, "3:4", fits=("oe",), decimate=False)


# ---- virtual links of our own making (issue 10), noise 0.02 deg, quantization 0.01 deg ----------

def _link(plant, controller, duration, frequency):
    rig = VirtualRig(plant, controller, noise_std=0.02, quantum=0.01, seed=1)
    _, r = square_wave(duration, 0.004, frequency=frequency)
    check = VirtualRig(plant, controller, noise_std=0.02, quantum=0.01, seed=2)
    _, rv = varying_square_wave(duration, 0.004, rig.settling_time(), seed=5)
    return rig.run(r, name="est.csv"), check.run(rv, name="val.csv"), rig.closed_loop()


# a slow loop: a motor 2/(s (s + 2)) under a soft PD; dominant closed-loop pole |z| = 0.998 at 4 ms
SLOW = (control.tf([2.0], [1.0, 2.0, 0.0]), PDController(0.4, 0.05, 20.0), 40.0, 0.05)
# a fourth-order plant 50 (s + 20) / ((s + 0.5)(s + 5)(s^2 + 4 s + 400)) under PD
FOURTH = (control.tf(np.polymul([50.0], [1, 20]), np.polymul(np.polymul([1, 0.5], [1, 5]), [1, 4, 400])),
          PDController(1.0, 0.05, 50.0), 8.0, 0.25)
# the motor under a lead-lag controller 0.5 (s + 2) / (0.1 s + 1), given as text
LEADLAG_TEXT = "0.5(s+2)/(0.1s+1)"


@pytest.fixture(scope="module")
def slow_link():
    plant, pd, duration, frequency = SLOW
    return plant, _link(plant, pd, duration, frequency)


def test_slow_loop_is_identified(slow_link):
    plant, (est, val, T) = slow_link
    assert np.max(np.abs(T.poles())) >= 0.997   # the link is as slow as the issue asks
    result = identify(est, val, "2:6")
    mag, phase = _band_errors(result.plant, plant, T)
    assert result.selected.validation_fit >= 95.0 and mag < 2.0 and phase < 12.0
    # the first release's procedure (ARX of T at 4 ms, best validation fit) fails on it
    old = identify(est, val, "2:6", route="discrete", fits=("arx",), select="fit", decimate=False)
    assert _band_errors(old.plant, plant, T)[0] > 6.0


def test_fourth_order_plant_is_identified():
    plant, pd, duration, frequency = FOURTH
    est, val, T = _link(plant, pd, duration, frequency)
    result = identify(est, val, "3:6")
    mag, phase = _band_errors(result.plant, plant, T)
    assert result.selected.validation_fit >= 95.0 and mag < 2.0 and phase < 12.0
    old = identify(est, val, "3:6", route="discrete", fits=("arx",), select="fit", decimate=False)
    assert old.selected.validation_fit < 95.0


def test_lead_lag_controller_given_as_text_recovers_the_plant():
    from robust import parse_tf

    plant = SLOW[0]
    controller = LTIController(parse_tf(LEADLAG_TEXT), text=LEADLAG_TEXT)
    est, val, T = _link(plant, controller, 16.0, 0.25)
    assert est.metadata["controller"]["type"] == "lti"
    result = identify(est, val, "2:5")   # the controller comes from the sidecar of the records
    mag, phase = _band_errors(result.plant, plant, T)
    assert result.selected.validation_fit >= 95.0 and mag < 2.0 and phase < 12.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        given = identify(est, val, "2:5", controller=parse_tf(LEADLAG_TEXT))
    assert given.order == result.order
