"""Physical limits implied by a hardware profile and a mechanism (docs/conventions.md,
"Physical limits"). Every control result is reported next to these bounds.

* Motor speed under load and cable speed: :func:`max_motor_speed` and
  :func:`max_cable_speed`, functions of the profile alone, live in
  :mod:`nseca.hardware.limits` (below both the plant and the controllers) and are
  re-exported here.
* Tension rate at a fixed end: dF/dt ≤ K_end(F)·v_max(F), K_end the end stiffness along
  the loading branch: mechanism (with friction, if given) in series with the cable.
* Minimum step time f0 → f1 at a fixed end: the time-optimal (bang–bang) motion of the
  motor along the loading path s(F) (cable reeled in), with the motor's reflected
  inertia M = J·(k_gear/r)², the current limit, the supply-voltage limit (back-EMF) and
  the motor + reducer friction; start and end at rest. Computed with a forward pass at
  maximum acceleration and a backward pass at maximum braking on a fine grid in s,
  v(s) = min of both and of the steady top speed v_max(F(s)), t = ∫ds/v (exact for
  piecewise-constant acceleration on each grid interval). The pulley friction, if given,
  shortens the travel (the end tension exceeds the spring-side tension while loading),
  so include the true plant's friction for a true bound.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numba as nb
import numpy as np

from nseca.errors import ParameterError
from nseca.hardware.limits import max_cable_speed, max_motor_speed
from nseca.hardware.profile import HardwareProfile
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism

__all__ = ["PhysicalLimits", "StepBound", "max_cable_speed", "max_motor_speed",
           "max_tension_rate", "min_step_time", "physical_limits"]


def _loading_path(profile: HardwareProfile, mech: TriangularSpringMechanism,
                  tensions: np.ndarray, friction: PulleyFriction | None,
                  coulomb: float) -> np.ndarray:
    """Cable reeled in s(F) [m] at a fixed end for end tensions ``tensions`` along the
    quasi-static loading branch: Δl(ξ) + F/k_c with F_c(ξ) = F − ΔT(F) − F_rod/C(ξ)."""
    f = np.asarray(tensions, dtype=float)
    fs = friction.spring_side_tension(f) if friction is not None else f.copy()
    xi = mech.xi_from_tension(np.clip(fs, 0.0, mech.peak_tension), rod_friction=coulomb)
    return np.asarray(mech.extension(xi), dtype=float) + f / profile.cable.stiffness


def max_tension_rate(profile: HardwareProfile, mechanism: TriangularSpringMechanism,
                     tension: float, friction: PulleyFriction | None = None,
                     coulomb: float = 0.0) -> float:
    """Largest dF/dt [N/s] at end tension ``tension`` [N] (fixed end): K_end·v_max."""
    if not (math.isfinite(tension) and 0 <= tension < mechanism.peak_tension):
        raise ParameterError("tension", tension, f"in [0, {mechanism.peak_tension:.6g}) N",
                             owner="max_tension_rate")
    df = max(1e-4, 1e-4 * tension)
    lo = max(0.0, tension - df)
    hi = lo + 2 * df
    s = _loading_path(profile, mechanism, np.array([lo, hi]), friction, coulomb)
    k_end = (hi - lo) / (s[1] - s[0])
    return float(k_end * max_cable_speed(profile, tension))


@dataclass(frozen=True)
class StepBound:
    """Time-optimal f0 → f1 step at a fixed end (module docstring)."""

    f0: float
    f1: float
    min_step_time: float
    travel: float
    spring_deflection_change: float
    peak_cable_speed: float
    max_cable_speed: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@nb.njit(cache=True, nogil=True)
def _speed_sweeps(forces, ds, vlim, ratio, mass, kt, res, vbus, imax, eta, tc, bm):
    """The step's speed profile along the loading path: the forward sweep at full
    acceleration (current limit, then the supply voltage's back-EMF limit, against the
    motor friction and the load F/η) and the backward sweep at full braking, each capped
    by the steady top speed ``vlim``. Returns (forward, backward, index of a stall or
    −1)."""
    n = forces.shape[0]
    vf = np.zeros(n)
    for j in range(n - 1):
        w = vf[j] * ratio
        i = min(imax, (vbus - kt * w) / res)
        a = (ratio * (kt * i - tc - bm * w) - forces[j] / eta) / mass
        if a <= 0 and vf[j] <= 0:
            return vf, vf, j
        v2 = vf[j] ** 2 + 2 * a * ds[j]
        vf[j + 1] = min(math.sqrt(v2) if v2 > 0 else 0.0, vlim[j + 1])
    vb = np.zeros(n)
    for j in range(n - 1, 0, -1):
        w = vb[j] * ratio
        a = (ratio * (kt * imax + tc + bm * w) + forces[j] / eta) / mass
        v2 = vb[j] ** 2 + 2 * a * ds[j - 1]
        vb[j - 1] = min(math.sqrt(v2), vlim[j - 1])
    return vf, vb, -1


def min_step_time(profile: HardwareProfile, mechanism: TriangularSpringMechanism,
                  f0: float = 0.6, f1: float = 20.0, friction: PulleyFriction | None = None,
                  coulomb: float = 0.0, n_grid: int = 20001) -> StepBound:
    """Minimum time [s] to go from end tension ``f0`` to ``f1`` [N] at a fixed end."""
    if not (math.isfinite(f0) and math.isfinite(f1) and 0 <= f0 < f1 < mechanism.peak_tension):
        raise ParameterError("(f0, f1)", (f0, f1),
                             f"0 ≤ f0 < f1 < peak tension {mechanism.peak_tension:.6g} N",
                             owner="min_step_time")
    pr = profile
    ratio = pr.reducer.ratio / pr.wheel.radius  # rad of motor per m of cable
    mass = pr.motor_inertia_total * ratio**2
    kt, res, vbus = pr.motor.torque_constant, pr.motor.resistance, pr.driver.supply_voltage
    imax, eta = pr.driver.current_limit, pr.reducer.efficiency
    tc, bm = pr.motor.coulomb_friction, pr.motor.viscous_friction
    forces = np.linspace(f0, f1, n_grid)
    s = _loading_path(pr, mechanism, forces, friction, coulomb)
    s = s - s[0]
    ds = np.diff(s)

    vlim = max_cable_speed(pr, forces)  # steady top speed at F
    vf, vb, stall = _speed_sweeps(forces, ds, vlim, ratio, mass, kt, res, vbus, imax, eta,
                                  tc, bm)
    if stall >= 0:
        raise ParameterError("(f0, f1)", (f0, f1), "a step the motor can produce "
                             f"(it stalls at {forces[stall]:.4g} N)", owner="min_step_time")
    v = np.minimum(vf, vb)
    with np.errstate(divide="ignore"):
        dt = 2 * ds / (v[:-1] + v[1:])
    xi0, xi1 = mechanism.xi_from_tension(np.clip(
        (friction.spring_side_tension(np.array([f0, f1])) if friction else np.array([f0, f1])),
        0, mechanism.peak_tension))
    return StepBound(f0=float(f0), f1=float(f1), min_step_time=float(np.sum(dt)),
                     travel=float(s[-1]), spring_deflection_change=float(xi0 - xi1),
                     peak_cable_speed=float(v.max()),
                     max_cable_speed=max_cable_speed(pr, 0.0))


@dataclass(frozen=True)
class PhysicalLimits:
    """The bounds a control result is reported against."""

    max_motor_speed: float
    max_cable_speed: float
    max_tension_rate_f0: float
    max_tension_rate_f1: float
    min_step_time: float
    travel: float
    spring_deflection_change: float
    f0: float
    f1: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def physical_limits(profile: HardwareProfile | None = None,
                    mechanism: TriangularSpringMechanism | None = None,
                    friction: PulleyFriction | None = None, coulomb: float = 0.0,
                    f0: float = 0.6, f1: float = 20.0) -> PhysicalLimits:
    """All bounds at once (defaults: the paper's parts, L9 group 7, the 0.6 → 20 N step).
    Speeds [rad/s, m/s] at no load, tension rates [N/s] at f0 and f1, step time [s]."""
    pr = HardwareProfile.default() if profile is None else profile
    mech = TriangularSpringMechanism.paper_group7() if mechanism is None else mechanism
    step = min_step_time(pr, mech, f0, f1, friction, coulomb)
    return PhysicalLimits(
        max_motor_speed=max_motor_speed(pr, 0.0), max_cable_speed=max_cable_speed(pr, 0.0),
        max_tension_rate_f0=max_tension_rate(pr, mech, f0, friction, coulomb),
        max_tension_rate_f1=max_tension_rate(pr, mech, f1, friction, coulomb),
        min_step_time=step.min_step_time, travel=step.travel,
        spring_deflection_change=step.spring_deflection_change, f0=f0, f1=f1)
