"""The ILC simulator: robust ILC trials, classical ILC laws, the 2-DOF manipulator, adaptive ILC."""

from .sampled import (
    HOLDS, METHODS, FiniteResponse, Recursion, SampledLoop, digital_loop, finite_response, hold_equivalent, loop_poles,
    sampled_loop,
)
from .rig import RigEffects, rig_trial
from .norms import rms, sup
from .robust_ilc import (
    KEEP, Contraction, RobustILCResult, check_memory, frequency_contraction, limit_error, robust_ilc,
)
from .classical import (
    ClassicalILCResult, UpdateLaw, classical_ilc, contraction_factor, d_type, initial_error_limit, pd_type, pid_type,
)
from .montecarlo import MonteCarloResult, monte_carlo, random_delta
from .kinematics import ELBOWS, Workspace, dh_transform, end_effector, forward_kinematics, inverse_kinematics, jacobian
from .trajectory import (REFERENCE_COLUMNS, CartesianPath, JointReference, circle, joint_reference,
                         read_reference, sine_reference)
from .dynamics import (
    ArmParameters, coriolis_matrix, euler_lagrange_torque, gravity_vector, inertia_matrix, inertia_matrix_derivative,
    joint_acceleration, newton_euler_torque,
)
from .motor import MotorParameters, motor_constants, motor_plant
from .actuated_arm import ActuatedArm
from .adaptive import (
    INTEGRATORS, KERNELS, VELOCITIES, AdaptiveGains, AdaptiveILCResult, adaptive_ilc, composite_energy, model_from_dict,
    parameter_bound,
)
from .records import merge_arrays, read_adaptive, read_trials, split_arrays
from .linearize import CIRCLE_CENTER, circle_midpoint, equilibrium_command, linearize
from .arm_rig import ARM_PD, arm_plant, arm_rig
from .arm_ilc import ArmILCResult, ArmStudy, arm_loop, arm_study, random_arm, robust_ilc_arm

__all__ = [
    "HOLDS",
    "METHODS",
    "KEEP",
    "FiniteResponse",
    "Recursion",
    "SampledLoop",
    "finite_response",
    "hold_equivalent",
    "loop_poles",
    "sampled_loop",
    "digital_loop",
    "RigEffects",
    "rig_trial",
    "Contraction",
    "RobustILCResult",
    "frequency_contraction",
    "limit_error",
    "rms",
    "sup",
    "robust_ilc",
    "check_memory",
    "MonteCarloResult",
    "monte_carlo",
    "random_delta",
    "UpdateLaw",
    "d_type",
    "pd_type",
    "pid_type",
    "contraction_factor",
    "initial_error_limit",
    "ClassicalILCResult",
    "classical_ilc",
    "ELBOWS",
    "Workspace",
    "dh_transform",
    "forward_kinematics",
    "end_effector",
    "inverse_kinematics",
    "jacobian",
    "CartesianPath",
    "JointReference",
    "circle",
    "joint_reference",
    "sine_reference",
    "read_reference",
    "REFERENCE_COLUMNS",
    "ArmParameters",
    "inertia_matrix",
    "inertia_matrix_derivative",
    "coriolis_matrix",
    "gravity_vector",
    "euler_lagrange_torque",
    "newton_euler_torque",
    "joint_acceleration",
    "MotorParameters",
    "motor_constants",
    "motor_plant",
    "ActuatedArm",
    "VELOCITIES",
    "INTEGRATORS",
    "KERNELS",
    "AdaptiveGains",
    "AdaptiveILCResult",
    "adaptive_ilc",
    "parameter_bound",
    "composite_energy",
    "model_from_dict",
    "merge_arrays",
    "split_arrays",
    "read_trials",
    "read_adaptive",
]

# The arm as a virtual rig and its linearization (issue 14)
__all__ += ["CIRCLE_CENTER", "circle_midpoint", "equilibrium_command", "linearize", "ARM_PD", "arm_plant", "arm_rig"]
# Robust ILC on the nonlinear arm (issue 14)
__all__ += ["ArmILCResult", "arm_loop", "robust_ilc_arm", "random_arm", "ArmStudy", "arm_study"]
