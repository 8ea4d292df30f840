"""Closed-loop identification: experiment data, excitation, ARX/OE/BJ, routes, selection, d2c, recovery."""

from ._warning import IdentificationWarning
from .record import COLUMNS, UNITS, Record, read_record, write_record
from .excitation import square_wave, varying_square_wave, settling_time
from .controller import LTIController, PDController, as_controller, digital_controller, pd_controller
from .rig import VirtualRig
from .arx import ArxModel, ArxSweep, arx, arx_sweep, order_range
from .pem import PolynomialModel, bj, oe
from .fit import Comparison, compare, fit_percent, simulate
from .d2c import d2c, discrete_to_continuous
from .closed_loop import IndirectResult, indirect, direct
from .friction import CoulombFriction, Saturation, detect_saturation
from .twostage import Projection, project_input
from .decimation import decimate, decimation_factor, loop_bandwidth
from .selection import SELECTION_RULES, ResidualTest, information_criteria, residual_test, select_candidate
from .validation import SetpointFollowing, setpoint_following
from .experiment import ExperimentAdvice, advise_experiment, advised_setpoint
from .identify import ROUTES, Identification, OrderRow, identify, record_controller
from .mimo_record import MimoRecord, read_mimo_record, write_mimo_record
from .nonlinear_rig import NonlinearPlant, NonlinearRig
from .arx import MimoArxModel, MimoArxSweep, arx_mimo, arx_mimo_sweep
from .mimo_pem import MimoOEModel, MisoModel, oe_mimo, oe_miso
from .mimo import (
    Coupling, MimoIdentification, MimoIndirectResult, MimoOrderRow, MimoSetpointFollowing, controller_system, coupling,
    identify_mimo, indirect_mimo, record_controllers, setpoint_following_mimo,
)

__all__ = [
    "IdentificationWarning",
    # experiment data and excitation
    "COLUMNS",
    "UNITS",
    "Record",
    "read_record",
    "write_record",
    "square_wave",
    "varying_square_wave",
    "settling_time",
    # controllers and the virtual rig
    "PDController",
    "LTIController",
    "as_controller",
    "pd_controller",
    "digital_controller",
    "VirtualRig",
    # model structures
    "ArxModel",
    "ArxSweep",
    "arx",
    "arx_sweep",
    "order_range",
    "PolynomialModel",
    "oe",
    "bj",
    # fit and simulation
    "Comparison",
    "compare",
    "fit_percent",
    "simulate",
    "d2c",
    "discrete_to_continuous",
    # closed-loop routes
    "IndirectResult",
    "indirect",
    "direct",
    "CoulombFriction",
    "Saturation",
    "detect_saturation",
    "Projection",
    "project_input",
    "decimate",
    "decimation_factor",
    "loop_bandwidth",
    # order selection and validation
    "SELECTION_RULES",
    "ResidualTest",
    "information_criteria",
    "residual_test",
    "select_candidate",
    "SetpointFollowing",
    "setpoint_following",
    # experiment design
    "ExperimentAdvice",
    "advise_experiment",
    "advised_setpoint",
    # the stage
    "ROUTES",
    "Identification",
    "OrderRow",
    "identify",
    "record_controller",
]

# Multi-channel identification (the 2-DOF arm as the rig, issue 14)
__all__ += [
    "MimoRecord",
    "read_mimo_record",
    "write_mimo_record",
    "NonlinearPlant",
    "NonlinearRig",
    "MimoArxModel",
    "MimoArxSweep",
    "arx_mimo",
    "arx_mimo_sweep",
    "MisoModel",
    "MimoOEModel",
    "oe_miso",
    "oe_mimo",
    "MimoIndirectResult",
    "indirect_mimo",
    "MimoSetpointFollowing",
    "setpoint_following_mimo",
    "Coupling",
    "coupling",
    "MimoOrderRow",
    "MimoIdentification",
    "identify_mimo",
    "controller_system",
    "record_controllers",
]
