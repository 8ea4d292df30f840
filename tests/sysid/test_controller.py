"""The PD controller (4.2) and its digital implementation."""

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError, ModelError
from sysid.controller import PDController, digital_controller, pd_controller


@pytest.mark.parametrize("kp, kd, fc", [(0.5, 0.1, 20.0), (1.5, 0.1, 30.0)])  # thesis sec. 4.2
def test_pd_controller_is_equation_4_2(kp, kd, fc):
    C = pd_controller(kp, kd, fc)
    for s in (0.3j, 7j, 120j, 2 + 5j):
        assert C(s) == pytest.approx(kp + kd * s / (s / fc + 1), rel=1e-14)


def test_discrete_controller_is_the_tustin_transform():
    pd = PDController(1.5, 0.1, 30.0)
    z = np.exp(1j * np.array([1.0, 50.0, 400.0]) * 0.004)
    s = 2 / 0.004 * (z - 1) / (z + 1)  # Tustin substitution
    np.testing.assert_allclose(pd.discrete(0.004)(z), 1.5 + 0.1 * s / (s / 30 + 1), rtol=1e-12)
    assert pd.discrete(0.004).dt == 0.004


def test_zoh_discretization_is_available():
    pd = PDController(1.5, 0.1, 30.0, discretization="zoh")
    np.testing.assert_allclose(pd.discrete(0.004).poles(), [np.exp(-30 * 0.004)], rtol=1e-12)


def test_dict_and_text_round_trip():
    pd = PDController(0.5, 0.1, 20.0)
    assert PDController.from_dict(pd.to_dict()) == pd
    assert PDController.parse(" 0.5, 0.1 ,20") == pd


def test_bad_controller_specifications():
    with pytest.raises(ConfigError, match=r"'--controller': '1,2'; expected three numbers kp,kd,fc"):
        PDController.parse("1,2")
    with pytest.raises(ConfigError, match=r"controller 'kp': -1.0; expected a finite number >= 0"):
        PDController(-1.0, 0.1, 30.0)
    with pytest.raises(ConfigError, match=r"controller 'fc': 0.0; expected a positive cut-off"):
        PDController(1.0, 0.1, 0.0)
    with pytest.raises(ConfigError, match=r"controller 'discretization': 'foh'"):
        PDController(1.0, 0.1, 30.0, "foh")
    with pytest.raises(ConfigError, match=r"sidecar of 'x.csv', field 'controller': missing field 'fc'"):
        PDController.from_dict({"type": "pd", "kp": 1, "kd": 0}, where="sidecar of 'x.csv', field 'controller'")


def test_digital_controller_checks_sample_time():
    Cd = control.c2d(pd_controller(1.5, 0.1, 30.0), 0.01, "tustin")
    with pytest.raises(ModelError, match=r"'controller': discrete with dt=0.01; expected dt=0.004"):
        digital_controller(Cd, 0.004)
    assert digital_controller(Cd, 0.01).dt == 0.01


def test_more_bad_specifications():
    with pytest.raises(ConfigError, match=r"kp \+ kd\*fc = 0 makes C\(s\) strictly proper or zero"):
        PDController(0.0, 0.0, 30.0)
    with pytest.raises(ConfigError, match=r"'--controller': 'a,b,c'; expected three numbers"):
        PDController.parse("a,b,c")
    with pytest.raises(ConfigError, match=r"controller: expected a PD controller record"):
        PDController.from_dict({"type": "tf"})
    with pytest.raises(ConfigError, match=r"'dt': 0; expected a positive sample time in s"):
        digital_controller(pd_controller(1, 0.1, 30), 0)
    with pytest.raises(ConfigError, match=r"'discretization': 'foh'; expected one of tustin, zoh, backward_diff"):
        digital_controller(pd_controller(1, 0.1, 30), 0.004, "foh")


def test_any_lti_controller_in_s_or_z():
    from sysid.controller import LTIController, as_controller, controller_from_dict

    lead = LTIController(control.tf([0.5, 1.0], [0.1, 1.0]), text="(0.5s+1)/(0.1s+1)")
    Cz = lead.discrete(0.004)
    z = np.exp(1j * 20.0 * 0.004)
    s = 2 / 0.004 * (z - 1) / (z + 1)
    assert Cz(z) == pytest.approx((0.5 * s + 1) / (0.1 * s + 1), rel=1e-12)   # Tustin, as the DSP runs it
    back = controller_from_dict(lead.to_dict())
    assert back.text == lead.text and back.discrete(0.004)(z) == pytest.approx(Cz(z), rel=1e-12)
    digital = as_controller({"type": "tf", "num": [1.0, -0.9], "den": [1.0, -0.5], "dt": 0.004})
    assert digital.is_discrete and digital.discrete(0.004)(z) == pytest.approx((z - 0.9) / (z - 0.5), rel=1e-12)
    with pytest.raises(ModelError, match=r"'controller': discrete with dt=0.004; expected dt=0.01"):
        digital.discrete(0.01)
    with pytest.raises(ConfigError, match=r"controller: discrete \(dt = 0.004 s\) and the route needs the continuous"):
        digital.continuous()


@pytest.mark.parametrize("record, message", [
    ({"type": "tf", "num": [1.0]}, r"sidecar: field 'den' is None; expected a list of finite coefficients"),
    ({"type": "tf", "num": [1.0], "den": [0.0, 0.0]}, r"sidecar: field 'den' is all zeros"),
    ({"type": "tf", "num": [1.0], "den": [1.0], "dt": -1}, r"sidecar: field 'dt' is -1; expected 0"),
    ({"type": "pid"}, r"sidecar: field 'type' is 'pid'; expected 'pd', 'tf' or 'lti'"),
    ({"type": "tf", "text": "(s+1)/(s+2)"}, r"sidecar: a transfer function as text \('\(s\+1\)/\(s\+2\)'\) is read by "
                                            r"the command line"),
    ({"type": "pd", "kp": "1.5", "kd": 0.1, "fc": 30}, r"sidecar: controller 'kp': '1.5'; expected a finite number"),
    ([1.5, 0.1, 30], r"sidecar: list \[1.5, 0.1, 30\]; expected a controller record"),
])
def test_controller_records_name_what_is_wrong(record, message):
    from sysid.controller import controller_from_dict

    with pytest.raises(ConfigError, match=message):
        controller_from_dict(record, "sidecar")


def test_improper_controller_is_refused():
    from sysid.controller import LTIController

    with pytest.raises(ModelError, match=r"'controller' is improper: entry \(0, 0\) has numerator degree 2"):
        LTIController(control.tf([1.0, 0.0, 1.0], [1.0, 1.0]))
