"""Model reduction, weights, Youla parameterization, structured singular value, D-K iteration."""

from .tfparse import parse_tf
from .weights import W1_PRESETS, check_weight, parse_weight, performance_weight, uncertainty_weight
from .uncertainty import perturbed_plant
from .ucover import CoverResult, Shortfall, ucover
from .lft import lft_lower, lft_upper
from .blocks import BlockStructure, block_structure
from .mussv import MussvResult, mussv, structured_singular_value
from .hinf import HinfResult, check_hinf_assumptions, hinf_norm, hinf_synthesis, hinfsyn
from .dfit import MagnitudeFit, fit_magnitude, fitmagfrd, iter_magnitude_fits
from .bilinear import tustin, w_plane
from .stability import check_stabilizing, closed_loop_poles
from .sampled import DigitalLoop, sampled_loop, zoh
from .export import (
    DiscreteController, LearningLaw, MimoController, c2d, discretize, export_controller, learning_law,
    mimo_controller, read_checks, read_export, read_learning, read_mat, sos_statespace,
)
from .coprime import CoprimeFactors, coprime_factors
from .youla import generalized_plant, m1_interconnection, youla_controller, youla_parameter
from .performance import RobustPerformance, robust_performance
from .reduce import ReductionResult, balanced_reduction, balred, hankel_singular_values
from .dksyn import DKIteration, MusynResult, musyn
from .rilc import ReducedController, RilcDesign, design_rilc
from .decentralized import DecentralizedDesign, coupled_loop_poles, coupled_mu, decentralized_rilc, inner_closed
from .mimo_design import MimoDesign, mimo_rilc

__all__ = [
    "parse_tf",
    "W1_PRESETS",
    "check_weight",
    "parse_weight",
    "performance_weight",
    "uncertainty_weight",
    "perturbed_plant",
    "CoverResult",
    "Shortfall",
    "ucover",
    "lft_lower",
    "lft_upper",
    "BlockStructure",
    "block_structure",
    "MussvResult",
    "mussv",
    "structured_singular_value",
    # H-infinity synthesis (the K-step)
    "HinfResult",
    "hinf_synthesis",
    "hinfsyn",
    "check_hinf_assumptions",
    "hinf_norm",
    # D-fit
    "MagnitudeFit",
    "fit_magnitude",
    "fitmagfrd",
    "iter_magnitude_fits",
    # the digital loop: bilinear maps, ZOH, sampled-data analysis
    "tustin",
    "w_plane",
    "zoh",
    "DigitalLoop",
    "sampled_loop",
    # export for a real-time target
    "DiscreteController",
    "MimoController",
    "LearningLaw",
    "discretize",
    "mimo_controller",
    "c2d",
    "learning_law",
    "sos_statespace",
    "export_controller",
    "read_export",
    "read_learning",
    "read_checks",
    "read_mat",
    "CoprimeFactors",
    "coprime_factors",
    "youla_controller",
    "youla_parameter",
    "generalized_plant",
    "m1_interconnection",
    "check_stabilizing",
    "closed_loop_poles",
    "RobustPerformance",
    "robust_performance",
    "ReductionResult",
    "balanced_reduction",
    "balred",
    "hankel_singular_values",
    # mu-synthesis by D-K iteration and the robust ILC design
    "DKIteration",
    "MusynResult",
    "musyn",
    "ReducedController",
    "RilcDesign",
    "design_rilc",
    # decentralized design of a multi-joint machine, checked on the coupled plant
    "DecentralizedDesign",
    "decentralized_rilc",
    "inner_closed",
    "coupled_loop_poles",
    "coupled_mu",
    # MIMO mu design of a multi-joint machine
    "MimoDesign",
    "mimo_rilc",
]
