"""nseca.muscle — the Hill-type muscle model (paper §2, Eq. 1–8; Thelen 2003; OpenSim 4.6).

Curves (vectorized, normalized, each with its derivative and inverse where monotone),
activation from EMG (Eq. 4) and first-order activation dynamics, musculotendon equilibrium
(rigid or compliant tendon), the arm26 muscle library and an ``.osim`` reader.
"""

from nseca.muscle.activation_dynamics import (
    activation_derivative,
    activation_step,
    simulate_activation,
)
from nseca.muscle.curves import (
    activation_from_emg,
    activation_from_emg_derivative,
    active_force_length,
    active_force_length_derivative,
    emg_from_activation,
    force_velocity,
    force_velocity_derivative,
    force_velocity_hill,
    force_velocity_hill_derivative,
    force_velocity_inverse,
    minimum_fiber_length,
    parallelogram_height,
    passive_force_length,
    passive_force_length_derivative,
    passive_force_length_inverse,
    pennation_angle,
    tendon_force_length,
    tendon_force_length_derivative,
    tendon_strain_from_force,
    tendon_toe_constants,
)
from nseca.muscle.equilibrium import EquilibriumResult
from nseca.muscle.library import ARM26_MUSCLES, get_muscle
from nseca.muscle.model import FiberForceResult, Muscle
from nseca.muscle.osim import OsimCompatibilityWarning, find_muscle, load_osim
from nseca.muscle.parameters import MuscleParameters

__all__ = [
    "ARM26_MUSCLES",
    "EquilibriumResult",
    "FiberForceResult",
    "Muscle",
    "MuscleParameters",
    "OsimCompatibilityWarning",
    "activation_derivative",
    "activation_from_emg",
    "activation_from_emg_derivative",
    "activation_step",
    "active_force_length",
    "active_force_length_derivative",
    "emg_from_activation",
    "find_muscle",
    "force_velocity",
    "force_velocity_derivative",
    "force_velocity_hill",
    "force_velocity_hill_derivative",
    "force_velocity_inverse",
    "get_muscle",
    "load_osim",
    "minimum_fiber_length",
    "parallelogram_height",
    "passive_force_length",
    "passive_force_length_derivative",
    "passive_force_length_inverse",
    "pennation_angle",
    "simulate_activation",
    "tendon_force_length",
    "tendon_force_length_derivative",
    "tendon_strain_from_force",
    "tendon_toe_constants",
]
