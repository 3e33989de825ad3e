"""How the actuator's extension stands for a muscle: rigid tendon, constant-thickness pennation.

The actuator's cable replaces the musculotendon unit, so its extension x stands for the
change of the musculotendon length with the tendon rigid: the fiber's length **projected
on the tendon**, ``l_m·cos φ``. With Thelen's (and OpenSim's) constant-thickness pennation,
``l_m·sin φ = h = l_opt·sin φ0`` (Eq. 1–2), so

    p(l_m) = l_m·cos φ = √(l_m² − h²),          x = p(l_m) − p(l_rest),
    l_m(x) = √((x + p(l_rest))² + h²),           cos φ = p / l_m,

with ``l_rest`` the fiber length at x = 0 (default l_opt). The fiber velocity follows from
``d p/dt = v_m / cos φ``: ``v_m = ẋ·cos φ``. The force along the tendon (the cable) is the
fiber force times cos φ, so the power the actuator delivers, F·ẋ = F_m·cos φ·ẋ = F_m·v_m,
is the fiber's. For a muscle without pennation (h = 0) every map is the identity of the
paper's fiber-only mapping: l_m = l_rest + x, v_m = ẋ, cos φ = 1.

The fiber never gets shorter than Thelen's minimum ``l_min = h / sin φ_max`` (OpenSim's
``maximum_pennation_angle``, default acos 0.1): x below its image is clamped there. SI units.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nseca.muscle.curves import minimum_fiber_length
from nseca.muscle.parameters import MuscleParameters


def thickness(params: MuscleParameters) -> float:
    """h = l_opt·sin φ0 [m], the constant height of the pennated fiber (Eq. 1)."""
    return float(params.optimal_fiber_length * math.sin(params.pennation_angle_at_optimal))


def minimum_projection(params: MuscleParameters) -> float:
    """p(l_min) [m]: the shortest projected fiber (0 without pennation)."""
    h = thickness(params)
    if h == 0.0:
        return 0.0
    lmin = minimum_fiber_length(params.optimal_fiber_length, params.pennation_angle_at_optimal,
                                params.maximum_pennation_angle)
    return float(math.sqrt(max(lmin * lmin - h * h, 0.0)))


def projected_length(params: MuscleParameters, fiber_length: Any) -> Any:
    """p = l_m·cos φ = √(l_m² − h²) [m] (module docstring); l_m below l_min is clamped."""
    h = thickness(params)
    lm = np.asarray(fiber_length, dtype=float)
    if h == 0.0:
        return lm
    lmin = minimum_fiber_length(params.optimal_fiber_length, params.pennation_angle_at_optimal,
                                params.maximum_pennation_angle)
    lm = np.maximum(lm, lmin)
    return np.sqrt(lm * lm - h * h)


def rest_projection(params: MuscleParameters, rest_length: float | None = None) -> float:
    """p(l_rest) [m]: the projected fiber at actuator extension 0 (default l_rest = l_opt)."""
    lr = params.optimal_fiber_length if rest_length is None else rest_length
    return float(projected_length(params, lr))


def extension_from_fiber(params: MuscleParameters, fiber_length: Any,
                         rest_length: float | None = None) -> Any:
    """x = p(l_m) − p(l_rest) [m]: the actuator extension that stands for ``fiber_length``."""
    return projected_length(params, fiber_length) - rest_projection(params, rest_length)


def fiber_from_extension(params: MuscleParameters, extension: Any,
                         rest_length: float | None = None) -> Any:
    """l_m(x) = √((x + p(l_rest))² + h²) [m], never below l_min (module docstring)."""
    h = thickness(params)
    p = np.asarray(extension, dtype=float) + rest_projection(params, rest_length)
    if h == 0.0:
        return p
    p = np.maximum(p, minimum_projection(params))
    return np.sqrt(p * p + h * h)


def cos_pennation(params: MuscleParameters, fiber_length: Any) -> Any:
    """cos φ = p(l_m) / l_m at ``fiber_length`` (1 without pennation)."""
    lm = np.asarray(fiber_length, dtype=float)
    if thickness(params) == 0.0:
        return np.ones_like(lm)
    lmin = minimum_fiber_length(params.optimal_fiber_length, params.pennation_angle_at_optimal,
                                params.maximum_pennation_angle)
    lm = np.maximum(lm, lmin)
    return projected_length(params, lm) / lm


def fiber_velocity_from_extension(params: MuscleParameters, fiber_length: Any,
                                  velocity: Any) -> Any:
    """v_m = ẋ·cos φ [m/s] (lengthening positive) at ``fiber_length``."""
    return np.asarray(velocity, dtype=float) * cos_pennation(params, fiber_length)


__all__ = ["cos_pennation", "extension_from_fiber", "fiber_from_extension",
           "fiber_velocity_from_extension", "minimum_projection", "projected_length",
           "rest_projection", "thickness"]
