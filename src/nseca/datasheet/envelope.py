"""The force–speed envelope at the cable, peak and continuous (paper Eq. 17–18, 22–23).

Winding in against a cable tension F at cable speed v (motor speed ω = v·k_gear/r,
Eq. 18), in steady state (Eq. 22 with L·di/dt = 0, Eq. 23 and Eq. 17 with no
acceleration):

* the current is what the driver allows and the supply can push against the back-EMF,
  i(ω) = min(I, (V − k_b·ω)/R) (V the supply voltage ``driver.supply_voltage``, k_b = k_t in
  SI units, R the winding resistance);
* the motor's torque less its Coulomb and viscous friction drives the reducer, which loses
  (1 − η) of it (the motor drives the load), so the cable force is

      F(v) = (k_t·i(ω) − τ_c − b·ω)·k_gear·η/r,   ω = v·k_gear/r.

The envelope is piecewise linear in v: a current-limited segment from the stall force
F_stall = (k_t·I − τ_c)·k_gear·η/r (without motor friction: k_t·I·k_gear·η/r) to the corner
speed ω_c = (V − R·I)/k_b, where the supply voltage starts to bind, then a voltage-limited
segment to the no-load speed ω_0 = (V − R·τ_c/k_t)/(k_t + R·b/k_t), where F = 0 (with
I ≥ the no-load current; otherwise the current limit ends it at (k_t·I − τ_c)/b).

* **peak**: I = the driver's current limit ``driver.current_limit``, R at its given
  temperature (cold winding; :func:`nseca.hardware.limits.max_motor_speed` uses the same);
* **continuous**: I = the winding's continuous current (:mod:`nseca.hardware.thermal`),
  R at the winding's temperature limit (hot winding, which also lowers the speeds).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from nseca.hardware.profile import HardwareProfile

__all__ = ["EnvelopeCurve", "cable_force", "envelope_curve"]


@dataclass(frozen=True)
class EnvelopeCurve:
    """One envelope (module docstring): its corners and the sampled curve."""

    name: str
    current_a: float
    resistance_ohm: float
    stall_force_n: float
    corner_speed_m_s: float
    corner_force_n: float
    no_load_speed_m_s: float
    no_load_motor_speed_rpm: float
    speeds_m_s: np.ndarray
    forces_n: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _constants(profile: HardwareProfile) -> tuple[float, float, float, float, float, float]:
    m = profile.motor
    ratio = profile.reducer.ratio / profile.wheel.radius  # motor rad per m of cable
    force_per_torque = profile.reducer.ratio * profile.reducer.efficiency / profile.wheel.radius
    return (m.torque_constant, m.coulomb_friction, m.viscous_friction,
            profile.driver.supply_voltage, ratio, force_per_torque)


def cable_force(profile: HardwareProfile, speed: Any, current: float,
                resistance: float | None = None) -> np.ndarray:
    """F(v) [N] at cable speeds ``speed`` [m/s] ≥ 0 with at most ``current`` [A] and the
    winding resistance ``resistance`` [Ω] (default ``motor.resistance``); 0 where the motor
    cannot hold the speed."""
    kt, tc, bm, vbus, ratio, fpt = _constants(profile)
    r = profile.motor.resistance if resistance is None else resistance
    w = np.asarray(speed, dtype=float) * ratio
    i = np.minimum(current, (vbus - kt * w) / r)
    return np.maximum(0.0, (kt * i - tc - bm * w) * fpt)


def envelope_curve(profile: HardwareProfile, current: float, name: str, *,
                   resistance: float | None = None, n: int = 201) -> EnvelopeCurve:
    """The envelope at ``current`` [A] (module docstring), sampled at ``n`` speeds with its
    corners among them."""
    kt, tc, bm, vbus, ratio, fpt = _constants(profile)
    r = profile.motor.resistance if resistance is None else resistance
    w0 = (vbus - r * tc / kt) / (kt + r * bm / kt)  # voltage-limited no-load speed
    if bm > 0:
        w0 = min(w0, max(0.0, (kt * current - tc) / bm))  # the current runs out first
    w0 = max(0.0, w0)
    wc = min(max(0.0, (vbus - r * current) / kt), w0)
    stall = max(0.0, kt * min(current, vbus / r) - tc) * fpt
    v0, vc = w0 / ratio, wc / ratio
    v = np.unique(np.concatenate([np.linspace(0.0, v0, n), [vc]]))
    f = cable_force(profile, v, current, r)
    return EnvelopeCurve(name=name, current_a=float(current), resistance_ohm=float(r),
                         stall_force_n=float(stall), corner_speed_m_s=float(vc),
                         corner_force_n=float(cable_force(profile, vc, current, r)),
                         no_load_speed_m_s=float(v0),
                         no_load_motor_speed_rpm=float(w0 * 60.0 / (2.0 * math.pi)),
                         speeds_m_s=v, forces_n=f)
