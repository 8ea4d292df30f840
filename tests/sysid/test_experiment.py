"""Experiment-design advice (issue 10, item 6): the record length for a wanted DC accuracy."""

import math
import warnings

import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, ModelError
from ilcdata.records import rig
from sysid import IdentificationWarning, advise_experiment, advised_setpoint, identify
from sysid.experiment import ExperimentAdvice


def test_advice_is_the_settling_rule_of_the_slowest_pole():
    plant = control.tf([5.0], np.polymul([1.0, 0.5], [1.0, 20.0]))   # slowest pole -0.5 rad/s, tau 2 s
    setpoint = np.r_[np.full(250, 15.0), np.full(250, -15.0)]        # holds of 1 s at 4 ms
    advice = advise_experiment(plant, dc_accuracy=0.01, dt=0.004, setpoint=setpoint)
    assert advice.slowest_pole == pytest.approx(0.5) and advice.time_constant == pytest.approx(2.0)
    assert advice.hold == pytest.approx(2.0 * math.log(100.0), rel=1e-12)   # tau ln(1/epsilon)
    assert advice.record_length == pytest.approx(4 * advice.hold) and advice.frequency == pytest.approx(
        1 / (2 * advice.hold))
    assert advice.current_hold == pytest.approx(1.0) and not advice.sufficient
    # the first-order response after a level change is within epsilon of its end after one hold
    assert math.exp(-advice.hold / advice.time_constant) == pytest.approx(0.01)
    t, r = advised_setpoint(advice, amplitude=10.0)
    assert t.size == advice.samples and set(np.unique(r)) == {-10.0, 10.0}
    assert ExperimentAdvice.from_dict(advice.to_dict()) == advice
    assert "hold each set-point level 9.21 s" in advice.describe()


def test_advice_errors():
    with pytest.raises(ModelError, match=r"'plant': no stable pole; its DC gain is not defined"):
        advise_experiment(control.tf([1.0], [1.0, 0.0]), dt=0.004)
    with pytest.raises(ConfigError, match=r"'dc_accuracy': 3; expected a relative accuracy in \(0, 1\)"):
        advise_experiment(control.tf([1.0], [1.0, 1.0]), dc_accuracy=3, dt=0.004)
    with pytest.raises(ModelError, match=r"'plant': discrete; expected the continuous G\(s\)"):
        advise_experiment(control.tf([1.0], [1.0, -0.5], 0.004), dt=0.004)


def test_link1_advised_record_brings_the_dc_gain_within_3_percent(bundled):
    # issue 10: link 1's DC gain came out at 112.9 instead of (4.4)'s 100.6 from 8 s records
    truth = float(ilcdata.load_model("thesis-g1").dcgain())
    est, val = bundled("link1")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        short = identify(est, val, "3:5")
        advice = short.advice
        # the identified slowest pole is (4.4)'s -0.0517 rad/s; at 3 % it asks for 68 s holds, the record has 2 s
        assert advice.slowest_pole == pytest.approx(0.0517, rel=0.05) and not advice.sufficient
        assert advice.hold == pytest.approx(68.0, rel=0.05)
        _, r = advised_setpoint(advice)
        long = rig(1, "", seed=10).run(r, name="advised.csv")   # the virtual rig runs the advice
        result = identify(long, val, "3:5")
    assert abs(float(result.plant.dcgain()) / truth - 1) < 0.03
    assert result.advice.sufficient
