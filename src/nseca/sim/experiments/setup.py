"""The shared "imperfect plant" of the paper's force experiments (issue 5, docs/twin.md).

* **True plant**: the hardware profile (default: the paper-calibrated twin) *drawn*
  within its datasheet tolerances (:meth:`HardwareProfile.drawn
  <nseca.hardware.HardwareProfile.drawn>`, seeded by ``plant_seed``: k_t, R, J, motor
  friction, η, spring rate, cable stiffness, KSF50 gain and zero), the designed
  mechanism with the twin's spring-rate error, β × the paper's friction fit **plus** the
  guide rod's Coulomb friction ``profile.pulley.coulomb_friction`` (0.3 N) that no
  controller models, and the profile's sensors (noise, quantization, KSF50 bow).
* **Controller's model** (:class:`~nseca.control.model.ControllerModel`): the *nominal*
  profile and the design (never the drawn plant's values; ``spring_rate_error`` adds an
  error of its own, default 0), and the friction known **only** through the ``friction``
  experiment's identification on this plant (tension sensor as the reference, as in the
  paper): :meth:`ExperimentSetup.identified_model`. The loading-branch fit is the
  paper's (u, v, w); the ``improved`` controller also uses the unloading-branch fit.
* **Controllers**: ``paper`` — Fig. 7 exactly (Eq. 21 estimate, PID → passive
  displacement, Eq. 18, position loop), no feedforward; ``improved`` — the stick-band
  observer, inverse-mechanism and current feedforward, time-optimal-ish reference shaping,
  retuned gains (:mod:`nseca.control.force`, :mod:`nseca.control.reference`).
SI units.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from functools import cached_property, partial
from typing import Any

import numpy as np

from nseca.actuator import Plant
from nseca.actuator.loads import Load
from nseca.control.force import ForceController, ForceGains
from nseca.control.model import ControllerModel
from nseca.control.reference import build_table, isometric_length_reference, shape_reference
from nseca.control.safety import SafetyLimits
from nseca.errors import FileFormatError, ParameterError
from nseca.hardware import HardwareProfile
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism
from nseca.muscle import Muscle, get_muscle
from nseca.sim.experiments.gains import (
    ACCEL_FRACTION,
    IMPROVED_GAINS,
    PAPER_GAINS,
    SPEED_FRACTION,
)
from nseca.sim.experiments.identification import IDENTIFICATIONS

CONTROLLERS = ("paper", "improved")
#: The paper controller's tracking anti-windup window [m] (ForceGains.tracking_margin):
#: 1 mm of cable, ≈ 6× the position loop's lag at full cable speed (33 mm/s × 5 ms), so
#: it acts only when the motor cannot follow (docs/twin.md).
PAPER_TRACKING_MARGIN = 1.0e-3


#: RigIdentification quantity → ControllerModel field (the improved controller's model).
_RIG_MODEL_FIELDS = {"torque_constant": "torque_constant", "inertia": "inertia",
                     "coulomb_friction": "motor_coulomb", "viscous_friction": "motor_viscous",
                     "efficiency": "gear_efficiency", "cable_stiffness": "cable_stiffness"}
#: The rig quantities (named as the profile's ``motor`` fields) the no-load speed depends on.
_MOTOR_SPEED_FIELDS = ("torque_constant", "coulomb_friction", "viscous_friction")
#: The rig identifications of this process, by setup key (one protocol run per plant).
_RIG_CACHE: dict[str, Any] = {}


def check_controller(name: str) -> str:
    if name not in CONTROLLERS:
        raise ParameterError("controller", name, f"one of {', '.join(CONTROLLERS)}")
    return name


@dataclass(frozen=True)
class ExperimentSetup:
    """Everything an experiment needs (module docstring).

    Parameters
    ----------
    profile:
        the true plant's hardware profile.
    mechanism:
        the true mechanism (the designed one).
    true_friction:
        the true pulley friction fit (default: the paper's).
    spring_rate_error:
        the controller's own relative spring-rate error on top of the nominal design
        (default 0; the true spring's error is the profile's ``path.spring_rate_error``).
    seed:
        base seed of the sensor noise.
    muscle:
        the emulated muscle: a :class:`~nseca.muscle.Muscle` (any Thelen muscle, e.g. of
        a user's ``.osim``) or a built-in name; the passive experiment's reference curve
        and the virtual muscle of the contraction, isometric and quick-release runs.
    osim:
        the model ``muscle`` comes from (a path or a built-in model's name; None: the
        built-in library): where the contraction gets the muscle's activation and fiber
        trajectory (:func:`nseca.activation.profile_for`).
    activation:
        the contraction's activation profile when none is passed to it (an
        :class:`~nseca.activation.ActivationProfile`; None: the muscle's own, from
        :func:`nseca.activation.profile_for` on ``osim``).
    force_scale:
        the design's force scale S (``design.force_scale``; 1: the muscle at full scale):
        the mechanism matches S·F_PE and every experiment emulates the muscle S times as
        strong (the passive reference S·F_PE; the virtual muscle at :meth:`render_scale`).
    plant_seed:
        the draw of the true plant within the profile's tolerances (None: the nominal
        profile itself is the plant — the controller then still gets only nominal
        values, but they are right).
    runner:
        what runs an experiment's controller (:meth:`run`): None, the simulation
        (:func:`nseca.sim.engine.simulate` on the plant), or a callable with its
        signature — :class:`nseca.sim.realtime.DeviceRunner` runs it on a real or
        emulated actuator over the device link (``nseca run``). Not part of :attr:`key`.
    """

    profile: HardwareProfile = field(default_factory=HardwareProfile.default)
    mechanism: TriangularSpringMechanism = field(
        default_factory=TriangularSpringMechanism.paper_group7)
    true_friction: PulleyFriction | None = field(default_factory=PulleyFriction.paper)
    spring_rate_error: float = 0.0
    seed: int = 0
    muscle: str | Muscle = "BIClong"
    osim: str | None = None
    activation: Any = None
    force_scale: float = 1.0
    plant_seed: int | None = 0
    runner: Any = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ParameterError("seed", self.seed, "an integer ≥ 0", owner="ExperimentSetup")
        if not (math.isfinite(self.spring_rate_error) and -0.5 < self.spring_rate_error < 0.5):
            raise ParameterError("spring_rate_error", self.spring_rate_error, "in (−0.5, 0.5)",
                                 owner="ExperimentSetup")
        if self.plant_seed is not None and (
                isinstance(self.plant_seed, bool)
                or not isinstance(self.plant_seed, (int, np.integer)) or self.plant_seed < 0):
            raise ParameterError("plant_seed", self.plant_seed, "an integer ≥ 0 or None",
                                 owner="ExperimentSetup")
        from nseca.design.target import check_force_scale

        check_force_scale(self.force_scale)

    def render_scale(self, protocol_scale: float) -> float:
        """The force scale an experiment renders the muscle at: the design's S, lowered
        (never raised) to ``protocol_scale`` when the experiment's force level needs less
        (the rated 50 N of the contraction and the isometric test, the quick release's
        20 N): ``min(S, protocol_scale)``. Below S the virtual muscle is weaker than its
        passive mechanism, and the experiment's JSON says so (:func:`scale_report`)."""
        return float(min(self.force_scale, protocol_scale))

    @property
    def muscle_model(self) -> Muscle:
        """The emulated muscle as a :class:`~nseca.muscle.Muscle`."""
        return self.muscle if isinstance(self.muscle, Muscle) else get_muscle(self.muscle)

    @property
    def muscle_name(self) -> str:
        return self.muscle.name if isinstance(self.muscle, Muscle) else str(self.muscle)

    @property
    def dt(self) -> float:
        return self.profile.control_period

    @cached_property
    def key(self) -> str:
        """A stable hash of what the plant and the controller's model depend on (not the
        emulated muscle): the key of the identification cache
        (:class:`.identification.IdentificationCache`). Computed once per setup (a
        frozen dataclass: ``replace`` makes a new one)."""
        h = hashlib.sha256()
        h.update(self.profile.to_toml().encode())
        h.update(repr(sorted(self.mechanism.to_dict().items())).encode())
        h.update(repr(None if self.true_friction is None else self.true_friction.to_dict())
                 .encode())
        h.update(repr((self.spring_rate_error, int(self.seed), self.plant_seed)).encode())
        return h.hexdigest()[:16]

    def check(self) -> ExperimentSetup:
        """Raise before any run if this plant cannot be simulated: the spring sensor must
        cover the mechanism's travel. (RK4's step is the plant's own choice: the profile's
        ``mcu.plant_substeps`` is a minimum, raised for a stiff design;
        :func:`nseca.actuator.stepper.plant_timing`.) Returns ``self``."""
        self.plant()
        return self

    @cached_property
    def true_profile(self) -> HardwareProfile:
        """The true plant's profile: the nominal one drawn within its tolerances
        (``plant_seed``), or the nominal one (``plant_seed`` None)."""
        if self.plant_seed is None:
            return self.profile
        return self.profile.drawn(int(self.plant_seed))

    def plant(self, load: Load | None = None) -> Plant:
        """The true (imperfect) plant with ``load`` (default: the cable end fixed at 0)."""
        return Plant(self.true_profile, self.mechanism, self.true_friction, load)

    def run(self, plant: Plant, controller: Any, duration: float, **options: Any) -> Any:
        """Run ``controller`` for ``duration`` s on ``plant`` — simulated, or on the
        device of :attr:`runner` (``options``: those of :func:`~nseca.sim.engine.simulate`:
        ``initial_tension``, ``initial_state``, ``seed``, ``meta``); a RunLog."""
        if self.runner is None:
            from nseca.sim.engine import simulate

            return simulate(plant, controller, duration, **options)
        return self.runner(plant, controller, duration, **options)

    def bound_inputs(self) -> tuple[HardwareProfile, TriangularSpringMechanism,
                                    PulleyFriction | None, float]:
        """(profile, mechanism, pulley friction, guide-rod friction [N]) of the true plant:
        what its physical bounds (:mod:`nseca.actuator.limits`) are computed from."""
        p = self.plant()
        return p.profile, p.mechanism, p.friction, p.profile.pulley.coulomb_friction

    @property
    def paper_gains(self) -> ForceGains:
        """The ``paper`` configuration's gains: :data:`PAPER_GAINS` with the force PI of
        the profile's ``paper_controller`` (the paper rig's calibrated tuning)."""
        pc = self.profile.paper_controller
        return PAPER_GAINS.replace(kp=pc.kp, ki=pc.ki, tracking_margin=PAPER_TRACKING_MARGIN)

    def nominal_model(self) -> ControllerModel:
        """The controller's model before identification: k off, no friction."""
        return ControllerModel.from_profile(self.profile, self.mechanism, None,
                                            spring_rate_error=self.spring_rate_error)

    def identified_model(self, controller: str = "paper") -> ControllerModel:
        """The controller's model with what was identified on this plant, computed once
        per setup (:data:`~nseca.sim.experiments.identification.IDENTIFICATIONS`): the
        staircase loading fit for ``paper`` (the paper's nominal motor), both sliding
        branches and the rig's motor and cable constants for ``improved``
        (:meth:`rig_identification`: k_t, J, motor friction, η, k_c; nominal where the
        rig's logs cannot identify one)."""
        check_controller(controller)
        twin = self.twin()
        ident = (IDENTIFICATIONS.get(twin) if controller == "paper"
                 else IDENTIFICATIONS.sliding(twin))
        return self.model_for(controller, ident)

    def twin(self) -> ExperimentSetup:
        """This setup without its runner: its runs simulated on its plant. The cached
        identifications (:meth:`identified_model`, :meth:`rig_identification`) run on it,
        so a device runner never fills the twin's cache; :meth:`identify_model` is the
        identification through the runner."""
        return self if self.runner is None else replace(self, runner=None)

    def identify_model(self, controller: str = "paper", repeats: int | None = None
                       ) -> ControllerModel:
        """The ``controller``'s model identified anew through :meth:`run` — on the device
        of :attr:`runner` when it has one (nothing cached: a rig's next identification
        may differ): for ``paper`` the friction staircase (``repeats``, default the
        protocol's) and the sliding ramps, for ``improved`` the sliding ramps and the
        ``identify-rig`` phases its constants come from
        (:data:`~nseca.sim.experiments.identify_rig.MODEL_PHASES`). Every run is at the
        fixed cable end; a device runner preloads the rig between them when it can
        (:class:`~nseca.sim.realtime.DeviceRunner` ``preload``)."""
        from nseca.sim.experiments import identification as idm

        check_controller(controller)
        if controller == "paper":
            ident = idm.identify(self, idm.REPEATS if repeats is None else repeats)
            return self.model_for(controller, ident)
        from nseca.sim.experiments.identify_rig import MODEL_PHASES, run_identify_rig

        ident = idm.identify_sliding(self)
        rig = run_identify_rig(self, phases=MODEL_PHASES).identification
        return self.model_for(controller, ident, rig=rig)

    def model_for(self, controller: str, ident: Any, rig: Any = None) -> ControllerModel:
        """The ``controller``'s model from a friction identification ``ident`` of this
        plant (:class:`~nseca.sim.experiments.identification.Identification`, e.g. one
        with other repeats, or for ``improved`` its
        :class:`~nseca.sim.experiments.identification.SlidingIdentification`) and, for
        ``improved``, a rig identification ``rig`` (default :meth:`rig_identification`)
        — what :meth:`identified_model` builds from the cached ones."""
        check_controller(controller)
        model = self.nominal_model().with_friction(*ident.model_friction(controller))
        if controller == "paper":
            return model
        rig = (self.rig_identification() if rig is None else rig).values()
        changes = {field_: rig[name] for name, field_ in _RIG_MODEL_FIELDS.items()
                   if math.isfinite(rig.get(name, math.nan)) and rig[name] > 0}
        # the no-load speed the reference shaping plans with follows the identified
        # motor: ω₀ = (V − R·τ_c/k_t)/(k_t + R·b/k_t) (R nominal); a plan at the nominal
        # k_t's speed asks a motor with a higher k_t for more than its voltage allows
        motor = {f"motor.{k}": changes[_RIG_MODEL_FIELDS[k]] for k in _MOTOR_SPEED_FIELDS
                 if _RIG_MODEL_FIELDS[k] in changes}
        if motor:
            changes["max_motor_speed"] = self.profile.replace(**motor).no_load_speed
        changes["pulley_damping"] = ident.pulley_damping
        return replace(model, **changes, notes=(*model.notes, "motor and cable constants "
                       f"identified on the rig: {', '.join(sorted(changes)) or 'none'}"))

    def rig_identification(self) -> Any:
        """The ``identify-rig`` protocol's identification of the controller's model
        constants on this setup's plant (:class:`~nseca.identify.rig.RigIdentification`
        of the phases they come from,
        :data:`~nseca.sim.experiments.identify_rig.MODEL_PHASES`: the pulley-loss split
        is left out), computed once per setup."""
        key = self.key
        if key not in _RIG_CACHE:
            from nseca.sim.experiments.identify_rig import MODEL_PHASES, run_identify_rig

            _RIG_CACHE[key] = run_identify_rig(self.twin(),
                                               phases=MODEL_PHASES).identification
        return _RIG_CACHE[key]

    def forget_identifications(self) -> None:
        """Drop this setup's cached friction and rig identifications (the next use
        identifies again, to the same numbers: the runs are seeded)."""
        IDENTIFICATIONS.discard(self.key)
        _RIG_CACHE.pop(self.key, None)

    def safety(self, **changes: Any) -> SafetyLimits:
        return SafetyLimits.for_profile(self.profile, self.mechanism, **changes)

    def controller(self, config: str, force: np.ndarray, dl_mt_ref: np.ndarray | None = None,
                   *, model: ControllerModel | None = None, gains: ForceGains | None = None,
                   safety: SafetyLimits | None = None, shape: bool | None = None
                   ) -> ForceController:
        """The ``paper`` or ``improved`` force controller for a per-tick tension command
        ``force`` [N] (fixed end: Δl_mt,ref = 0 unless given)."""
        check_controller(config)
        model = self.identified_model(config) if model is None else model
        f = np.asarray(force, dtype=float)
        x = isometric_length_reference(f.size) if dl_mt_ref is None else np.asarray(dl_mt_ref)
        improved = config == "improved"
        if improved and (shape is None or shape):
            f = shape_reference(model, f, self.dt, speed_fraction=SPEED_FRACTION,
                                accel_fraction=ACCEL_FRACTION)
        table = build_table(model, f, x, self.dt, feedforward=improved)
        g = gains if gains is not None else (IMPROVED_GAINS if improved else self.paper_gains)
        replan = (partial(build_table, model, f, x, self.dt, feedforward=True) if improved
                  else None)
        return ForceController(model, table, g, dt=self.dt, observer=improved,
                               safety=self.safety() if safety is None else safety,
                               name=config, replan=replan)

    def to_dict(self) -> dict[str, Any]:
        return {"profile": self.profile.to_dict(), "mechanism": self.mechanism.to_dict(),
                "true_friction": (None if self.true_friction is None
                                  else self.true_friction.to_dict()),
                "guide_rod_coulomb_n": self.profile.pulley.coulomb_friction,
                "spring_rate_error": self.spring_rate_error, "seed": int(self.seed),
                "muscle": self.muscle_name, "osim": self.osim,
                "force_scale": self.force_scale, "plant_seed": self.plant_seed,
                "true_profile": self.true_profile.to_dict()}


def load_setup(profile: str | None = None, design: str | None = None, seed: int = 0,
               spring_rate_error: float = 0.0, osim: str | None = None) -> ExperimentSetup:
    """An :class:`ExperimentSetup` from optional profile (TOML) and design files, checked
    (:meth:`ExperimentSetup.check`) before it is returned: a design the profile's spring
    sensor cannot read is a :class:`~nseca.errors.FileFormatError` naming the file and the
    field to change. The emulated muscle is the design's (``design.muscle``), read from the
    model ``osim`` when given (a user's ``.osim`` muscle), else from the built-in library."""
    prof = HardwareProfile.resolve(profile)
    name, scale = "BIClong", 1.0
    if design is None:
        mech = TriangularSpringMechanism.paper_group7()
    else:
        from nseca.design import load_design

        d = load_design(design)
        mech, name, scale = d.mechanism, d.muscle, d.force_scale
    muscle: str | Muscle = name
    if osim is not None:
        from nseca.muscle import find_muscle

        muscle = find_muscle(name, osim)
    setup = ExperimentSetup(profile=prof, mechanism=mech, seed=seed,
                            spring_rate_error=spring_rate_error, muscle=muscle,
                            osim=None if osim is None else str(osim), force_scale=scale)
    try:
        return setup.check()
    except ParameterError as exc:
        src_profile = profile if profile is not None else "the default hardware profile"
        if exc.field == "spring_sensor.stroke":
            sensor = prof.spring_sensor
            where = design if design is not None else src_profile
            raise FileFormatError(
                where, "mechanism.b" if design is not None else "spring_sensor.stroke",
                f"b = {mech.b:g} m plus the sensor offset {sensor.offset:g} m exceeds the "
                f"spring sensor's stroke spring_sensor.stroke = {sensor.stroke:g} m of "
                f"{src_profile}: the sensor must cover the spring's travel (use a design "
                "with a smaller b, or a profile sized for the design: nseca design ... "
                "--profile-out FILE)") from None
        raise


def scale_report(setup: ExperimentSetup, rendered: float) -> dict[str, Any]:
    """What an experiment's JSON says about its scale: the design's S, the scale rendered,
    and whether the virtual muscle and the passive mechanism agree (rendered = S)."""
    return {"design_force_scale": float(setup.force_scale),
            "scale_agrees_with_mechanism": bool(math.isclose(rendered, setup.force_scale,
                                                             rel_tol=1e-12))}


def command_series(duration: float, dt: float, t_step: float, f0: float, f1: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(t, F) per tick: ``f0`` before ``t_step``, ``f1`` from it on."""
    n = round(duration / dt) + 1
    t = np.arange(n) * dt
    return t, np.where(t >= t_step - 1e-12, f1, f0)
