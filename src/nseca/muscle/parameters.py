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


_R = chk.PlausibleRange

#: Plausibility range of each physical field of :class:`MuscleParameters` with a fixed
#: range, and why. Chosen to accept every Thelen2003Muscle of real musculoskeletal models
#: (arm26, gait2392, Rajagopal 2015, rodent hind limbs) with margin for animal and robot
#: models, and to refuse unit mistakes and overflowing values (1e308 N). The fields whose
#: range depends on another field are in :data:`DEPENDENT_RANGES`.
RANGES: dict[str, chk.PlausibleRange] = {
    "max_isometric_force": _R(
        0.0, 1e5, "N",
        "F0: the largest human muscles of common models are ≈ 6 kN (Rajagopal 2015 soleus "
        "6195 N; arm26 0.44–0.99 kN), rodent muscles < 1 N; 100 kN leaves 15× margin for "
        "large-animal and robot models", lo_open=True),
    "optimal_fiber_length": _R(
        1e-3, 1.0, "m",
        "l_opt: human muscles 0.02–0.5 m (arm26 0.086–0.134 m, gait2392 sartorius ≈ 0.5 m), "
        "mouse hind-limb muscles a few mm; 1 mm–1 m"),
    "tendon_slack_length": _R(
        0.0, 2.0, "m",
        "l_ts: arm26 0.054–0.27 m, lower-limb models up to ≈ 0.5 m; 0 is refused because "
        "the tendon strain (l_t − l_ts)/l_ts divides by it (OpenSim's Thelen2003Muscle too); "
        "2 m leaves margin for large animals", lo_open=True),
    "pennation_angle_at_optimal": _R(
        0.0, math.pi / 2, "rad",
        "φ0: the fixed-width pennation geometry needs 0 ≤ φ0 < π/2 (real muscles ≤ ≈ 0.5 rad, "
        "arm26 ≤ 0.21 rad)", hi_open=True, label="[0, π/2)"),
    "max_contraction_velocity": _R(
        1.0, 50.0, "l_opt/s",
        "v_max: OpenSim's default and arm26 10 l_opt/s, other models 15–20; slow (tortoise) "
        "muscle ≈ 1–2, the fastest fibres ≈ 25; 1–50"),
    "activation_time_constant": _R(
        1e-4, 1.0, "s",
        "τ_act: 10–15 ms in OpenSim models (arm26 10 ms, default 15 ms), 5–60 ms in the "
        "literature; 0.1 ms–1 s"),
    "deactivation_time_constant": _R(
        1e-4, 1.0, "s",
        "τ_deact: 40–50 ms in OpenSim models (arm26 40 ms, default 50 ms), up to ≈ 200 ms "
        "in the literature; 0.1 ms–1 s"),
    "fmax_tendon_strain": _R(
        1e-3, 1.0, "",
        "ε0 of the tendon at F0: 0.033 (arm26, Thelen 2003), 0.04 (OpenSim 4.6 default), "
        "compliant Achilles models ≤ 0.1–0.15 (tendons rupture near 0.1); 0.001 allows a "
        "stiff robot tendon, 1 (double length at F0) is no tendon"),
    "fmax_muscle_strain": _R(
        0.1, 2.0, "",
        "ε0^M, passive fibre strain at F0: 0.5 (old adults) – 0.6 (young, OpenSim default "
        "and arm26), models 0.5–1; 0.1–2 keeps the passive exponential k_PE·(l − 1)/ε0 far "
        "from overflow"),
    "kshape_active": _R(
        0.05, 2.0, "",
        "γ, width of the active force–length Gaussian (Eq. 5): 0.45 (OpenSim default), 0.5 "
        "(arm26); 0.05–2 spans curves 0.2–1.4 l_opt wide"),
    "kshape_passive": _R(
        0.1, 20.0, "",
        "k_PE, exponential shape of the passive curve: 5 (OpenSim default), 4 (arm26); "
        "0.1 (nearly linear) – 20"),
    "af": _R(
        0.01, 1.0, "",
        "A_f (the paper's A_s, Eq. 6), Hill's a/F0: 0.25 (OpenSim default), 0.3 (arm26), "
        "0.1–0.4 measured; 0.01–1"),
    "flen": _R(
        1.0, 3.0, "",
        "f_M, maximum lengthening force / F0: 1.4 (OpenSim default), 1.8 (arm26), 1.4–2 "
        "measured; the curve needs > 1", lo_open=True),
    "minimum_activation": _R(
        0.0, 0.5, "",
        "a_min: 0 (arm26), 0.01 (OpenSim 4.6's minimum, reported by opensim_issues), models "
        "≤ 0.05; a floor above 0.5 would keep the muscle half active at rest"),
    "min_control": _R(
        0.0, 1.0, "", "lower bound of the excitation, a fraction of full excitation"),
}

#: Ranges that depend on another field (interval, unit, reason), for documentation;
#: checked in :meth:`MuscleParameters.__post_init__`.
DEPENDENT_RANGES: dict[str, tuple[str, str, str]] = {
    "fv_linear_extrap_threshold": (
        "(1/flen, 1)", "", "f_v is extrapolated linearly past this fraction of f_M; the "
        "curve exists only between 1/f_M and 1 (OpenSim default 0.95)"),
    "maximum_pennation_angle": (
        "[pennation_angle_at_optimal, π/2]", "rad",
        "φ_max: the fixed-width geometry reaches π/2 at most (OpenSim default acos(0.1) = "
        "1.47 rad)"),
    "max_control": ("[min_control, 1]", "", "upper bound of the excitation"),
}


@dataclass(frozen=True)
class MuscleParameters:
    """One muscle's parameters, SI units; defaults are OpenSim 4.6's Thelen2003Muscle ones.

    Every physical field has a plausibility range (:data:`RANGES`, reasons there and in
    ``docs/plausibility.md``): a value outside it raises
    :class:`~nseca.errors.ParameterError` naming the field, the value and the range.

    Attributes
    ----------
    name: the muscle's name (a non-empty string).
    max_isometric_force: F0 [N] in (0, 1e5].
    optimal_fiber_length: l_opt [m] in [0.001, 1].
    tendon_slack_length: l_ts [m] in (0, 2] (0 is refused: the strain divides by it).
    pennation_angle_at_optimal: φ0 [rad] in [0, π/2).
    max_contraction_velocity: v_max [l_opt/s] in [1, 50].
    activation_time_constant, deactivation_time_constant: τ_act, τ_deact [s] in
        [1e-4, 1].
    fmax_tendon_strain: tendon strain ε0 at F0 in [0.001, 1].
    fmax_muscle_strain: passive fiber strain ε0^M at F0 in [0.1, 2].
    kshape_active: γ of the active force–length Gaussian, Eq. 5, in [0.05, 2].
    kshape_passive: k_PE of the passive curve in [0.1, 20].
    af: A_f (the paper's A_s) of the force–velocity curve, Eq. 6, in [0.01, 1].
    flen: f_M, maximum normalized lengthening force, in (1, 3].
    fv_linear_extrap_threshold: f_v extrapolated linearly past this fraction of f_M,
        in (1/f_M, 1).
    maximum_pennation_angle: φ_max [rad] in [φ0, π/2].
    minimum_activation: activation floor a_min in [0, 0.5]; OpenSim 4.6 requires ≥ 0.01
        (reported by :meth:`opensim_issues`, not enforced).
    min_control, max_control: bounds of the excitation, 0 ≤ min_control ≤ max_control ≤ 1.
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
        owner = f"{_OWNER}({self.name})"

        def setf(field: str, allowed: str, ok) -> float:
            v = chk.real(_OWNER, field, getattr(self, field), allowed)
            if not ok(v):
                raise ParameterError(field, v, allowed, owner=owner)
            object.__setattr__(self, field, v)
            return v

        for field, rng in RANGES.items():
            setf(field, rng.allowed(), rng.__contains__)
        flen, phi0, lo = self.flen, self.pennation_angle_at_optimal, self.min_control
        setf("fv_linear_extrap_threshold", f"in (1/flen, 1) = ({1.0 / flen:.6g}, 1)",
             lambda v: 1.0 / flen < v < 1.0)
        setf("maximum_pennation_angle",
             f"in [pennation_angle_at_optimal, π/2] = [{phi0:.6g}, {math.pi / 2:.6g}] rad",
             lambda v: phi0 <= v <= math.pi / 2)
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
