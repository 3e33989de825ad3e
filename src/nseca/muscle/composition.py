"""The force composition of paper Fig. 2: F_CE, F_PE and their sum over the fiber length."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from nseca.errors import ParameterError
from nseca.muscle.model import Muscle

#: Fig. 2's state: full activation, slow shortening v_n = −0.01, l_m from 0.5 to 1.8 l_opt.
FIG2_ACTIVATION = 1.0
FIG2_NORMALIZED_VELOCITY = -0.01
FIG2_RANGE = (0.5, 1.8)


@dataclass(frozen=True)
class ForceComposition:
    """F_CE = a·f_l·f_v·F0 (Eq. 3), F_PE = f_PE·F0 (Eq. 7) and F_CE + F_PE over l_m/l_opt.

    Arrays over ``normalized_length``; forces in N, multipliers normalized.
    """

    muscle: str
    activation: float
    normalized_velocity: float
    normalized_length: np.ndarray
    force_length: np.ndarray
    force_velocity: np.ndarray
    active_force: np.ndarray
    passive_force: np.ndarray
    total_force: np.ndarray
    max_isometric_force: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (arrays as lists by :func:`nseca.cli.common.print_json`)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def rows(self) -> list[tuple[float, float, float, float, float, float]]:
        """(l/l_opt, f_l, f_v, F_CE [N], F_PE [N], total [N]) per sample."""
        return list(zip(self.normalized_length.tolist(), self.force_length.tolist(),
                        self.force_velocity.tolist(), self.active_force.tolist(),
                        self.passive_force.tolist(), self.total_force.tolist(), strict=True))


def force_composition(muscle: Muscle, normalized_length=None, *,
                      activation: float = FIG2_ACTIVATION,
                      normalized_velocity: float = FIG2_NORMALIZED_VELOCITY,
                      points: int = 27) -> ForceComposition:
    """Fig. 2 of the paper for ``muscle``: forces at ``normalized_length`` (default: ``points``
    evenly spaced from 0.5 to 1.8 l_opt), activation 1 and v_n = −0.01 unless given."""
    if normalized_length is None:
        if not isinstance(points, int) or isinstance(points, bool) or points < 2:
            raise ParameterError("points", points, "an integer ≥ 2")
        normalized_length = np.linspace(*FIG2_RANGE, points)
    ln = np.atleast_1d(np.asarray(normalized_length, dtype=float))
    p = muscle.params
    lopt = p.optimal_fiber_length
    v = np.full_like(ln, float(normalized_velocity) * p.max_contraction_velocity * lopt)
    if not np.all(ln > 0):
        raise ParameterError("normalized_length", ln[~(ln > 0)][0], "> 0")
    res = muscle.fiber_force(ln * lopt, v, activation)
    return ForceComposition(
        muscle=p.name, activation=float(res.activation.flat[0]),
        normalized_velocity=float(normalized_velocity), normalized_length=ln,
        force_length=res.active_force_length_multiplier,
        force_velocity=res.force_velocity_multiplier, active_force=res.active_force,
        passive_force=res.passive_force, total_force=res.total_force,
        max_isometric_force=p.max_isometric_force)
