"""Projection (Forssell & Ljung 2000) and two-stage (Van den Hof & Schrama 1993) first stages."""

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError, DataError
from ilcbase.lti import freqresp
from sysid import PDController, VirtualRig, d2c, oe, project_input, square_wave

MOTOR = control.tf([4.0], [0.2, 1.0, 0.0])   # 4 / (s (0.2 s + 1)), deg/V
OMEGA = np.logspace(-1, 1.5, 50)


@pytest.fixture(scope="module")
def records():
    out = {}
    for saturation in (np.inf, 10.0):
        rig = VirtualRig(MOTOR, PDController(0.8, 0.05, 30.0), noise_std=0.05, saturation=saturation, seed=3)
        out[saturation] = rig.run(square_wave(30.0, 0.004, frequency=1.0)[1])
    return out


def _plant_error_db(record, projection):
    keep = record.n - projection.lags[0]
    model = oe(record.y[:keep], projection.uhat[:keep], 2, 2, 1, dt=record.dt)
    ratio = freqresp(d2c(model.model, "zoh"), OMEGA)[:, 0, 0] / freqresp(MOTOR, OMEGA)[:, 0, 0]
    return float(np.max(np.abs(20 * np.log10(np.abs(ratio)))))


@pytest.mark.parametrize("method", ["projection", "two-stage"])
def test_first_stage_explains_u_and_the_second_recovers_the_plant(records, method):
    rec = records[np.inf]
    # the loop settles in about 1.3 s: FIRs of 320 taps (AIC chooses so among the candidates too)
    projection = project_input(rec.u, rec.r, method=method, lags=320)
    assert projection.fit > 99.0 and projection.method == method
    assert projection.lags[0] == (projection.lags[1] if method == "projection" else 0)
    assert _plant_error_db(rec, projection) < 1.0   # noise 0.05 deg, 40 s: consistent stage 2


def test_two_stage_under_saturation(records):
    rec = records[10.0]
    projection = project_input(rec.u, rec.r, method="two-stage", lags=640)
    assert _plant_error_db(rec, projection) < 2.0


def test_projection_errors(records):
    rec = records[np.inf]
    with pytest.raises(ConfigError, match=r"'method': 'pem'; expected 'projection' or 'two-stage'"):
        project_input(rec.u, rec.r, method="pem")
    with pytest.raises(ConfigError, match=r"'lags': 0; expected a positive integer or 'auto'"):
        project_input(rec.u, rec.r, lags=0)
    with pytest.raises(DataError, match=r"projection: 50 samples are too few for an FIR of 10 taps"):
        project_input(rec.u[:50], rec.r[:50])
