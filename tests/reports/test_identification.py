import control
import pytest

from reports.identification import _controller_text
from robust import parse_tf
from sysid import LTIController, PDController


@pytest.mark.parametrize("controller, text", [
    (PDController(2.0, 0.05, 40.0), "PD (4.2) with Kp = 2, Kd = 0.05, fc = 40 rad/s, tustin at the rig's sample time"),
    (LTIController(parse_tf("2(0.05s+1)/(0.005s+1)"), "zoh", text="2(0.05s+1)/(0.005s+1)"),
     "LTI C(s) = 2(0.05s+1)/(0.005s+1), zoh at the rig's sample time"),
    (LTIController(control.tf([1.0, -0.9], [1.0, -0.5], 0.004), text="(z-0.9)/(z-0.5)"),
     "LTI C(z) = (z-0.9)/(z-0.5), run as it is"),
    (LTIController(control.tf([1.0, 0.5], [1.0, 0.2, 3.0])), "LTI of order 2, tustin at the rig's sample time"),
    (LTIController(control.tf([1.0], [0.1, 1.0]), text="/rig/lead.json"),
     "LTI from the model file lead.json, tustin at the rig's sample time"),
])
def test_the_controller_the_rig_ran_is_named_as_the_user_gave_it(controller, text):
    # a lead-lag or any LTI controller reads as its text, not as its encoded system record
    assert _controller_text(controller.to_dict()) == text
