"""The virtual muscle: the Hill force the actuator renders (paper Eq. 1–3, 5–7; Thelen 2003).

Mapping of the actuator onto the muscle (paper §5.3–5.4, Fig. 13 and 15; rigid tendon): the
actuator's cable replaces the musculotendon unit, so its extension ``x = Δl_mt`` (cable end
position, grows when pulled out) stands for the fiber length **projected on the tendon**
(:mod:`nseca.muscle.actuator_map`). With Thelen's constant-thickness pennation
``l_m·sin φ = h = l_opt·sin φ0`` (Eq. 1–2):

    p(l_m) = l_m·cos φ = √(l_m² − h²),   x = p(l_m) − p(l_rest),
    l_m(x) = √((x + p(l_rest))² + h²)  (never below l_min = h/sin φ_max),
    cos φ = p/l_m,   v_m = ẋ·cos φ,

``l_rest`` the fiber length at x = 0 (default l_opt; BIClong: 0.1157 m). For a muscle
without pennation (h = 0) this is the paper's fiber-only mapping, l_m = l_rest + x,
v_m = ẋ, cos φ = 1 (the same numbers as before pennation was supported). x < 0 is a
fiber shorter than rest (no passive force; the motor takes up the cable).

The rendered force is the muscle's fiber force **along the tendon** (what the cable
carries; the power F·ẋ = F_m·v_m is the fiber's)

    F = s_F·(F_CE + F_PE)·cos φ,  F_CE = a·f_l(l_m/l_opt)·f_v(v_m/(v_max·l_opt), a)·F0  (Eq. 3),
                                  F_PE = f_PE(l_m/l_opt)·F0  (Thelen's passive curve;
                                  docs/conventions.md, "Erratum: Eq. 8"),

with f_l Eq. 5, f_v OpenSim's Thelen form (Eq. 6 with (0.25 + 0.75a)·v_max and the linear
extrapolation past 0.95·f_M) — force–length **and** force–velocity, which the paper left
out. ``activation`` a ∈ [0, 1] (or a normalized EMG u through Eq. 4). At zero velocity
this is OpenSim's Thelen2003Muscle tendon force at the same fiber length
(tests/test_emulation_pennation.py).

Two emulation scales, both 1 for the real muscle:

* ``force_scale`` s_F: the rendered muscle is s_F times as strong (F0' = s_F·F0) — an
  actuator designed for ≈ 50 N cannot render BIClong at full activation (624 N);
* ``time_scale`` σ ≥ 1: the rendered muscle is σ times slower (v_max' = v_max/σ; the
  fiber velocity the curves see is v_m = σ·ẋ·cos φ), so a motion played σ times slower
  gives the **same** normalized velocities, hence the same forces, as the real muscle at
  real speed (dynamic similarity); the actuator's cable speed is bounded (≈ 33 mm/s with
  the default profile, BIClong's fiber reaches 55 mm/s in the default contraction).

:meth:`VirtualMuscle.forces` is the vectorized reference (through
:meth:`nseca.muscle.Muscle.fiber_force` and :mod:`nseca.muscle.actuator_map`);
:func:`hill_total` the compiled per-tick kernel the controller runs (same formulas; tests
compare them). SI units: m, m/s, N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np

from nseca.errors import ParameterError
from nseca.layout import Layout
from nseca.muscle import Muscle, activation_from_emg, get_muscle
from nseca.muscle import actuator_map as amap
from nseca.muscle import kernels as mk

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: Constants of :func:`hill_total` (:meth:`VirtualMuscle.kernel_constants`): the rendered
#: F0 [N], l_opt and the rest length [m], v_max [m/s], the active curve's γ, the passive
#: curve's k_PE and ε0, the force–velocity constants (Thelen/OpenSim: A_f, f_len, the
#: extrapolation's start f_v0, w0, slope, d), the minimum activation, and the pennation
#: map (:mod:`nseca.muscle.actuator_map`): the thickness h = l_opt·sin φ0, the projected
#: rest fiber p(l_rest) and the shortest projected fiber p(l_min) [m] (h = 0: no pennation).
HILL_CONSTANTS = Layout("HillConstants", [
    "f0", "l_opt", "l_rest", "v_max", "gamma", "kpe", "e0", "af", "flen", "fv0", "w0",
    "slope", "d", "a_min", "h", "p_rest", "p_min"])
#: Outputs of :func:`hill_total` (the fields of :class:`HillForces`).
HILL_FORCES = Layout("HillForceVector", ["active", "passive", "total"])
H = HILL_CONSTANTS.index
HF = HILL_FORCES.index


@nb.njit(**_JIT)
def hill_total(c, x, v, a, out):
    """Rendered forces along the tendon at actuator extension ``x`` [m], velocity ``v``
    [m/s] (lengthening positive) and activation ``a``: out = (F_CE·cos φ, F_PE·cos φ, their
    sum) [N], scaled (module docstring). ``c``: :meth:`VirtualMuscle.kernel_constants`.
    Without pennation (h = 0) l_m = l_rest + x and cos φ = 1 exactly."""
    if a < c[H.a_min]:
        a = c[H.a_min]
    if a > 1.0:
        a = 1.0
    h = c[H.h]
    if h > 0.0:
        p = c[H.p_rest] + x
        if p < c[H.p_min]:
            p = c[H.p_min]
        lm = math.sqrt(p * p + h * h)
        cos = p / lm
    else:
        lm = c[H.l_rest] + x
        cos = 1.0
    ln = lm / c[H.l_opt]
    fal = mk.active_force_length(ln, c[H.gamma])
    fpe = mk.passive_force_length(ln, c[H.kpe], c[H.e0])
    fv = mk.force_velocity(v * cos / c[H.v_max], a, c[H.af], c[H.flen], c[H.d], c[H.fv0],
                           c[H.w0], c[H.slope])
    out[HF.active] = a * fal * fv * c[H.f0] * cos
    out[HF.passive] = fpe * c[H.f0] * cos
    out[HF.total] = out[HF.active] + out[HF.passive]


@dataclass(frozen=True)
class HillForces:
    """Forces of the virtual muscle along the tendon [N] (arrays or floats): ``active``
    F_CE·cos φ, ``passive`` F_PE·cos φ, ``total`` = their sum, all scaled by
    ``force_scale`` (cos φ = 1 without pennation)."""

    active: Any
    passive: Any
    total: Any

    def to_dict(self) -> dict[str, Any]:
        return {"active_n": self.active, "passive_n": self.passive, "total_n": self.total}


@dataclass(frozen=True)
class VirtualMuscle:
    """The muscle the actuator emulates (module docstring).

    Parameters
    ----------
    muscle:
        a :class:`~nseca.muscle.Muscle` or a built-in name (default ``"BIClong"``), with
        or without pennation.
    force_scale:
        s_F > 0: rendered forces are s_F·(F_CE + F_PE)·cos φ.
    time_scale:
        σ > 0: v_max' = v_max/σ (the emulated muscle is σ times slower).
    rest_length:
        fiber length at actuator extension 0 [m] (default: l_opt; a pennated muscle's
        must be ≥ its shortest fiber l_min = h/sin φ_max).
    emg_shape:
        the nonlinearity A of Eq. 4 used by :meth:`activation_from_emg` (A ≤ 0).
    """

    muscle: Muscle | str = "BIClong"
    force_scale: float = 1.0
    time_scale: float = 1.0
    rest_length: float | None = None
    emg_shape: float = -1.0
    _c: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        own = "VirtualMuscle"
        m = self.muscle
        if isinstance(m, str):
            m = get_muscle(m)
        if not isinstance(m, Muscle):
            raise ParameterError("muscle", self.muscle, "a Muscle or a built-in muscle name",
                                 owner=own)
        object.__setattr__(self, "muscle", m)
        for name in ("force_scale", "time_scale"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and 0 < v <= 1e3):
                raise ParameterError(name, v, "a finite number in (0, 1000]", owner=own)
        p = m.params
        lr = p.optimal_fiber_length if self.rest_length is None else self.rest_length
        if isinstance(lr, bool) or not isinstance(lr, (int, float)) or not (
                math.isfinite(lr) and lr > 0):
            raise ParameterError("rest_length", self.rest_length, "a finite length > 0 m",
                                 owner=own)
        h = amap.thickness(p)
        p_min = amap.minimum_projection(p)
        if h > 0.0:
            l_min = math.sqrt(p_min * p_min + h * h)
            if lr < l_min:
                raise ParameterError("rest_length", lr, f"≥ the shortest fiber of {p.name}, "
                                     f"h/sin φ_max = {l_min:.6g} m", owner=own)
        object.__setattr__(self, "rest_length", float(lr))
        if not (math.isfinite(self.emg_shape) and self.emg_shape <= 0):
            raise ParameterError("emg_shape", self.emg_shape, "finite and ≤ 0 (Eq. 4's A)",
                                 owner=own)
        fvk = m.constants.fvk
        c = HILL_CONSTANTS.pack({
            "f0": p.max_isometric_force * self.force_scale, "l_opt": p.optimal_fiber_length,
            "l_rest": float(lr),
            "v_max": p.max_contraction_velocity * p.optimal_fiber_length / self.time_scale,
            "gamma": p.kshape_active, "kpe": p.kshape_passive, "e0": p.fmax_muscle_strain,
            "af": fvk.af, "flen": fvk.flen, "fv0": fvk.fv0, "w0": fvk.w0,
            "slope": fvk.slope, "d": fvk.d, "a_min": p.minimum_activation,
            "h": h, "p_rest": amap.rest_projection(p, float(lr)), "p_min": p_min},
            owner="VirtualMuscle")
        c.setflags(write=False)
        object.__setattr__(self, "_c", c)

    # ---- mapping ---------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.muscle.name

    @property
    def optimal_fiber_length(self) -> float:
        return float(self.muscle.params.optimal_fiber_length)

    @property
    def max_isometric_force(self) -> float:
        """F0' = s_F·F0 [N] (the rendered muscle's strength)."""
        return float(self.muscle.params.max_isometric_force * self.force_scale)

    def fiber_length(self, extension: Any) -> Any:
        """l_m(x) = √((x + p(l_rest))² + h²) [m] (module docstring; l_rest + x without
        pennation), never below l_min."""
        return amap.fiber_from_extension(self.muscle.params, extension, self.rest_length)

    def extension(self, fiber_length: Any) -> Any:
        """x = p(l_m) − p(l_rest) [m] (the actuator extension that stands for
        ``fiber_length``; l_m − l_rest without pennation)."""
        return amap.extension_from_fiber(self.muscle.params, fiber_length, self.rest_length)

    def cos_pennation(self, fiber_length: Any) -> Any:
        """cos φ at ``fiber_length`` [m] (1 without pennation)."""
        return amap.cos_pennation(self.muscle.params, fiber_length)

    def fiber_velocity(self, extension: Any, velocity: Any) -> Any:
        """v_m = σ·ẋ·cos φ(l_m(x)) [m/s]: the fiber velocity the curves see at actuator
        extension ``extension`` [m] and velocity ``velocity`` [m/s] (σ = ``time_scale``)."""
        lm = self.fiber_length(extension)
        return amap.fiber_velocity_from_extension(
            self.muscle.params, lm, np.asarray(velocity, dtype=float) * self.time_scale)

    def actuator_velocity(self, extension: Any, fiber_velocity: Any) -> Any:
        """ẋ = v_m/(σ·cos φ(l_m(x))) [m/s]: the actuator velocity at which the curves see
        the fiber velocity ``fiber_velocity`` [m/s] (inverse of :meth:`fiber_velocity`)."""
        cos = self.cos_pennation(self.fiber_length(extension))
        return np.asarray(fiber_velocity, dtype=float) / (cos * self.time_scale)

    def kernel_constants(self) -> np.ndarray:
        """Constants of :func:`hill_total` (read-only)."""
        return self._c

    def activation_from_emg(self, u: Any) -> Any:
        """Eq. 4 with this muscle's ``emg_shape``."""
        return activation_from_emg(u, self.emg_shape)

    # ---- forces ----------------------------------------------------------------------
    def forces(self, extension: Any, velocity: Any, activation: Any) -> HillForces:
        """Rendered forces along the tendon (module docstring) at actuator extension [m],
        actuator velocity [m/s] and activation, vectorized through
        :meth:`nseca.muscle.Muscle.fiber_force` at l_m(x) and v_m = σ·ẋ·cos φ, times
        cos φ (= 1 without pennation: the fiber force itself)."""
        prm = self.muscle.params
        lm = amap.fiber_from_extension(prm, extension, self.rest_length)
        cos = amap.cos_pennation(prm, lm)
        v = np.asarray(velocity, dtype=float) * self.time_scale * cos
        scalar = np.ndim(extension) == 0 and np.ndim(velocity) == 0 \
            and np.ndim(activation) == 0
        if scalar:
            lm, v, cos = float(lm), float(v), float(cos)
        r = self.muscle.fiber_force(lm, v, activation)
        s = self.force_scale
        return HillForces(active=r.active_force * s * cos, passive=r.passive_force * s * cos,
                          total=r.total_force * s * cos)

    def isometric_force(self, extension: Any, activation: Any) -> Any:
        """s_F·F0·(a·f_l + f_PE)·cos φ [N]: the force–length curve along the tendon
        (v = 0)."""
        return self.forces(extension, np.zeros_like(np.asarray(extension, dtype=float)),
                           activation).total

    def to_dict(self) -> dict[str, Any]:
        p = self.muscle.params
        return {"muscle": p.name, "max_isometric_force_n": p.max_isometric_force,
                "optimal_fiber_length_m": p.optimal_fiber_length,
                "rest_length_m": self.rest_length, "force_scale": self.force_scale,
                "time_scale": self.time_scale,
                "rendered_max_isometric_force_n": self.max_isometric_force,
                "rendered_max_velocity_m_s": float(self._c[H.v_max]),
                "pennation_angle_at_optimal_rad": p.pennation_angle_at_optimal,
                "mapping": ("actuator extension x = fiber length − rest length (fiber only, "
                            "rigid tendon)" if self._c[H.h] == 0.0 else
                            "actuator extension x = l_m·cos φ − l_rest·cos φ_rest: the fiber "
                            "projected on a rigid tendon, constant-thickness pennation "
                            "(l_m·sin φ = l_opt·sin φ0), fiber velocity v_m = σ·ẋ·cos φ"),
                "force": "s_F·(a·f_l·f_v·F0 + f_PE·F0)·cos φ along the tendon (Eq. 1–3, 5, "
                         "6, Thelen passive; cos φ = 1 without pennation)"}
