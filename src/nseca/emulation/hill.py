"""The virtual muscle: the Hill force the actuator renders (paper Eq. 3, 5–7; Thelen 2003).

Mapping of the actuator onto the muscle (paper §5.3–5.4, Fig. 13 and 15): the actuator's
length stands for the muscle's **fiber** length (rigid tendon, no pennation; fiber-only),
its extension ``x = Δl_mt`` (cable end position, grows when pulled out) being

    l_m = l_rest + x,       l_rest = l_opt by default (BIClong: 0.1157 m),

so x < 0 is a fiber shorter than rest (no passive force; the motor takes up the cable).
The rendered force is the muscle's total fiber force

    F = s_F·(F_CE + F_PE),  F_CE = a·f_l(l_m/l_opt)·f_v(v_m/(v_max·l_opt), a)·F0  (Eq. 3),
                            F_PE = f_PE(l_m/l_opt)·F0  (Thelen's passive curve;
                            docs/conventions.md, "Erratum: Eq. 8"),

with f_l Eq. 5, f_v OpenSim's Thelen form (Eq. 6 with (0.25 + 0.75a)·v_max and the linear
extrapolation past 0.95·f_M) — force–length **and** force–velocity, which the paper left
out. ``activation`` a ∈ [0, 1] (or a normalized EMG u through Eq. 4).

Two emulation scales, both 1 for the real muscle:

* ``force_scale`` s_F: the rendered muscle is s_F times as strong (F0' = s_F·F0) — an
  actuator designed for ≈ 50 N cannot render BIClong at full activation (624 N);
* ``time_scale`` σ ≥ 1: the rendered muscle is σ times slower (v_max' = v_max/σ), so a
  motion played σ times slower gives the **same** normalized velocities, hence the same
  forces, as the real muscle at real speed (dynamic similarity); the actuator's cable
  speed is bounded (≈ 33 mm/s with the default profile, BIClong's fiber reaches 55 mm/s
  in the default contraction).

:meth:`VirtualMuscle.forces` is the vectorized reference (through
:meth:`nseca.muscle.Muscle.fiber_force`); :func:`hill_total` the compiled per-tick kernel
the controller runs (same formulas; tests compare them). SI units: m, m/s, N.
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
from nseca.muscle import kernels as mk

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: Constants of :func:`hill_total` (:meth:`VirtualMuscle.kernel_constants`): the rendered
#: F0 [N], l_opt and the rest length [m], v_max [m/s], the active curve's γ, the passive
#: curve's k_PE and ε0, the force–velocity constants (Thelen/OpenSim: A_f, f_len, the
#: extrapolation's start f_v0, w0, slope, d), the minimum activation.
HILL_CONSTANTS = Layout("HillConstants", [
    "f0", "l_opt", "l_rest", "v_max", "gamma", "kpe", "e0", "af", "flen", "fv0", "w0",
    "slope", "d", "a_min"])
#: Outputs of :func:`hill_total` (the fields of :class:`HillForces`).
HILL_FORCES = Layout("HillForceVector", ["active", "passive", "total"])
H = HILL_CONSTANTS.index
HF = HILL_FORCES.index


@nb.njit(**_JIT)
def hill_total(c, x, v, a, out):
    """Rendered forces at actuator extension ``x`` [m], velocity ``v`` [m/s] (lengthening
    positive) and activation ``a``: out = (F_CE, F_PE, F_CE + F_PE) [N], scaled (module
    docstring). ``c``: :meth:`VirtualMuscle.kernel_constants`."""
    if a < c[H.a_min]:
        a = c[H.a_min]
    if a > 1.0:
        a = 1.0
    ln = (c[H.l_rest] + x) / c[H.l_opt]
    fal = mk.active_force_length(ln, c[H.gamma])
    fpe = mk.passive_force_length(ln, c[H.kpe], c[H.e0])
    fv = mk.force_velocity(v / c[H.v_max], a, c[H.af], c[H.flen], c[H.d], c[H.fv0],
                           c[H.w0], c[H.slope])
    out[HF.active] = a * fal * fv * c[H.f0]
    out[HF.passive] = fpe * c[H.f0]
    out[HF.total] = out[HF.active] + out[HF.passive]


@dataclass(frozen=True)
class HillForces:
    """Forces of the virtual muscle [N] (arrays or floats): ``active`` F_CE,
    ``passive`` F_PE, ``total`` = F_CE + F_PE, all scaled by ``force_scale``."""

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
        a :class:`~nseca.muscle.Muscle` or a built-in name (default ``"BIClong"``).
    force_scale:
        s_F > 0: rendered forces are s_F·(F_CE + F_PE).
    time_scale:
        σ > 0: v_max' = v_max/σ (the emulated muscle is σ times slower).
    rest_length:
        fiber length at actuator extension 0 [m] (default: l_opt).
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
        if p.pennation_angle_at_optimal != 0.0:
            # the actuator renders the fiber force; with pennation the mapping would need
            # the fiber direction (not what the paper's mapping does)
            raise ParameterError("muscle", p.name, "a muscle without pennation "
                                 "(pennation_angle_at_optimal = 0)", owner=own)
        lr = p.optimal_fiber_length if self.rest_length is None else self.rest_length
        if isinstance(lr, bool) or not isinstance(lr, (int, float)) or not (
                math.isfinite(lr) and lr > 0):
            raise ParameterError("rest_length", self.rest_length, "a finite length > 0 m",
                                 owner=own)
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
            "slope": fvk.slope, "d": fvk.d, "a_min": p.minimum_activation},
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
        """l_m = l_rest + x [m]."""
        return self.rest_length + np.asarray(extension, dtype=float)

    def extension(self, fiber_length: Any) -> Any:
        """x = l_m − l_rest [m] (the actuator extension that stands for ``fiber_length``)."""
        return np.asarray(fiber_length, dtype=float) - self.rest_length

    def kernel_constants(self) -> np.ndarray:
        """Constants of :func:`hill_total` (read-only)."""
        return self._c

    def activation_from_emg(self, u: Any) -> Any:
        """Eq. 4 with this muscle's ``emg_shape``."""
        return activation_from_emg(u, self.emg_shape)

    # ---- forces ----------------------------------------------------------------------
    def forces(self, extension: Any, velocity: Any, activation: Any) -> HillForces:
        """Rendered forces (module docstring) at actuator extension [m], actuator
        velocity [m/s] and activation, vectorized through
        :meth:`nseca.muscle.Muscle.fiber_force` (fiber velocity = σ·actuator velocity)."""
        x = np.asarray(extension, dtype=float)
        v = np.asarray(velocity, dtype=float) * self.time_scale
        r = self.muscle.fiber_force(self.rest_length + x, v, activation)
        s = self.force_scale
        return HillForces(active=r.active_force * s, passive=r.passive_force * s,
                          total=r.total_force * s)

    def isometric_force(self, extension: Any, activation: Any) -> Any:
        """s_F·F0·(a·f_l + f_PE) [N]: the force–length curve (v = 0)."""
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
                "mapping": "actuator extension x = fiber length − rest length (fiber only, "
                           "rigid tendon)",
                "force": "s_F·(a·f_l·f_v·F0 + f_PE·F0) (Eq. 3, 5, 6, Thelen passive)"}
