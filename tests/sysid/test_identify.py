"""The identification stage on the bundled virtual-rig records: issue 2's acceptance figures."""

import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, DesignError
from ilcbase.lti import freqresp
from sysid.identify import Identification, identify
from sysid.record import Record

# issue 2 acceptance: band, magnitude (dB) and phase (deg) limits per link
ACCEPTANCE = {"link1": ("thesis-g1", 0.1, 30.0, 2.0, 10.0), "link2": ("thesis-g2", 0.1, 50.0, 1.0, 6.0)}


def _plant_errors(plant, truth, low, high):
    omega = np.logspace(np.log10(low), np.log10(high), 400)
    ratio = freqresp(plant, omega)[:, 0, 0] / freqresp(ilcdata.load_model(truth), omega)[:, 0, 0]
    return np.max(np.abs(20 * np.log10(np.abs(ratio)))), np.max(np.abs(np.angle(ratio, deg=True)))


@pytest.mark.parametrize("link", ["link1", "link2"])
def test_recovered_plant_matches_the_truth_within_the_acceptance_band(identified, link):
    truth, low, high, db, deg = ACCEPTANCE[link]
    result = identified(link)
    mag, phase = _plant_errors(result.plant, truth, low, high)
    assert mag < db and phase < deg
    assert result.selected.validation_fit >= 90.0  # acceptance: best validation fit >= 90 %


@pytest.mark.parametrize("link", ["link1", "link2"])
def test_selection_is_the_best_validation_fit(identified, link):
    result = identified(link)
    fits = [row.validation_fit for row in result.rows]
    assert [row.order for row in result.rows] == list(range(3, 16))
    assert result.order == result.rows[int(np.argmax(fits))].order
    assert result.validation.fit == result.selected.validation_fit
    # the stored check of (4.1): G C/(1 + G C) reproduces T
    assert all(row.residual < 1e-8 for row in result.rows)
    # c2d of the continuous plant is the recovered discrete plant (the pairs cancel out)
    omega = np.logspace(-1, np.log10(700.0), 100)
    import control

    back = control.c2d(result.plant, 0.004)
    np.testing.assert_allclose(freqresp(back, omega), freqresp(result.plant_discrete, omega), rtol=1e-6)


@pytest.mark.parametrize("link", ["link1-realistic", "link2-realistic"])
def test_realistic_variant_still_fits(identified, link):
    # friction, quantization and +-10 V saturation: the linear model still reproduces >= 75 %
    assert identified(link).selected.validation_fit >= 75.0


def test_thesis_route_runs_and_is_reported(bundled):
    est, val = bundled("link2")
    result = identify(est, val, "6:8", route="thesis")
    mag, phase = _plant_errors(result.plant, "thesis-g2", 0.1, 50.0)
    assert result.route == "thesis" and mag < 1.0 and phase < 6.0


def test_round_trip_and_table(identified):
    result = identified("link2")
    back = Identification.from_dict(result.to_dict())
    assert back.to_dict() == result.to_dict()
    table = result.format_table()
    assert table.splitlines()[0].split() == ["order", "est.", "fit", "%", "val.", "fit", "%", "G", "states", "stable"]
    assert f"selected: order {result.order}" in table


def test_missing_controller_is_an_error(bundled):
    est, val = bundled("link2")
    bare = Record(est.t, est.r, est.u, est.y, est.dt, metadata={}, name="bare.csv")
    with pytest.raises(ConfigError, match=r"experiment 'bare.csv': its sidecar has no field 'controller'"):
        identify(bare, val, "3:4")
    with pytest.raises(ConfigError, match=r"'route': 'matlab'; expected one of discrete, thesis"):
        identify(est, val, "3:4", route="matlab")


def test_every_order_unstable_is_a_design_error(bundled):
    est, val = bundled("link2")
    rng = np.random.default_rng(0)
    # an output that grows without bound: every ARX closed loop is unstable
    y = 1.01 ** np.arange(est.n) + 0.01 * rng.standard_normal(est.n)
    diverging = Record(est.t, est.r, est.u, y, est.dt, metadata=est.metadata, name="diverging.csv")
    with pytest.raises(DesignError, match=r"experiment 'diverging.csv': every ARX closed loop of orders 3..4 is unstable"):
        identify(diverging, val, "3:4")


def test_nyquist_pairs_are_counted(identified):
    # each estimate splits G2's Nyquist-frequency pair into negative real poles of G(z)
    rows = identified("link2").rows
    assert sum(row.nyquist_pairs for row in rows) > 0
    assert all(row.plant_order == row.order + 1 + row.nyquist_pairs for row in rows)
