"""The mechanism's side of the datasheet: stiffness against force, the friction band and the
stroke (paper Eq. 9–16, 19–20).

* **Stiffness** (Eq. 15–16): the tangent stiffness K_m = dF_c/dΔl of the mechanism
  (:meth:`~nseca.mechanism.TriangularSpringMechanism.tangent_stiffness`) over its whole
  spring travel ξ ∈ [0, b], against its tension F_c(ξ); in series with the cable's
  stiffness k_c, K = 1/(1/K_m + 1/k_c), the stiffness the cable end sees at a fixed
  motor. Beside it the muscle's passive stiffness dF/dΔl over the design's fit range (the
  design target at the design's force scale, by central differences).
* **Friction band** (Eq. 19–20 as the plant applies them): the pulley holds still while
  the net force on it, k(b − ξ) − S·T (S = cos α + cos β), is within the friction
  S·ΔT(T) + F_rod, ΔT(T) = T·k1_eff(T) the loss of Eq. 19–20 (β × the paper's fit) and
  F_rod the guide rod's Coulomb friction. For an ideal (frictionless) force F = F_c(ξ) the
  end tension therefore lies in the band

      T_unload·(1 + k1_eff(T_unload)) = F − F_rod/S   ≤   T   ≤   T_load with
      T_load·(1 − k1_eff(T_load)) = F + F_rod/S,

  loading (winding in, Eq. 21's compensation) above the ideal force, unloading below it.
* **Stroke**: the spring sensor's stroke and the travel it reads (stroke − mounting
  offset), the design's spring travel b, the cable extension at the hard stop Δl(0)
  (Eq. 14; the spring fully compressed, the tension F_c(0)), the design's fit range and
  the extensions at the rated force and at the safety limit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from nseca.design.target import passive_force
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism
from nseca.muscle import Muscle

__all__ = ["FrictionBand", "StiffnessCurve", "friction_band", "stiffness_curve"]


@dataclass(frozen=True)
class StiffnessCurve:
    """Stiffness [N/m] against force [N] (module docstring)."""

    forces_n: np.ndarray
    mechanism_n_m: np.ndarray
    series_n_m: np.ndarray
    cable_n_m: float
    muscle_forces_n: np.ndarray
    muscle_n_m: np.ndarray

    def at(self, force: float) -> tuple[float, float]:
        """(mechanism, series) stiffness [N/m] at ``force`` [N] (interpolated)."""
        return (float(np.interp(force, self.forces_n, self.mechanism_n_m)),
                float(np.interp(force, self.forces_n, self.series_n_m)))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def stiffness_curve(mech: TriangularSpringMechanism, cable_stiffness: float, muscle: Muscle,
                    fit_lo: float, fit_hi: float, target: str = "fiber",
                    n: int = 241) -> StiffnessCurve:
    """The stiffness curves of ``mech`` with a cable of ``cable_stiffness`` [N/m] and the
    (force-scaled) ``muscle``'s passive stiffness over [fit_lo, fit_hi] [m]."""
    xi = np.linspace(mech.b, 0.0, n)  # unloaded → hard stop: increasing force
    f = np.asarray(mech.tension(xi), dtype=float)
    km = np.asarray(mech.tangent_stiffness(xi), dtype=float)
    ks = 1.0 / (1.0 / km + 1.0 / cable_stiffness)
    dl = np.linspace(fit_lo, fit_hi, 121)
    h = 1e-6 * max(fit_hi, 1e-3)
    fm = passive_force(muscle, dl, target)
    kmus = (passive_force(muscle, dl + h, target)
            - passive_force(muscle, np.maximum(dl - h, 0.0), target)) / (
        dl + h - np.maximum(dl - h, 0.0))
    return StiffnessCurve(forces_n=f, mechanism_n_m=km, series_n_m=ks,
                          cable_n_m=float(cable_stiffness), muscle_forces_n=np.asarray(fm),
                          muscle_n_m=np.asarray(kmus))


@dataclass(frozen=True)
class FrictionBand:
    """End tension [N] while loading and unloading against the ideal force [N]."""

    ideal_n: np.ndarray
    loading_n: np.ndarray
    unloading_n: np.ndarray
    dissipative_share: float
    rod_friction_n: float

    @property
    def above_n(self) -> np.ndarray:
        """How far the loading tension lies above the ideal force [N]."""
        return self.loading_n - self.ideal_n

    @property
    def below_n(self) -> np.ndarray:
        """How far the unloading tension lies below the ideal force [N]."""
        return self.ideal_n - self.unloading_n

    def at(self, force: float) -> tuple[float, float]:
        """(above, below) [N] at ideal force ``force`` [N] (interpolated)."""
        return (float(np.interp(force, self.ideal_n, self.above_n)),
                float(np.interp(force, self.ideal_n, self.below_n)))

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "above_n": self.above_n, "below_n": self.below_n}


def _unloading(friction: PulleyFriction | None, target: float) -> float:
    """T with T·(1 + k1_eff(T)) = ``target`` (≥ 0; module docstring)."""
    if target <= 0:
        return 0.0
    if friction is None:
        return target

    def g(t: float) -> float:
        return t * (1.0 + float(friction.effective_k1(t))) - target

    return float(brentq(g, target / (1.0 + friction.k1_max), target, xtol=1e-12, rtol=1e-12))


def friction_band(mech: TriangularSpringMechanism, friction: PulleyFriction | None,
                  rod_friction: float, f_hi: float, dissipative_share: float,
                  n: int = 121) -> FrictionBand:
    """The band (module docstring) for ideal forces from 0.5 % of ``f_hi`` to ``f_hi`` [N]."""
    ideal = np.linspace(0.005 * f_hi, f_hi, n)
    xi = np.asarray(mech.xi_from_tension(ideal), dtype=float)
    s = np.asarray(mech.cos_alpha(xi) + mech.cos_beta(xi), dtype=float)
    up = ideal + rod_friction / s
    load = np.asarray(friction.compensate(up), dtype=float) if friction is not None else up
    unload = np.array([_unloading(friction, t) for t in ideal - rod_friction / s])
    return FrictionBand(ideal_n=ideal, loading_n=load, unloading_n=unload,
                        dissipative_share=float(dissipative_share),
                        rod_friction_n=float(rod_friction))
