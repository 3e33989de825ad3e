"""The unloading branch of the pulley friction as fitted: F_c = F_c1·(1 + k1u(F_c1)).

While the spring extends (tension falling) the pulleys' friction reverses, and the fitted
branch (:func:`nseca.identify.friction.fit_unloading_friction`) is
k1u = u·F_c1^v + w, clipped to [−k1_max, k1_max]: **signed**, unlike the loading branch's
Eq. 20 (:class:`~nseca.mechanism.PulleyFriction`, clipped to [0, k1_max]), because an
identified branch also carries the non-dissipative share of the loss (a spring-rate or
sensor error of the controller's model, docs/twin.md), which puts the end tension above
the spring-inferred one on both branches. So the loading branch's construction check (its
forward map F_c1·(1 − k1_eff) strictly increasing, what Eq. 21's inverse needs) does not
apply: a valid unloading fit can fail it (e.g. u > 0, v ≈ 2.5, w ≈ −0.13 of a plant with a
14 % stiffer spring), and a controller that then fell back to the mirror image of the
loading branch would believe a stick band several newtons wide. The controller's model
inverts this branch on a grid with a monotone envelope
(:meth:`nseca.control.model.ControllerModel.end_tension_unloading`). SI units: N.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from nseca.errors import ParameterError
from nseca.mechanism._checks import fields_from_dict, real_parameter

_OWNER = "UnloadingFriction"


@dataclass(frozen=True)
class UnloadingFriction:
    """k1u(F_c1) = u·F_c1^v + w of the unloading branch (module docstring); ``u`` [N^−v],
    ``v``, ``w`` finite; the clip ``k1_max`` in (0, 1)."""

    u: float
    v: float
    w: float
    k1_max: float = 0.9

    def __post_init__(self) -> None:
        for name in ("u", "v", "w"):
            object.__setattr__(self, name,
                               real_parameter(_OWNER, name, getattr(self, name), "finite"))
        k1_max = real_parameter(_OWNER, "k1_max", self.k1_max, "0 < k1_max < 1")
        if not 0.0 < k1_max < 1.0:
            raise ParameterError("k1_max", self.k1_max, "0 < k1_max < 1", owner=_OWNER)
        object.__setattr__(self, "k1_max", k1_max)

    def k1(self, end_tension: ArrayLike) -> Any:
        """Raw k1u = u·F_c1^v + w at end tensions F_c1 ≥ 0 [N] (±inf at 0 for v < 0)."""
        f = np.asarray(end_tension, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            k = self.u * np.power(f, self.v) + self.w
        return float(k) if np.ndim(end_tension) == 0 else k

    def to_dict(self) -> dict[str, float]:
        """``{"u", "v", "w", "k1_max"}``."""
        return {"u": self.u, "v": self.v, "w": self.w, "k1_max": self.k1_max}

    @classmethod
    def from_dict(cls, d: Any) -> UnloadingFriction:
        """Build from ``{"u", "v", "w"}`` (``"k1_max"`` optional); a missing, unknown or
        non-numeric key raises :class:`~nseca.errors.ParameterError` naming it."""
        return cls(**fields_from_dict(_OWNER, d, ("u", "v", "w"), ("k1_max",)))

