"""The design target: a muscle's passive force against actuator extension.

Two targets, both in N against the extension Δl [m] beyond the actuator's rest length:

- ``"fiber"`` (the paper's §3.3 and Fig. 13, the default): the actuator's rest length is the
  muscle's optimal fiber length l_opt (the paper's "resting length 0.116 m" for BIClong) and
  ``F(Δl) = F0·f_PE(l_m(Δl)/l_opt)·cos φ(l_m(Δl))`` with Thelen's passive curve
  (docs/conventions.md, "Erratum: Eq. 8"): the passive fiber force along the tendon at the
  virtual muscle's map (:mod:`nseca.muscle.actuator_map`: the extension is the fiber
  projected on a rigid tendon, constant-thickness pennation, Eq. 1–2), so a pennated
  muscle's designed mechanism and its :class:`~nseca.emulation.VirtualMuscle` agree.
  Without pennation l_m = l_opt + Δl and cos φ = 1: ``F0·f_PE((l_opt + Δl)/l_opt)``, the
  paper's target.
- ``"musculotendon"``: the passive musculotendon unit (activation 0, compliant tendon, fiber
  and tendon in series, :meth:`Muscle.equilibrium`); the rest length is the slack state
  ``l_s = l_opt·cos φ0 + l_ts`` (fiber at l_opt, tendon at its slack length, zero force) and
  ``F(Δl)`` is the tendon force at musculotendon length ``l_s + Δl``. Passive means
  activation exactly 0: the muscle's activation floor ``minimum_activation`` (which
  OpenSim 4.6 requires to be ≥ 0.01, and which :class:`Muscle` clamps to) is set to 0 for
  this target, since a 1 % activation would add ≈ 1 % of F0 of active force at rest.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from nseca.errors import ParameterError
from nseca.muscle import Muscle
from nseca.muscle import actuator_map as amap

#: The targets a design can fit.
TARGETS: tuple[str, ...] = ("fiber", "musculotendon")

#: Allowed force scales S of a design: (0, 1000] (the virtual muscle's own range).
FORCE_SCALE_MAX = 1e3


def check_force_scale(value: object, field: str = "force_scale") -> float:
    """``value`` as a float if it is a finite number in (0, :data:`FORCE_SCALE_MAX`], else
    ParameterError naming ``field``."""
    ok = (isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
          and math.isfinite(value) and 0.0 < value <= FORCE_SCALE_MAX)
    if not ok:
        raise ParameterError(field, value, f"a number in (0, {FORCE_SCALE_MAX:g}] (the muscle's "
                                           "force scale S: the design fits S·F_PE)")
    return float(value)


def validate_target(target: str) -> str:
    """Return ``target`` if it is one of :data:`TARGETS`, else raise ParameterError."""
    if target not in TARGETS:
        raise ParameterError("target", target, f"one of {', '.join(TARGETS)}")
    return target


def rest_length(muscle: Muscle, target: str = "fiber") -> float:
    """The actuator's rest length [m]: l_opt (fiber) or l_opt·cos φ0 + l_ts (musculotendon)."""
    validate_target(target)
    p = muscle.params
    if target == "fiber":
        return float(p.optimal_fiber_length)
    return float(p.optimal_fiber_length * math.cos(p.pennation_angle_at_optimal)
                 + p.tendon_slack_length)


def passive_force(muscle: Muscle, extension: ArrayLike, target: str = "fiber",
                  force_scale: float = 1.0) -> np.ndarray:
    """Passive force [N] of ``muscle`` at actuator extension(s) ``extension`` [m], ≥ 0,
    times ``force_scale`` S (a force-scaled design fits S·F_PE: :mod:`nseca.design.scale`).

    Fiber: ``F0·f_PE(l_m(Δl)/l_opt)·cos φ`` (Thelen's passive curve, the corrected Eq. 8,
    along the tendon at the actuator map; ``F0·f_PE((l_opt + Δl)/l_opt)`` without pennation).
    Musculotendon: tendon force of the passive (activation 0) compliant-tendon
    equilibrium at ``l_opt·cos φ0 + l_ts + Δl``. Vectorized over ``extension``.
    """
    validate_target(target)
    check_force_scale(force_scale)
    return force_scale * _passive_force(muscle, np.asarray(extension, dtype=float), target)


def _passive_force(muscle: Muscle, dl: np.ndarray, target: str) -> np.ndarray:
    p = muscle.params
    if target == "fiber":
        l_opt = float(p.optimal_fiber_length)
        lm = amap.fiber_from_extension(p, dl, l_opt)  # l_opt + Δl without pennation
        return p.max_isometric_force * np.asarray(
            muscle.passive_force_length(lm / l_opt), dtype=float) * amap.cos_pennation(p, lm)
    if p.minimum_activation > 0.0:  # truly passive: no activation floor (module docstring)
        muscle = dataclasses.replace(
            muscle, params=dataclasses.replace(p, minimum_activation=0.0))
    eq = muscle.equilibrium(rest_length(muscle, target) + dl, 0.0, tendon="compliant")
    return np.asarray(eq.tendon_force, dtype=float).reshape(dl.shape)
