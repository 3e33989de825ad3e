"""The motor's limits implied by a hardware profile alone (docs/conventions.md,
"Physical limits").

* Motor speed under load (steady state of Eq. 22–23 at full supply voltage):
  |ω|_max(F) = (V − R·(τ_c + F·r/(k_gear·η))/k_t)/(k_t + R·b/k_t).
* Cable speed v_max(F) = |ω|_max(F)·r/k_gear (Eq. 18).

The bounds that also need a mechanism (tension rate, minimum step time) are in
:mod:`nseca.actuator.limits`, which re-exports these two.
"""

from __future__ import annotations

from nseca.hardware.profile import HardwareProfile


def max_motor_speed(profile: HardwareProfile, tension: float = 0.0) -> float:
    """Largest steady motor speed [rad/s] while winding in against ``tension`` [N]."""
    m, d = profile.motor, profile.driver
    tau = m.coulomb_friction + tension * profile.wheel.radius / (
        profile.reducer.ratio * profile.reducer.efficiency)
    i = min(tau / m.torque_constant, d.current_limit)
    w = (d.supply_voltage - m.resistance * i) / (
        m.torque_constant + m.resistance * m.viscous_friction / m.torque_constant)
    return max(0.0, w)


def max_cable_speed(profile: HardwareProfile, tension: float = 0.0) -> float:
    """Largest cable speed [m/s] at the winding wheel while pulling ``tension`` [N]."""
    return max_motor_speed(profile, tension) * profile.wheel.radius / profile.reducer.ratio
