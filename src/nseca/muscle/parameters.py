"""Parameters of a Thelen 2003 Hill-type muscle (OpenSim's Thelen2003Muscle), validated."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from nseca.errors import ParameterError
from nseca.muscle import _checks as chk

#: OpenSim 4.6 refuses a Thelen2003Muscle whose minimum_activation is below this, and one
#: whose min_control is below its minimum_activation.
OPENSIM_MIN_ACTIVATION = 0.01

_OWNER = "MuscleParameters"


@dataclass(frozen=True)
class MuscleParameters:
    """One muscle's parameters, SI units; defaults are OpenSim 4.6's Thelen2003Muscle ones.

    Attributes
    ----------
    name: the muscle's name.
    max_isometric_force: F0 [N] (> 0).
    optimal_fiber_length: l_opt [m] (> 0).
    tendon_slack_length: l_ts [m] (> 0).
    pennation_angle_at_optimal: φ0 [rad] in [0, π/2).
    max_contraction_velocity: v_max [l_opt/s] (> 0).
    activation_time_constant, deactivation_time_constant: τ_act, τ_deact [s] (> 0).
    fmax_tendon_strain: tendon strain ε0 at F0 (> 0).
    fmax_muscle_strain: passive fiber strain ε0^M at F0 (> 0).
    kshape_active: γ of the active force–length Gaussian, Eq. 5 (> 0).
    kshape_passive: k_PE of the passive curve (> 0).
    af: A_f (the paper's A_s) of the force–velocity curve, Eq. 6 (> 0).
    flen: f_M, maximum normalized lengthening force (> 1).
    fv_linear_extrap_threshold: f_v extrapolated linearly past this fraction of f_M,
        in (1/f_M, 1).
    maximum_pennation_angle: φ_max [rad] in [φ0, π/2].
    minimum_activation: activation floor a_min in [0, 1); OpenSim 4.6 requires ≥ 0.01
        (reported by :meth:`opensim_issues`, not enforced).
    min_control, max_control: bounds of the excitation in [0, 1].
    """

    name: str
    max_isometric_force: float = 1000.0
    optimal_fiber_length: float = 0.1
    tendon_slack_length: float = 0.2
    pennation_angle_at_optimal: float = 0.0
    max_contraction_velocity: float = 10.0
    activation_time_constant: float = 0.015
    deactivation_time_constant: float = 0.05
    fmax_tendon_strain: float = 0.04
    fmax_muscle_strain: float = 0.6
    kshape_active: float = 0.45
    kshape_passive: float = 5.0
    af: float = 0.25
    flen: float = 1.4
    fv_linear_extrap_threshold: float = 0.95
    maximum_pennation_angle: float = math.acos(0.1)
    minimum_activation: float = 0.01
    min_control: float = 0.01
    max_control: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ParameterError("name", self.name, "a non-empty string", owner=_OWNER)

        def setf(field: str, allowed: str, ok) -> float:
            v = chk.real(_OWNER, field, getattr(self, field), allowed)
            if not ok(v):
                raise ParameterError(field, v, allowed, owner=f"{_OWNER}({self.name})")
            object.__setattr__(self, field, v)
            return v

        def pos(v: float) -> bool:
            return v > 0

        setf("max_isometric_force", "> 0 N", pos)
        setf("optimal_fiber_length", "> 0 m", pos)
        setf("tendon_slack_length", "> 0 m", pos)
        phi0 = setf("pennation_angle_at_optimal", "in [0, π/2) rad",
                    lambda v: 0.0 <= v < math.pi / 2)
        setf("max_contraction_velocity", "> 0 l_opt/s", pos)
        setf("activation_time_constant", "> 0 s", pos)
        setf("deactivation_time_constant", "> 0 s", pos)
        setf("fmax_tendon_strain", "> 0", pos)
        setf("fmax_muscle_strain", "> 0", pos)
        setf("kshape_active", "> 0", pos)
        setf("kshape_passive", "> 0", pos)
        setf("af", "> 0", pos)
        flen = setf("flen", "> 1", lambda v: v > 1.0)
        setf("fv_linear_extrap_threshold", f"in (1/flen, 1) = ({1.0 / flen:.6g}, 1)",
             lambda v: 1.0 / flen < v < 1.0)
        setf("maximum_pennation_angle",
             f"in [pennation_angle_at_optimal, π/2] = [{phi0:.6g}, {math.pi / 2:.6g}] rad",
             lambda v: phi0 <= v <= math.pi / 2)
        setf("minimum_activation", "in [0, 1)", lambda v: 0.0 <= v < 1.0)
        lo = setf("min_control", "in [0, 1]", lambda v: 0.0 <= v <= 1.0)
        setf("max_control", f"in [min_control, 1] = [{lo:g}, 1]", lambda v: lo <= v <= 1.0)

    # ------------------------------------------------------------------------------------
    def opensim_issues(self) -> tuple[str, ...]:
        """Values OpenSim 4.6 refuses for a Thelen2003Muscle, each as a sentence (may be empty).

        OpenSim 4.6 requires minimum_activation ≥ 0.01 and min_control ≥ minimum_activation
        (so min_control ≥ 0.01 too); older model files often have 0 and 1e-5.
        """
        out = []
        if self.minimum_activation < OPENSIM_MIN_ACTIVATION:
            out.append(f"{self.name}: minimum_activation = {self.minimum_activation:g} "
                       f"< {OPENSIM_MIN_ACTIVATION:g}, which OpenSim 4.6 rejects")
        if self.min_control < OPENSIM_MIN_ACTIVATION:
            out.append(f"{self.name}: min_control = {self.min_control:g} "
                       f"< {OPENSIM_MIN_ACTIVATION:g}, which OpenSim 4.6 rejects "
                       "(it must be ≥ minimum_activation ≥ 0.01)")
        elif self.min_control < self.minimum_activation:
            out.append(f"{self.name}: min_control = {self.min_control:g} "
                       f"< minimum_activation = {self.minimum_activation:g}, "
                       "which OpenSim 4.6 rejects")
        return tuple(out)

    def replace(self, **changes: Any) -> MuscleParameters:
        """A copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (JSON-ready)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> MuscleParameters:
        """Build from a mapping of field names; unknown keys raise ParameterError."""
        if not isinstance(d, Mapping):
            raise ParameterError("<dict>", d, "a mapping of MuscleParameters fields",
                                 owner=_OWNER)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(str(k) for k in d if k not in known)
        if unknown:
            raise ParameterError(unknown[0], d[unknown[0]],
                                 f"one of the known fields {sorted(known)}", owner=_OWNER)
        if "name" not in d:
            raise ParameterError("name", "<missing>", "present", owner=_OWNER)
        return cls(**dict(d))
