"""The Hill-type muscle (paper §2, Eq. 1–8) with OpenSim's Thelen2003Muscle curves.

:class:`Muscle` binds :class:`~nseca.muscle.parameters.MuscleParameters` to the curves of
:mod:`nseca.muscle.curves`: normalized curves and their derivatives, the fiber forces
F_CE = a·f_l·f_v·F0 (Eq. 3) and F_PE = f_PE·F0 (Eq. 7) from a fiber length and velocity,
the musculotendon equilibrium and the activation dynamics.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from nseca.errors import ParameterError
from nseca.muscle import _checks as chk
from nseca.muscle import _kernels, curves
from nseca.muscle import activation_dynamics as act
from nseca.muscle.constants import MuscleConstants
from nseca.muscle.equilibrium import EquilibriumResult, solve
from nseca.muscle.parameters import MuscleParameters

#: A float for scalar input, an array otherwise.
FloatOrArray = float | np.ndarray

#: Arrays of at least this many fiber states go through the compiled kernel
#: (:mod:`nseca.muscle._kernels`); smaller ones through NumPy (same numbers, no JIT wait).
COMPILED_THRESHOLD = 50_000


@dataclass(frozen=True)
class FiberForceResult:
    """Fiber forces at given fiber states (floats for scalar input, arrays otherwise).

    Attributes
    ----------
    fiber_length [m], fiber_velocity [m/s] (lengthening positive), activation (clamped to
    [minimum_activation, 1]), normalized_fiber_length, normalized_fiber_velocity,
    active_force_length_multiplier f_l, force_velocity_multiplier f_v,
    passive_force_multiplier f_PE, active_force F_CE = a·f_l·f_v·F0 [N] (Eq. 3),
    passive_force F_PE = f_PE·F0 [N] (Eq. 7), total_force F_CE + F_PE [N],
    pennation_angle φ [rad], force_along_tendon (F_CE + F_PE)·cos φ [N] (Eq. 2, F_VE = 0).
    """

    fiber_length: Any
    fiber_velocity: Any
    activation: Any
    normalized_fiber_length: Any
    normalized_fiber_velocity: Any
    active_force_length_multiplier: Any
    force_velocity_multiplier: Any
    passive_force_multiplier: Any
    active_force: Any
    passive_force: Any
    total_force: Any
    pennation_angle: Any
    force_along_tendon: Any

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class Muscle:
    """A Thelen 2003 / OpenSim Thelen2003Muscle Hill-type muscle.

    ``params`` are its :class:`MuscleParameters`; ``notes`` record anything worth knowing
    about where they came from (e.g. values OpenSim 4.6 rejects); ``source`` names the file
    or library they came from. Methods are vectorized over NumPy arrays and broadcast their
    arguments. Activations must lie in [0, 1] and are clamped to [minimum_activation, 1].
    """

    params: MuscleParameters
    notes: tuple[str, ...] = ()
    source: str = ""
    _c: MuscleConstants = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.params, MuscleParameters):
            raise ParameterError("params", self.params, "a MuscleParameters", owner="Muscle")
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))
        object.__setattr__(self, "_c", MuscleConstants(self.params))

    @property
    def constants(self) -> MuscleConstants:
        """The precomputed constants the solvers read (:mod:`nseca.muscle.constants`)."""
        return self._c

    @property
    def name(self) -> str:
        """The muscle's name."""
        return self.params.name

    # ---- normalized curves --------------------------------------------------------------
    def active_force_length(self, l_norm: ArrayLike) -> FloatOrArray:
        """f_l(l_m/l_opt), Eq. 5 with γ = ``kshape_active``."""
        return curves.active_force_length(l_norm, self.params.kshape_active)

    def active_force_length_derivative(self, l_norm: ArrayLike) -> FloatOrArray:
        """d f_l/d(l_m/l_opt)."""
        return curves.active_force_length_derivative(l_norm, self.params.kshape_active)

    def passive_force_length(self, l_norm: ArrayLike) -> FloatOrArray:
        """f_PE(l_m/l_opt), Thelen's passive curve (corrected Eq. 8)."""
        p = self.params
        return curves.passive_force_length(l_norm, p.kshape_passive, p.fmax_muscle_strain)

    def passive_force_length_derivative(self, l_norm: ArrayLike) -> FloatOrArray:
        """d f_PE/d(l_m/l_opt)."""
        p = self.params
        return curves.passive_force_length_derivative(l_norm, p.kshape_passive,
                                                      p.fmax_muscle_strain)

    def passive_force_length_inverse(self, force: ArrayLike) -> FloatOrArray:
        """l_m/l_opt at which f_PE equals ``force`` (units of F0, ≥ 0)."""
        p = self.params
        return curves.passive_force_length_inverse(force, p.kshape_passive,
                                                   p.fmax_muscle_strain)

    def _clamp(self, activation):
        a, scalar = chk.activation(activation)
        return np.clip(a, self.params.minimum_activation, 1.0), scalar

    def force_velocity(self, v_norm: ArrayLike, activation: ArrayLike = 1.0) -> FloatOrArray:
        """f_v(v_n, a), OpenSim's Thelen form (Eq. 6 with (0.25 + 0.75a)·v_max scaling and
        linear extrapolation past ``fv_linear_extrap_threshold``·f_M); v_n over v_max·l_opt."""
        p = self.params
        a, s = self._clamp(activation)
        out = curves.force_velocity(v_norm, a, p.af, p.flen, p.fv_linear_extrap_threshold)
        return float(out) if s and np.ndim(out) == 0 else out

    def force_velocity_derivative(self, v_norm: ArrayLike,
                                  activation: ArrayLike = 1.0) -> FloatOrArray:
        """∂f_v/∂v_n at activation ``activation``."""
        p = self.params
        a, s = self._clamp(activation)
        out = curves.force_velocity_derivative(v_norm, a, p.af, p.flen,
                                               p.fv_linear_extrap_threshold)
        return float(out) if s and np.ndim(out) == 0 else out

    def force_velocity_inverse(self, fv: ArrayLike, activation: ArrayLike = 1.0) -> FloatOrArray:
        """v_n at which f_v(v_n, a) = ``fv`` (≥ 0)."""
        p = self.params
        a, s = self._clamp(activation)
        out = curves.force_velocity_inverse(fv, a, p.af, p.flen, p.fv_linear_extrap_threshold)
        return float(out) if s and np.ndim(out) == 0 else out

    def tendon_force_length(self, strain: ArrayLike) -> FloatOrArray:
        """f_SE(ε), Thelen's tendon curve with OpenSim's exact toe constants."""
        return curves.tendon_force_length(strain, self.params.fmax_tendon_strain)

    def tendon_force_length_derivative(self, strain: ArrayLike) -> FloatOrArray:
        """d f_SE/dε."""
        return curves.tendon_force_length_derivative(strain, self.params.fmax_tendon_strain)

    def tendon_strain_from_force(self, force: ArrayLike) -> FloatOrArray:
        """ε at which f_SE equals ``force`` (units of F0, ≥ 0)."""
        return curves.tendon_strain_from_force(force, self.params.fmax_tendon_strain)

    def pennation_angle(self, fiber_length: ArrayLike) -> FloatOrArray:
        """φ [rad] at ``fiber_length`` [m] (constant thickness, Eq. 1–2)."""
        p = self.params
        return curves.pennation_angle(fiber_length, p.optimal_fiber_length,
                                      p.pennation_angle_at_optimal, p.maximum_pennation_angle)

    # ---- forces -------------------------------------------------------------------------
    def fiber_force(self, fiber_length: ArrayLike, fiber_velocity: ArrayLike = 0.0,
                    activation: ArrayLike = 1.0) -> FiberForceResult:
        """F_CE (Eq. 3), F_PE (Eq. 7) and their sum [N] from the fiber state.

        ``fiber_length`` [m] (> 0), ``fiber_velocity`` [m/s] (lengthening positive),
        ``activation`` in [0, 1] (clamped to [minimum_activation, 1]); broadcast together.
        """
        c = self._c
        lm, s1 = chk.array("fiber_length", fiber_length)
        chk.positive("fiber_length", lm, "m")
        vm, s2 = chk.array("fiber_velocity", fiber_velocity)
        a, s3 = chk.activation(activation)
        if lm.shape == vm.shape == a.shape and lm.size >= COMPILED_THRESHOLD:
            rows = _kernels.fiber_force(c, lm.ravel(), vm.ravel(), a.ravel())
            a, fal, fv, fpe, active, passive, total, phi, along = (
                r.reshape(lm.shape) for r in rows)
            ln = lm * c.inv_lopt
            vn = vm * c.inv_vmax_lopt
        else:
            a = np.clip(a, c.a_min, 1.0)
            ln = lm * c.inv_lopt
            vn = vm * c.inv_vmax_lopt
            fal = c.active_force_length(ln)
            fpe = c.passive_force_length(ln)
            fv = c.force_velocity(vn, a)
            active = a * fal * fv * c.f0
            passive = fpe * c.f0
            total = active + passive
            cos = c.cos_pennation(lm) if c.h > 0.0 else np.ones_like(total)
            phi = np.arccos(np.clip(cos, -1.0, 1.0))
            along = total * cos
        scalar = s1 and s2 and s3

        def o(v):
            v = np.broadcast_to(v, np.shape(total))
            return float(v) if scalar else np.asarray(v)

        return FiberForceResult(
            fiber_length=o(lm), fiber_velocity=o(vm), activation=o(a),
            normalized_fiber_length=o(ln), normalized_fiber_velocity=o(vn),
            active_force_length_multiplier=o(fal), force_velocity_multiplier=o(fv),
            passive_force_multiplier=o(fpe), active_force=o(active), passive_force=o(passive),
            total_force=o(total), pennation_angle=o(phi), force_along_tendon=o(along),
        )

    def equilibrium(self, mt_length: ArrayLike, activation: ArrayLike, velocity: ArrayLike = 0.0,
                    tendon: str = "compliant") -> EquilibriumResult:
        """Musculotendon equilibrium at length ``mt_length`` [m], ``activation`` and
        musculotendon lengthening speed ``velocity`` [m/s] (see :mod:`.equilibrium`).

        ``tendon="compliant"`` solves for the fiber length; ``"rigid"`` takes the tendon at
        its slack length (the paper's simplification). Where the fiber force exceeds the
        tendon force even at the shortest fiber, the state is clamped there as OpenSim's
        Thelen2003Muscle does (``clamped``, ``bound``); ConvergenceError only for a solve
        that does not converge; never returns NaN.
        """
        return solve(self._c, mt_length, activation, velocity, tendon)

    # ---- activation dynamics ------------------------------------------------------------
    def activation_derivative(self, activation: ArrayLike, excitation: ArrayLike) -> FloatOrArray:
        """da/dt [1/s] (first-order dynamics with τ_act, τ_deact; OpenSim form)."""
        p = self.params
        return act.activation_derivative(activation, excitation, p.activation_time_constant,
                                         p.deactivation_time_constant, p.minimum_activation)

    def activation_step(self, activation: ArrayLike, excitation: ArrayLike,
                        dt: float) -> FloatOrArray:
        """Activation after ``dt`` [s] at constant excitation (exact exponential step)."""
        p = self.params
        return act.activation_step(activation, excitation, dt, p.activation_time_constant,
                                   p.deactivation_time_constant, p.minimum_activation)

    def to_dict(self) -> dict[str, Any]:
        """Parameters, notes and source as a dict."""
        return {"params": self.params.to_dict(), "notes": list(self.notes),
                "source": self.source}
