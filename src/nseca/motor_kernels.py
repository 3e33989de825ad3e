"""The motor's friction model (Eq. 17, 23) in one compiled definition, for the plant and
for the controllers' models of it.

Motor + reducer friction at motor speed ω [rad/s], with a smooth sign σ of the scaled
speed z = ω/ω_ε:

    τ_fric = b·ω + τ_c·σ(z)                 (viscous + Coulomb friction of the motor)
    τ_gear = (1/η − 1)·τ_load·σ(z)          (the reducer's efficiency as a load-dependent
                                             friction, τ_load = F·r/k_gear)

:func:`motor_friction` is the forward model (the plant's right-hand side, the current
feedforward of the force and virtual-muscle controllers) and the one definition of σ;
:func:`motor_load_torque` is the same equation of motion solved for the load torque (the
end observer's disturbance observer). The smooth sign is a named choice,
:data:`ALGEBRAIC` σ(z) = z/√(1 + z²) (the plant; the end observer's model of it) or
:data:`TANH` σ(z) = tanh z (the current feedforward,
:data:`nseca.control.reference.FEEDFORWARD_SIGN`, with its own ω_ε
:data:`~nseca.control.reference.FRICTION_SPEED`).

The caller scales the speed (z is an argument): the plant multiplies by a precomputed
1/ω_ε, the controllers divide by ω_ε — kept so that every number stays what it was.

:func:`motor_friction` is written with NumPy's functions and calls nothing compiled, so
the same definition runs compiled on scalars (numba: ``np.tanh`` and ``np.sqrt`` are the
C library's) and, through ``motor_friction.py_func``, on NumPy arrays
(:func:`nseca.control.reference.build_table`; NumPy's own ``tanh`` may differ from the C
library's in the last bit, as it did before). SI units.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy",
        "inline": "always"}

#: σ(z) = z/√(1 + z²): the plant's smooth sign.
ALGEBRAIC = 0
#: σ(z) = tanh z.
TANH = 1


@nb.njit(**_JIT)
def motor_friction(omega, z, tau_load, viscous, coulomb, gear_loss, sign):
    """(τ_fric, τ_gear, σ) at motor speed ``omega`` [rad/s], scaled speed z = ω/ω_ε and
    load torque ``tau_load`` [N·m]: τ_fric = b·ω + τ_c·σ(z), τ_gear = (1/η − 1)·τ_load·σ(z)
    [N·m] (``gear_loss`` = 1/η − 1) and the smooth sign σ(z) ∈ (−1, 1) itself, ``sign``
    :data:`ALGEBRAIC` z/√(1 + z²) or :data:`TANH` tanh z (module docstring). Both torques
    oppose the motion and dissipate."""
    s = np.tanh(z) if sign == TANH else z / np.sqrt(1.0 + z * z)
    return viscous * omega + coulomb * s, gear_loss * tau_load * s, s


@nb.njit(**_JIT)
def motor_load_torque(omega, z, drive_torque, inertia_torque, viscous, coulomb, gear_loss,
                      sign):
    """The motor equation J·θ̈ = −k_t·i + τ_L − τ_fric − (1/η − 1)·τ_L·σ solved for the
    load torque τ_L [N·m], with the friction of :func:`motor_friction`: returns
    (τ_L, J·θ̈/(1 − (1/η − 1)·σ), σ) for ``drive_torque`` = k_t·i and ``inertia_torque`` =
    J·θ̈ [N·m]."""
    _fric, _gear, s = motor_friction(omega, z, 0.0, viscous, coulomb, gear_loss, sign)
    den = 1.0 - gear_loss * s
    tja = inertia_torque / den
    return (drive_torque + viscous * omega + coulomb * s) / den + tja, tja, s
