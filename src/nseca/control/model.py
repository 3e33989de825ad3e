"""What the controller believes about the actuator: the plant never reads the controller's
model, and the controller never reads the plant's (docs/architecture.md,
"The controller–actuator seam"). Its nominal hardware constants come from a
:class:`~nseca.hardware.HardwareProfile` (the datasheet, docs/architecture.md,
"nseca.hardware"), which sits below both the plant and the controllers.

:class:`ControllerModel` holds the controller's own copy of the mechanism (Eq. 9–14,
possibly with a wrong spring rate), its identified friction (Eq. 19–21) and the nominal
hardware constants it needs (Eq. 17–18, 22–23). The true plant may differ in every value.

Friction as the controller models it — two branches and a stick band:

* **loading** (spring being compressed, tension rising): the paper's Eq. 19–21,
  F_c = F_c1·(1 − k1(F_c1)), inverted by Eq. 21 (:meth:`PulleyFriction.compensate`);
* **unloading** (spring extending, tension falling): friction reverses (it is dissipative),
  F_c = F_c1·(1 + k1u(F_c1)) with its own fit k1u = u'·F_c1^v' + w' (clipped to
  [−k1_max, k1_max]: signed, since the identified branch also carries the loss's
  non-dissipative share, docs/twin.md); without an unloading fit the mirror image
  k1u = k1 is used;
* between them, the pulley sticks: any end tension in the band
  [T_unload(F_c), T_load(F_c)] is consistent with the spring-side tension F_c.

For the compiled force loop these maps are tabulated on a uniform grid of spring-side
tension (:meth:`ControllerModel.branch_table`), interpolated linearly in the kernel
(:func:`nseca.control.kernels.interp_uniform`). SI units: N, m, rad, A.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from nseca.errors import ParameterError
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism, UnloadingFriction
from nseca.mechanism._checks import fields_from_dict

#: Points of the tabulated friction branches (uniform in spring-side tension).
BRANCH_POINTS = 2049
#: The model's numeric fields (:meth:`ControllerModel.to_dict`).
_SCALAR_FIELDS = ("cable_stiffness", "gear_ratio", "wheel_radius", "torque_constant",
                  "inertia", "current_limit", "motor_coulomb", "motor_viscous",
                  "gear_efficiency", "max_motor_speed", "motor_friction_speed",
                  "pulley_damping")

if TYPE_CHECKING:  # the control layer reads a profile's nominal values, nothing more
    from nseca.hardware.profile import HardwareProfile


def _unload_forward(fric: UnloadingFriction | PulleyFriction, t: np.ndarray) -> np.ndarray:
    """F_c = T·(1 + k1u(T)) [N]: spring-side tension on the unloading branch, k1u the fit
    clipped to [−k1_max, k1_max] — signed, unlike the loading branch's Eq. 20: the
    identified branch carries the non-dissipative share of the loss too (a spring rate
    or sensor error of the controller's model, docs/twin.md), which puts the end tension
    above the spring-inferred one on both branches; pure friction would give k1u ≥ 0."""
    t = np.asarray(t, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        k1 = np.clip(np.asarray(fric.k1(t), dtype=float), -fric.k1_max, fric.k1_max)
    return np.where(t > 0, t * (1.0 + np.nan_to_num(k1, nan=0.0)), 0.0)


@dataclass(frozen=True)
class ControllerModel:
    """The controller's model of the actuator.

    Parameters
    ----------
    mechanism:
        the controller's mechanism (Eq. 9–14); its ``k`` may be off the true spring.
    friction:
        the loading-branch friction fit (Eq. 19–20), usually identified on the plant;
        ``None``: no friction compensation (F_c1 = F_c).
    unloading_friction:
        fit of the unloading branch (module docstring) or ``None`` (mirror of ``friction``).
    cable_stiffness:
        nominal cable stiffness k_c [N/m] (cable stretch F/k_c in Eq. 18).
    gear_ratio, wheel_radius, torque_constant, inertia, current_limit:
        nominal k_gear, r [m], k_t [N·m/A], J at the motor shaft [kg·m²], driver limit [A].
    motor_coulomb, motor_viscous, gear_efficiency:
        nominal motor friction [N·m, N·m·s/rad] and reducer efficiency (current feedforward).
    max_motor_speed:
        motor speed the reference shaping may plan with [rad/s] (no-load speed).
    motor_friction_speed:
        speed scale ω_ε of the motor friction's smooth sign z/√(1 + z²), z = ω/ω_ε
        [rad/s] (the profile's ``motor.friction_speed``; used by the current-based
        tension of :mod:`nseca.emulation.end_observer`).
    pulley_damping:
        viscous damping c_p of the moving pulley [N·s/m], identified from sliding ramps
        at two rates (:func:`nseca.identify.damping.fit_pulley_damping`): while the
        pulley slides at ξ̇ the end tension is off its static branch by c_p·|ξ̇|/(cos α
        + cos β) (above the loading branch, below the unloading one); the friction
        branches are then the static ones. 0: none modelled (the branches are what one
        ramp measured, its damping included).
    """

    mechanism: TriangularSpringMechanism
    friction: PulleyFriction | None
    unloading_friction: UnloadingFriction | PulleyFriction | None = None
    cable_stiffness: float = 3.0e4
    gear_ratio: float = 100.0
    wheel_radius: float = 0.003
    torque_constant: float = 0.0215
    inertia: float = 1.4e-7
    current_limit: float = 3.0
    motor_coulomb: float = 1.2e-3
    motor_viscous: float = 1.0e-6
    gear_efficiency: float = 0.73
    max_motor_speed: float = 1100.0
    motor_friction_speed: float = 7.0
    pulley_damping: float = 0.0
    notes: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.mechanism, TriangularSpringMechanism):
            raise ParameterError("mechanism", self.mechanism, "a TriangularSpringMechanism",
                                 owner="ControllerModel")
        if self.friction is not None and not isinstance(self.friction, PulleyFriction):
            raise ParameterError("friction", self.friction, "a PulleyFriction or None",
                                 owner="ControllerModel")
        if self.unloading_friction is not None and not isinstance(
                self.unloading_friction, (PulleyFriction, UnloadingFriction)):
            raise ParameterError("unloading_friction", self.unloading_friction,
                                 "an UnloadingFriction, a PulleyFriction or None",
                                 owner="ControllerModel")
        for name in ("cable_stiffness", "gear_ratio", "wheel_radius", "torque_constant",
                     "inertia", "current_limit", "max_motor_speed", "gear_efficiency",
                     "motor_friction_speed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v > 0):
                raise ParameterError(name, v, "finite and > 0", owner="ControllerModel")
        for name in ("motor_coulomb", "motor_viscous", "pulley_damping"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(name, v, "finite and ≥ 0", owner="ControllerModel")
        if self.gear_efficiency > 1.0:
            raise ParameterError("gear_efficiency", self.gear_efficiency, "in (0, 1]",
                                 owner="ControllerModel")

    # -- construction ----------------------------------------------------------------

    @classmethod
    def from_profile(cls, profile: HardwareProfile, mechanism: TriangularSpringMechanism,
                     friction: PulleyFriction | None = None, *,
                     unloading_friction: PulleyFriction | None = None,
                     spring_rate_error: float = 0.0) -> ControllerModel:
        """Nominal constants from a hardware profile; the controller's spring rate is
        ``(1 + spring_rate_error)·k`` (e.g. 0.05: 5 % too stiff)."""
        if not (math.isfinite(spring_rate_error) and -0.9 < spring_rate_error < 9.0):
            raise ParameterError("spring_rate_error", spring_rate_error, "in (−0.9, 9)",
                                 owner="ControllerModel")
        mech = replace(mechanism, k=mechanism.k * (1.0 + spring_rate_error))
        return cls(mechanism=mech, friction=friction, unloading_friction=unloading_friction,
                   cable_stiffness=profile.cable.stiffness,
                   gear_ratio=profile.reducer.ratio, wheel_radius=profile.wheel.radius,
                   torque_constant=profile.motor.torque_constant,
                   inertia=profile.motor_inertia_total,
                   current_limit=profile.driver.current_limit,
                   motor_coulomb=profile.motor.coulomb_friction,
                   motor_viscous=profile.motor.viscous_friction,
                   gear_efficiency=profile.reducer.efficiency,
                   max_motor_speed=profile.no_load_speed,
                   motor_friction_speed=profile.motor.friction_speed)

    def with_friction(self, friction: PulleyFriction | None,
                      unloading_friction: UnloadingFriction | PulleyFriction | None = None
                      ) -> ControllerModel:
        """The same model with another identified friction."""
        return replace(self, friction=friction, unloading_friction=unloading_friction)

    def scaled_friction(self, factor: float) -> ControllerModel:
        """The friction model scaled: k1 → factor·k1 on both branches (robustness tests)."""
        def sc(f: Any) -> Any:
            return None if f is None else type(f)(f.u * factor, f.v, f.w * factor, f.k1_max)
        return replace(self, friction=sc(self.friction),
                       unloading_friction=sc(self.unloading_friction))

    @property
    def unloading(self) -> UnloadingFriction | PulleyFriction | None:
        """The unloading-branch fit in use (the mirror of the loading fit if none)."""
        return self.unloading_friction if self.unloading_friction is not None else self.friction

    # -- maps (vectorized, N) ----------------------------------------------------------

    @property
    def max_spring_tension(self) -> float:
        """Largest spring-side tension the model handles [N] (its peak tension)."""
        return float(self.mechanism.peak_tension)

    def load_spring_side(self, end_tension: Any) -> np.ndarray:
        """F_c while loading (Eq. 19–20): T·(1 − k1(T))."""
        t = np.asarray(end_tension, dtype=float)
        return t.copy() if self.friction is None else np.asarray(
            self.friction.spring_side_tension(t), dtype=float)

    def unload_spring_side(self, end_tension: Any) -> np.ndarray:
        """F_c while unloading: T·(1 + k1u(T))."""
        t = np.asarray(end_tension, dtype=float)
        if self.unloading is None:
            return t.copy()
        if self.unloading_friction is None:  # the mirror of the loading fit, clipped alike
            return t * (1.0 + np.asarray(self.unloading.effective_k1(t), dtype=float))
        return _unload_forward(self.unloading, t)

    def end_tension_loading(self, spring_tension: Any) -> np.ndarray:
        """Eq. 21: F_c1 from F_c on the loading branch (exact inverse)."""
        f = np.asarray(spring_tension, dtype=float)
        return f.copy() if self.friction is None else np.asarray(
            self.friction.compensate(f), dtype=float)

    def end_tension_unloading(self, spring_tension: Any) -> np.ndarray:
        """F_c1 from F_c on the unloading branch (inverse of T·(1 + k1u(T)))."""
        f = np.asarray(spring_tension, dtype=float)
        if self.unloading is None:
            return f.copy()
        fr = self.unloading
        top = float(np.max(f, initial=1.0)) / (1.0 - fr.k1_max) + 1.0
        tg = np.linspace(0.0, top, 8193)
        if self.unloading_friction is None:  # the mirror of the loading fit, clipped alike
            fwd = tg * (1.0 + np.asarray(fr.effective_k1(tg), dtype=float))
        else:
            fwd = np.maximum.accumulate(_unload_forward(fr, tg))  # monotone for interp
        return np.interp(f, fwd, tg)

    def branch_table(self, n: int = BRANCH_POINTS) -> tuple[float, np.ndarray, np.ndarray]:
        """(F_c_max, T_load(F_c), T_unload(F_c)) on ``n`` uniform points of F_c in
        [0, F_c_max] (the kernel's interpolation tables)."""
        fmax = self.max_spring_tension
        grid = np.linspace(0.0, fmax, n)
        t_load = self.end_tension_loading(grid)
        # the band cannot invert: the unloading edge stays at or below the loading one
        # (two separate fits, one clipped at k1 ≥ 0 and one signed, could cross)
        return fmax, t_load, np.minimum(self.end_tension_unloading(grid), t_load)

    def damping_tension(self, spring_tension: Any, spring_rate: Any) -> np.ndarray:
        """The end tension the pulley damping adds while the spring-side tension changes
        at ``spring_rate`` [N/s] (:attr:`pulley_damping`): c_p·λ(F_c)·Ḟ_c [N], λ the
        mechanism's :meth:`~nseca.mechanism.TriangularSpringMechanism.damping_lever`
        (> 0 loading, < 0 unloading; 0 without damping)."""
        f = np.clip(np.asarray(spring_tension, dtype=float), 0.0, self.max_spring_tension)
        rate = np.asarray(spring_rate, dtype=float)
        if self.pulley_damping <= 0.0:
            return np.zeros(np.broadcast(f, rate).shape)
        mech = self.mechanism
        lever = np.asarray(mech.damping_lever(mech.xi_from_tension(f)), dtype=float)
        return self.pulley_damping * lever * rate

    def extension_for_spring_tension(self, spring_tension: Any) -> np.ndarray:
        """Δl(ξ(F_c)) [m] (Eq. 14 through the inverse of Eq. 13), F_c clipped to the range."""
        f = np.clip(np.asarray(spring_tension, dtype=float), 0.0, self.max_spring_tension)
        return np.asarray(self.mechanism.extension_from_tension(f), dtype=float)

    def holding_current(self, end_tension: Any) -> np.ndarray:
        """i = F·r/(k_gear·k_t) [A] (Eq. 17, 23 statically)."""
        return np.asarray(end_tension, dtype=float) * self.wheel_radius / (
            self.gear_ratio * self.torque_constant)

    def to_dict(self) -> dict[str, Any]:
        """Every field, JSON-ready; :meth:`from_dict` reads it back. The unloading branch
        says its form: ``"unloading_form"`` ``"signed"`` (an :class:`UnloadingFriction`),
        ``"eq20"`` (a :class:`PulleyFriction`) or None."""
        unload = self.unloading_friction
        return {"mechanism": self.mechanism.to_dict(),
                "friction": None if self.friction is None else self.friction.to_dict(),
                "unloading_friction": None if unload is None else unload.to_dict(),
                "unloading_form": (None if unload is None else "signed"
                                   if isinstance(unload, UnloadingFriction) else "eq20"),
                "cable_stiffness": self.cable_stiffness, "gear_ratio": self.gear_ratio,
                "wheel_radius": self.wheel_radius, "torque_constant": self.torque_constant,
                "inertia": self.inertia, "current_limit": self.current_limit,
                "motor_coulomb": self.motor_coulomb, "motor_viscous": self.motor_viscous,
                "gear_efficiency": self.gear_efficiency,
                "max_motor_speed": self.max_motor_speed,
                "motor_friction_speed": self.motor_friction_speed,
                "pulley_damping": self.pulley_damping, "notes": list(self.notes)}

    @classmethod
    def from_dict(cls, d: Any) -> ControllerModel:
        """The model of a :meth:`to_dict` mapping (e.g. a file ``nseca run --model-out``
        wrote: its ``nseca_version`` and ``controller`` are ignored); a missing, unknown or
        wrong field raises
        :class:`~nseca.errors.ParameterError` naming it."""
        f = fields_from_dict("ControllerModel", d,
                             ("mechanism", "friction", "unloading_friction", *_SCALAR_FIELDS),
                             ("unloading_form", "notes", "nseca_version", "controller"))
        f.pop("nseca_version", None)  # a file nseca wrote (--model-out): its mark and
        f.pop("controller", None)  # whose model it is
        for name in _SCALAR_FIELDS:  # required: a default would stand in silently
            v = f[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(name, v, "a number", owner="ControllerModel")
        form = f.pop("unloading_form", None)
        unload = f["unloading_friction"]
        kinds = {"signed": UnloadingFriction, "eq20": PulleyFriction}
        if unload is None and form is not None:
            raise ParameterError("unloading_form", form, "null without an unloading_friction",
                                 owner="ControllerModel")
        if unload is not None:
            if form not in kinds:
                raise ParameterError("unloading_form", form, "'signed' or 'eq20' with an "
                                     "unloading_friction", owner="ControllerModel")
            f["unloading_friction"] = kinds[form].from_dict(unload)
        notes = f.pop("notes", ())
        if not (isinstance(notes, (list, tuple)) and all(isinstance(n, str) for n in notes)):
            raise ParameterError("notes", notes, "a list of strings", owner="ControllerModel")
        fric = f.pop("friction")
        return cls(mechanism=TriangularSpringMechanism.from_dict(f.pop("mechanism")),
                   friction=None if fric is None else PulleyFriction.from_dict(fric),
                   notes=tuple(notes), **f)
