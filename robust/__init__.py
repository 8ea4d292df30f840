"""Model reduction, weights, Youla parameterization, structured singular value, D-K iteration."""

from .tfparse import parse_tf
from .weights import W1_PRESETS, check_weight, parse_weight, performance_weight, uncertainty_weight
from .uncertainty import perturbed_plant
from .lft import lft_lower, lft_upper
from .blocks import BlockStructure, block_structure
from .mussv import MussvResult, mussv, structured_singular_value
from .hinf import HinfResult, check_hinf_assumptions, hinf_norm, hinf_synthesis, hinfsyn

__all__ = [
    "parse_tf",
    "W1_PRESETS",
    "check_weight",
    "parse_weight",
    "performance_weight",
    "uncertainty_weight",
    "perturbed_plant",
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
]
