"""Armature-controlled DC motor with gearing (thesis sec. 2.1) and actuator-level plants.

With the electrical time constant neglected (2.8), a motor driving a load of inertia I and
viscous friction b through a gear eta (motor turns per load turn) obeys
V_A = K1 theta'' + K2 theta', i.e. theta(s)/V_A(s) = 1 / (s (K1 s + K2)) (2.9), with
K1 = (R_A/K_m)(I_m + I/eta^2) eta and K2 = [K_b + (R_A/K_m)(b_m + b/eta^2)] eta. Seen from the
load, the motor adds inertia eta^2 I_m and damping eta^2 (b_m + K_m K_b / R_A) and turns a
volt into eta K_m / R_A newton-metres.

Default data: Pittman GM9434 (thesis sec. 3.1), 24 V winding as given in a public MATLAB
motor-model script: K_m = K_b = 0.0365 N m/A (V s/rad), R_A = 2.96 ohm, L_A = 2.51 mH,
I_m = 4.17e-6 kg m^2, b_m = 2.6e-6 N m s/rad. Check: its no-load speed at 24 V,
24 K_m / (K_m K_b + R_A b_m) = 654 rad/s = 6243 rpm, is within 1.5 % of the thesis's 6151 rpm.
Gear: built-in 5.9:1 times the assembly's 86:30, eta = 16.91. The power stage is taken to map
the DAC's +-10 V onto the motor's +-24 V (gain 2.4, an assumption: the thesis gives no gain).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import control
import numpy as np

from ilcbase.errors import ConfigError

__all__ = ["MotorParameters", "motor_constants", "motor_plant"]


@dataclass(frozen=True)
class MotorParameters:
    """Motor, gearing and power stage of one joint.

    Attributes
    ----------
    resistance : float
        Armature resistance R_A, ohm.
    inductance : float
        Armature inductance L_A, H (neglected by (2.8); kept for the electrical time constant).
    torque_constant, back_emf_constant : float
        K_m, N m/A, and K_b, V s/rad.
    rotor_inertia : float
        I_m, kg m^2.
    viscous_friction : float
        b_m, N m s/rad at the motor shaft.
    gear_ratio : float
        eta, motor revolutions per load revolution.
    amplifier_gain : float
        Armature volts per command volt.
    rated_voltage : float
        Supply voltage the data refer to, V.
    """

    resistance: float = 2.96
    inductance: float = 2.51e-3
    torque_constant: float = 0.0365
    back_emf_constant: float = 0.0365
    rotor_inertia: float = 4.17e-6
    viscous_friction: float = 2.6e-6
    gear_ratio: float = 5.9 * 86.0 / 30.0
    amplifier_gain: float = 2.4
    rated_voltage: float = 24.0

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not np.isfinite(value) or value < 0 or (value == 0 and name not in ("inductance", "viscous_friction")):
                raise ConfigError(f"motor parameter '{name}' = {value!r}: expected a positive finite number")

    @property
    def torque_per_volt(self) -> float:
        """Load torque per command volt at standstill, eta K_m gain / R_A, N m/V."""
        return self.gear_ratio * self.torque_constant * self.amplifier_gain / self.resistance

    @property
    def damping(self) -> float:
        """Viscous damping seen at the load, eta^2 (b_m + K_m K_b / R_A), N m s/rad."""
        k = self.torque_constant * self.back_emf_constant / self.resistance
        return self.gear_ratio**2 * (self.viscous_friction + k)

    @property
    def reflected_inertia(self) -> float:
        """eta^2 I_m, kg m^2."""
        return self.gear_ratio**2 * self.rotor_inertia

    @property
    def no_load_speed(self) -> float:
        """Motor-shaft speed at rated voltage with no load, rpm."""
        Km, Kb, R = self.torque_constant, self.back_emf_constant, self.resistance
        return float(self.rated_voltage * Km / (Km * Kb + R * self.viscous_friction) * 60 / (2 * np.pi))

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "MotorParameters":
        return cls(**{k: float(v) for k, v in d.items()})


def motor_constants(motor: MotorParameters, load_inertia: float, load_damping: float = 0.0) -> tuple[float, float]:
    """(K1, K2) of (2.9) for a load of inertia I (kg m^2) and viscous friction b (N m s/rad)."""
    if not load_inertia >= 0 or not load_damping >= 0:
        raise ConfigError(f"load inertia {load_inertia!r} and damping {load_damping!r} must be >= 0")
    R_over_K, eta = motor.resistance / motor.torque_constant, motor.gear_ratio
    K1 = R_over_K * (motor.rotor_inertia + load_inertia / eta**2) * eta
    K2 = (motor.back_emf_constant + R_over_K * (motor.viscous_friction + load_damping / eta**2)) * eta
    return float(K1), float(K2)


def motor_plant(motor: MotorParameters, load_inertia: float, load_damping: float = 0.0, *,
                degrees: bool = True) -> control.TransferFunction:
    """Actuator-level plant from command volts to load angle: gain / (s (K1 s + K2)).

    (2.9) with the power stage's gain in front; degrees (default) or radians per volt.
    """
    K1, K2 = motor_constants(motor, load_inertia, load_damping)
    scale = motor.amplifier_gain * (180.0 / np.pi if degrees else 1.0)
    return control.tf([scale], [K1, K2, 0.0])
