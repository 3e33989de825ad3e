"""The motor's limits implied by a hardware profile alone (docs/conventions.md,
"Physical limits").

* Motor speed under load (steady state of Eq. 22–23 at full supply voltage):
  |ω|_max(F) = (V − R·(τ_c + F·r/(k_gear·η))/k_t)/(k_t + R·b/k_t).
* Cable speed v_max(F) = |ω|_max(F)·r/k_gear (Eq. 18).
* Tension the motor holds at the driver's current limit, winding in (the reducer's losses
  against it): F_max = (k_t·I_max − τ_c)·k_gear·η/r.
* The actuator's rated output, :data:`RATED_FORCE` (paper §3.3: "a maximum output force of
  50 N"), and the safety limit's share of the peak spring tension, :data:`SAFETY_FRACTION`.

The bounds that also need a mechanism (tension rate, minimum step time) are in
:mod:`nseca.actuator.limits`, which re-exports these two.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nseca.hardware.profile import HardwareProfile

#: The actuator's design maximum output force [N] (paper §3.3): the force the emulated
#: muscle's peak is scaled to, and what a design must be able to render.
RATED_FORCE = 50.0

#: The safety supervisor's tension limit as a fraction of the mechanism's peak tension
#: F_c(0) (:meth:`nseca.control.safety.SafetyLimits.for_profile`): near full compression the
#: spring is at its stop, so a design renders at most a third of its peak.
SAFETY_FRACTION = 1.0 / 3.0

#: The margin a design keeps between its rated force and its safety limit: F_c(0) ≥
#: SAFETY_MARGIN·RATED_FORCE/SAFETY_FRACTION = 180 N (the paper's L9 group 7: 180.3 N), so a
#: render that overshoots its 50 N peak by up to 20 % does not trip the supervisor.
SAFETY_MARGIN = 1.2


def max_motor_speed(profile: HardwareProfile, tension: Any = 0.0) -> Any:
    """Largest steady motor speed [rad/s] while winding in against ``tension`` [N] (a
    float, or an array for an array of tensions)."""
    m, d = profile.motor, profile.driver
    tau = m.coulomb_friction + np.asarray(tension, dtype=float) * profile.wheel.radius / (
        profile.reducer.ratio * profile.reducer.efficiency)
    i = np.minimum(tau / m.torque_constant, d.current_limit)
    w = np.maximum(0.0, (d.supply_voltage - m.resistance * i) / (
        m.torque_constant + m.resistance * m.viscous_friction / m.torque_constant))
    return float(w) if np.ndim(tension) == 0 else w


def max_cable_speed(profile: HardwareProfile, tension: Any = 0.0) -> Any:
    """Largest cable speed [m/s] at the winding wheel while pulling ``tension`` [N] (a
    float, or an array for an array of tensions)."""
    return max_motor_speed(profile, tension) * profile.wheel.radius / profile.reducer.ratio


def max_motor_tension(profile: HardwareProfile) -> float:
    """Cable tension [N] the motor holds at the driver's current limit (module docstring)."""
    m = profile.motor
    torque = m.torque_constant * profile.driver.current_limit - m.coulomb_friction
    return max(0.0, torque) * profile.reducer.ratio * profile.reducer.efficiency \
        / profile.wheel.radius
