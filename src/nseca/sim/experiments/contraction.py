"""Experiment ``contraction`` (paper §5.4, Fig. 14–15): the actuator as a virtual muscle.

An activation profile (default: the setup's muscle, elbow 0° → 90° → 0° in 4 s, OpenSim
Static Optimization — :func:`nseca.activation.profile_for`: built in for the six arm26
muscles, computed with OpenSim for a muscle of a user's ``.osim``; or a user's CSV/.sto) drives the
:class:`~nseca.emulation.VirtualMuscleController` on the imperfect plant of the force
experiments (:class:`~nseca.sim.experiments.setup.ExperimentSetup`) — the setup's muscle
rendered on the setup's mechanism (its own design in ``nseca reproduce``). The load side
follows the muscle's length trajectory: a :class:`~nseca.actuator.PrescribedEnd` with
x(t) the fiber length projected on a rigid tendon (l_fiber(t) − l_opt without pennation,
:mod:`nseca.muscle.actuator_map`).

Choices, each reported in the JSON:

* ``force_scale`` (default: the design's S, :attr:`ExperimentSetup.force_scale`, lowered to
  50 N / the profile's peak Hill force when that is less —
  :meth:`ExperimentSetup.render_scale`; a muscle stronger than the rated force is rendered
  weaker than its passive mechanism, and the JSON's ``scale_agrees_with_mechanism`` says
  so; a force-scaled design, ``nseca design --force-scale``, raises S): the
  actuator was designed for a 50 N maximum output (paper §3.3, :data:`RATED_FORCE`), and
  every design nseca makes can render it within its safety limit
  (:meth:`nseca.design.DesignBounds.for_hardware`). BIClong's total fiber force along the
  default contraction is 82–144 N, which would put the spring 1 mm from its stop, beyond
  the safety limit, where the pulley friction band is ± 22 % (paper fit extrapolated). A
  muscle is never rendered stronger than its design's S (it was, up to 50 N, before issue
  17): BICshort at S = 1 peaks at 19.6 N; to use more of the actuator's range, design it
  at a larger S (``nseca design BICshort --force-scale auto``).
* ``time_scale`` σ (default: the smallest that the motor can follow,
  :func:`nseca.emulation.feasibility.required_time_scale`, and at which the rendered force
  changes at most at :data:`~nseca.emulation.feasibility.TRACKING_FORCE_RATE` = 25 N/s):
  BIClong's fiber shortens at up to 55 mm/s, the default motor reels at most 33 mm/s; the
  motion is played σ times slower with a σ times slower muscle (same normalized
  velocities, same forces).
* ``length_source``: ``"sensors"`` (default: the virtual muscle of issue 6, which renders
  the force "from its measured length and velocity" — the controller is told nothing
  about the motion) or ``"reference"`` (the paper's Fig. 7a and §5.1: "the force command
  is given first, and then the cable displacement command is determined" — the
  controller is given the planned length trajectory as Δl_mt,ref).
  From the sensors, ``improved`` estimates the end with the current-based end observer
  (:mod:`nseca.emulation.end_observer`: a disturbance observer on the motor current
  fused with the end motion in a Kalman filter, and the force observer's stuck estimate
  pulled towards the tension it implies); ``paper`` takes Eq. 18 on the encoder and the
  KSF50 (:mod:`nseca.emulation.estimator`), as the paper's Fig. 7 has no such observer.
  Why sensors is the default: with the end observer the improved render from the
  sensors alone meets the issue's ≤ 1 N (0.64–0.68 N on seeds 0–3, against 0.48–0.67 N
  told the trajectory and 5.8–6.2 N with Eq. 18 alone), so the default is the mode the
  issue asks for. Its limit: the current path relies on the nominal motor model (motor
  Coulomb friction, k_t, η right to ≈ 2 %: τ_c 10 % off gives ≈ 3.6 N; see the end
  observer's docstring). ``end_observer=False`` gives the Eq. 18-only render.

**Reference force** (what RMSE compares to): the Hill model at the actuator's TRUE length
and velocity (the rig's end position and velocity, RunLog ``x_end``/``v_end``) and the
profile's activation at that instant, total F_CE + F_PE, times ``force_scale``:
F_ref = s_F·(a·f_l·f_v·F0 + f_PE·F0) — force–velocity included, at the force scale s_F
(``force_scale``) and with the motion played σ (``time_scale``) times slower than the
profile. **Measured force**: the tension sensor (BSLS-1), as the paper measured; not in
the loop. Metrics over the profile (after a ``preroll`` hold of the first sample that lets
the friction state settle): ``rmse_n``, ``max_error_n``, and the same against the true
cable tension; beside them ``reference_force_velocity_rms_n``, the RMS of the reference's
force–velocity part (F_ref minus the same at v = 0), and ``rmse_vs_isometric_reference_n``,
the tension sensor against that v = 0 reference.

**Not like-for-like with the paper's 3.3483 N** (§5.4), so no ratio to it is reported: the
paper rendered BIClong at its own (unstated) force scale over the 4 s motion played at
full speed, and left force–velocity out ("the output force velocity characteristics of
muscle have not been studied"); nseca's default renders it at s_F ≈ 0.35 (50 N peak), the
motion ≈ 2.5× slower (the motor's cable speed), force–velocity included. The result's
``reference`` says which reference each RMSE has (:data:`PAPER_REFERENCE`, the paper's).
"""

from __future__ import annotations

import math
import os
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nseca.activation import ActivationProfile, load_profile, profile_for
from nseca.actuator import PrescribedEnd
from nseca.control.force import fault_summary
from nseca.control.model import ControllerModel
from nseca.emulation import EstimatorSettings, VirtualMuscle, VirtualMuscleController
from nseca.emulation.end_observer import EndObserverSettings
from nseca.emulation.feasibility import (
    TRACKING_FORCE_RATE,
    check_trajectory,
    required_time_scale,
)
from nseca.errors import DomainError, FileFormatError, ParameterError
from nseca.hardware.limits import RATED_FORCE
from nseca.muscle.actuator_map import cos_pennation
from nseca.sim.experiments.gains import VIRTUAL_MUSCLE_GAINS
from nseca.sim.experiments.setup import (
    PAPER_GAINS,
    ExperimentSetup,
    check_controller,
    scale_report,
)
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row, Variant
from nseca.sim.runlog import RunLog

PAPER = {"rmse_n": 3.3483}
#: What the paper's 3.3483 N was measured against (§5.4), as far as the paper says.
PAPER_REFERENCE = {
    "force_velocity": False,
    "force_scale": None,  # not stated: the actuator is rated 50 N (§3.3)
    "motion_duration_s": 4.0,  # elbow 0° → 90° → 0° in 4 s, at full speed
    "note": "§5.4: Hill model at the measured length with the OpenSim activation; "
            "\"the output force velocity characteristics of muscle have not been studied\""}
PREROLL = 1.0
LENGTH_SOURCES = ("reference", "sensors")


def resolve_profile(activation: Any, muscle: str | None = None,
                    osim: str | None = None) -> ActivationProfile:
    """``None`` → the profile of ``muscle`` (default BIClong) in the model ``osim``
    (:func:`nseca.activation.profile_for`, kept for the process: Static Optimization of a
    user's model takes seconds); a path → :func:`load_profile` (an OpenSim ``.sto`` with
    several muscles: the column of ``muscle``); a profile as is."""
    if activation is None:
        return _muscle_profile(muscle or "BIClong", osim)
    if isinstance(activation, ActivationProfile):
        return activation
    if isinstance(activation, (str, os.PathLike)):
        p = Path(activation)
        if p.suffix.lower() in (".sto", ".mot"):
            try:
                return load_profile(p)
            except FileFormatError as exc:
                if muscle is None or "several columns" not in str(exc):
                    raise
                return load_profile(p, muscle=muscle)
        return load_profile(p)
    raise ParameterError("activation", activation,
                         "None, a CSV/.sto path or an ActivationProfile")


def emulation_controller(setup: ExperimentSetup, config: str, muscle: VirtualMuscle,
                         activation: np.ndarray, *, model: ControllerModel | None = None,
                         end_position: np.ndarray | None = None,
                         estimator: EstimatorSettings | None = None,
                         force_limit: float | None = None,
                         end_observer: EndObserverSettings | None = None
                         ) -> VirtualMuscleController:
    """The ``paper`` or ``improved`` virtual-muscle controller on ``setup``: the identified
    model of that configuration, its gains; ``improved`` adds the stick-band observer and
    the online feedforward."""
    check_controller(config)
    model = setup.identified_model(config) if model is None else model
    imp = config == "improved"
    safety = setup.safety() if force_limit is None else setup.safety(max_tension=force_limit)
    return VirtualMuscleController(
        muscle, activation, model=model, gains=VIRTUAL_MUSCLE_GAINS if imp else PAPER_GAINS,
        dt=setup.dt, observer=imp, feedforward=imp, safety=safety, estimator=estimator,
        end_position=end_position, end_observer=end_observer, name=config)


def _muscle_profile(muscle: str, osim: str | None) -> ActivationProfile:
    """:func:`profile_for` of ``muscle`` in ``osim``, computed once per (muscle, model
    file and its modification time)."""
    key = (muscle, None if osim is None else str(osim), _mtime(osim))
    if key not in _PROFILES:
        _PROFILES[key] = profile_for(muscle, osim)
    return _PROFILES[key]


def _mtime(osim: str | None) -> float | None:
    try:
        return None if osim is None else os.stat(osim).st_mtime
    except OSError:  # a built-in model's name
        return None


_PROFILES: dict[tuple, ActivationProfile] = {}


def default_force_scale(muscle: VirtualMuscle, x: np.ndarray, v: np.ndarray,
                        a: np.ndarray) -> float:
    """The protocol's scale: RATED_FORCE / the peak rendered force at scale 1, within the
    virtual muscle's (0, 1000] (1000 when the profile renders no force); the run renders
    the muscle at ``min(S, this)`` (:meth:`ExperimentSetup.render_scale`)."""
    peak = float(np.max(muscle.forces(x, v, a).total))
    return min(1e3, RATED_FORCE / peak) if peak > 0 else 1e3


@dataclass(frozen=True)
class ContractionResult:
    """Result of the ``contraction`` experiment (module docstring)."""

    controller: str
    metrics: dict[str, float]
    muscle: dict[str, Any]
    length_source: str
    feasibility: dict[str, Any]
    profile: dict[str, Any]
    preroll_s: float
    t: np.ndarray = field(repr=False)
    length_m: np.ndarray = field(repr=False)
    activation: np.ndarray = field(repr=False)
    measured_n: np.ndarray = field(repr=False)
    hill_active_n: np.ndarray = field(repr=False)
    hill_passive_n: np.ndarray = field(repr=False)
    hill_total_n: np.ndarray = field(repr=False)
    log: RunLog = field(repr=False)
    fault: dict[str, Any] = field(default_factory=dict)
    wall_time_s: float = math.nan
    end_observer: dict[str, Any] | None = None
    mechanism: dict[str, float] = field(default_factory=dict)
    #: the fiber length the actuator's true length stands for [m] (the mapping's inverse)
    fiber_length_m: np.ndarray | None = field(default=None, repr=False)

    @property
    def logs(self) -> tuple[RunLog, ...]:
        return (self.log,)

    @property
    def reference(self) -> dict[str, Any]:
        """What ``rmse_n`` and ``max_error_n`` are measured against (module docstring)."""
        m = self.metrics
        return {
            "definition": "s_F·(a·f_l·f_v + f_PE)·F0 of the Hill model at the actuator's "
                          "true length and velocity (rig) and the profile's activation",
            "force_velocity": True, "force_scale": m["force_scale"],
            "peak_n": m["peak_reference_n"], "time_scale": m["time_scale"],
            "motion_duration_s": m["time_scale"] * self.profile["duration_s"],
            "profile_duration_s": self.profile["duration_s"],
            "isometric_reference": "rmse_vs_isometric_reference_n: the same at v = 0 "
                                   "(force–velocity left out)"}

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": "contraction", "controller": self.controller, **self.metrics,
                "mechanism": self.mechanism,
                "paper": PAPER, "paper_reference": PAPER_REFERENCE,
                "like_for_like_with_paper": False,
                "muscle": self.muscle, "length_source": self.length_source,
                "end_observer": self.end_observer,
                "feasibility": self.feasibility, "profile": self.profile,
                "preroll_s": self.preroll_s, "fault": self.fault,
                "wall_time_s": self.wall_time_s,
                "reference": self.reference,
                "metric_source": "tension sensor (BSLS-1), not in the loop"}


@dataclass(frozen=True)
class ContractionPlan:
    """What a contraction run plays (:func:`plan_contraction`): the virtual muscle at its
    force and time scales, its activation and the cable end's motion on the control grid
    ``t`` (a preroll hold, then the profile played ``time_scale`` times slower), and the
    static start (the rendered force and end position at t = 0). The same plan drives the
    simulated run and an emulated rig (``nseca emulate --motion contraction``)."""

    profile: ActivationProfile
    muscle: VirtualMuscle
    activation: np.ndarray = field(repr=False)
    t: np.ndarray = field(repr=False)
    load: PrescribedEnd = field(repr=False)
    force_scale: float
    time_scale: float
    duration: float
    initial_tension: float
    initial_end: float
    feasibility: dict[str, Any] = field(repr=False)


def plan_contraction(setup: ExperimentSetup, activation: Any = None, *,
                     force_scale: float | None = None, time_scale: float | None = None,
                     preroll: float = PREROLL) -> ContractionPlan:
    """The contraction's motion and muscle on ``setup`` (module docstring: the default
    force scale, the smallest time scale the motor follows), every input checked
    (:class:`~nseca.errors.DomainError` for a profile or motion the rig cannot play)."""
    if not (isinstance(preroll, (int, float)) and math.isfinite(preroll) and 0 <= preroll <= 10):
        raise ParameterError("preroll", preroll, "in [0, 10] s")
    prof = resolve_profile(setup.activation if activation is None else activation,
                           setup.muscle_name, setup.osim)
    if prof.fiber_length is None:
        raise DomainError(f"activation profile for {prof.muscle} has no fiber_length "
                          "column: the contraction needs the muscle's length trajectory")
    muscle = setup.muscle_model
    if prof.muscle != muscle.name:
        warnings.warn(f"the activation profile is {prof.muscle}'s; it drives the virtual "
                      f"{muscle.name} (the setup's muscle)", stacklevel=2)
    base = VirtualMuscle(muscle)
    tp = prof.time - prof.time[0]
    xp = base.extension(prof.fiber_length)
    # the actuator's velocity: the fiber's over cos φ (the projection, actuator_map)
    vp = (np.gradient(xp, tp) if prof.fiber_velocity is None else prof.fiber_velocity
          / cos_pennation(muscle.params, prof.fiber_length))
    ap = prof.activation
    s_f = (setup.render_scale(default_force_scale(base, xp, vp, ap)) if force_scale is None
           else force_scale)
    safety = setup.safety()
    f_lim = safety.max_tension
    f_prof = np.asarray(VirtualMuscle(muscle, force_scale=s_f).forces(xp, vp, ap).total)
    if time_scale is None:
        sigma = required_time_scale(setup.profile, setup.mechanism, tp, xp, f_prof,
                                    max_force_rate=TRACKING_FORCE_RATE)
    else:
        sigma = time_scale
    vm = VirtualMuscle(muscle, force_scale=s_f, time_scale=sigma)
    feas = check_trajectory(setup.profile, setup.mechanism, tp * vm.time_scale, xp, f_prof,
                            force_limit=f_lim, what=f"{prof.muscle} fiber-length trajectory")
    dt = setup.dt
    duration = preroll + sigma * float(tp[-1])
    n = round(duration / dt) + 1
    tk = np.arange(n) * dt
    tau = np.clip((tk - preroll) / sigma, 0.0, tp[-1])
    act = np.interp(tau, tp, ap)
    ts = np.concatenate([[0.0], preroll + sigma * tp]) if preroll > 0 else sigma * tp
    ts[-1] = max(ts[-1], tk[-1])  # (preroll + σ·t may round below the last tick)
    xs = np.concatenate([[xp[0]], xp]) if preroll > 0 else xp
    load = PrescribedEnd((ts, xs))
    return ContractionPlan(
        profile=prof, muscle=vm, activation=act, t=tk, load=load, force_scale=float(s_f),
        time_scale=float(sigma), duration=float(duration),
        initial_tension=float(vm.forces(xp[0], 0.0, act[0]).total),
        initial_end=float(xp[0]), feasibility=feas.to_dict())


def run_contraction(setup: ExperimentSetup | None = None, controller: str = "paper",
                    activation: Any = None, *, force_scale: float | None = None,
                    time_scale: float | None = None, length_source: str = "sensors",
                    preroll: float = PREROLL, model: ControllerModel | None = None,
                    estimator: EstimatorSettings | None = None, seed: int | None = None,
                    end_observer: EndObserverSettings | bool | None = None
                    ) -> ContractionResult:
    """The ``contraction`` experiment (module docstring). Every input is checked before
    the run: the profile (columns, activation in [0, 1]), its fiber-length trajectory
    against the rig travel, the stroke, the force limit and the motor's speed
    (:class:`~nseca.errors.DomainError`). ``end_observer`` (sensors mode only): settings
    of the current-based end observer; ``None``: the default settings for ``improved``,
    none for ``paper``; ``False``: none (Eq. 18 on encoder and KSF50 only); ``True``: the
    default settings for either controller."""
    setup = ExperimentSetup() if setup is None else setup
    check_controller(controller)
    if length_source not in LENGTH_SOURCES:
        raise ParameterError("length_source", length_source, f"one of {LENGTH_SOURCES}")
    if isinstance(end_observer, bool):
        observer = EndObserverSettings() if end_observer else None
    elif end_observer is None:
        observer = EndObserverSettings() if controller == "improved" else None
    elif isinstance(end_observer, EndObserverSettings):
        observer = end_observer
    else:
        raise ParameterError("end_observer", end_observer,
                             "None, True, False or an EndObserverSettings")
    if length_source == "reference":
        observer = None
    plan = plan_contraction(setup, activation, force_scale=force_scale,
                            time_scale=time_scale, preroll=preroll)
    prof, vm, act, tk, load = plan.profile, plan.muscle, plan.activation, plan.t, plan.load
    s_f, sigma, duration = plan.force_scale, plan.time_scale, plan.duration
    x_known = load.sample(tk)[:, 0] if length_source == "reference" else None
    ctl = emulation_controller(setup, controller, vm, act, model=model, end_position=x_known,
                               estimator=estimator, end_observer=observer)
    plant = setup.plant(load)
    y0 = plant.initial_state(plan.initial_tension, end_position=plan.initial_end)
    w0 = time.perf_counter()
    log = setup.run(plant, ctl, duration, initial_state=y0,
                    seed=int(setup.seed if seed is None else seed),
                    meta={"experiment": "contraction", "config": controller,
                          "length_source": length_source})
    wall = time.perf_counter() - w0
    x_true = np.asarray(log["x_end"])
    v_true = np.asarray(log["v_end"])
    hill = vm.forces(x_true, v_true, act)
    iso = np.asarray(vm.isometric_force(x_true, act))
    meas = np.asarray(log["meas_tension"])
    sel = tk >= preroll - 1e-12
    e = meas[sel] - hill.total[sel]
    e_iso = meas[sel] - iso[sel]
    et = np.asarray(log["tension"])[sel] - hill.total[sel]
    ee = np.asarray(log["ctrl_force_est"])[sel] - np.asarray(log["tension"])[sel]
    metrics = {"rmse_n": float(np.sqrt(np.nanmean(e**2))),
               "max_error_n": float(np.nanmax(np.abs(e))),
               "rmse_true_tension_n": float(np.sqrt(np.mean(et**2))),
               "estimate_rmse_n": float(np.sqrt(np.nanmean(ee**2))),
               "length_estimate_rmse_m": float(np.sqrt(np.nanmean(
                   (np.asarray(log["ctrl_length_est"]) - x_true)[sel] ** 2))),
               "velocity_estimate_rmse_m_s": float(np.sqrt(np.nanmean(
                   (np.asarray(log["ctrl_velocity_est"]) - v_true)[sel] ** 2))),
               "peak_reference_n": float(np.max(hill.total[sel])),
               "reference_force_velocity_rms_n": float(np.sqrt(np.mean(
                   (hill.total[sel] - iso[sel]) ** 2))),
               "rmse_vs_isometric_reference_n": float(np.sqrt(np.nanmean(e_iso**2))),
               "force_scale": float(s_f), "time_scale": float(sigma)}
    summary = prof.summary()
    return ContractionResult(
        controller=controller, metrics=metrics,
        muscle={**vm.to_dict(), **scale_report(setup, s_f)},
        length_source=length_source, feasibility=plan.feasibility,
        end_observer=None if observer is None else observer.to_dict(),
        profile={k: summary[k] for k in ("muscle", "coordinate_name", "source", "n_samples",
                                         "duration_s", "activation_peak", "activation_min")},
        preroll_s=float(preroll), t=tk[sel] - preroll, length_m=x_true[sel],
        activation=act[sel], measured_n=meas[sel], hill_active_n=hill.active[sel],
        hill_passive_n=hill.passive[sel], hill_total_n=hill.total[sel], log=log,
        fault=fault_summary(log), wall_time_s=wall, mechanism=setup.mechanism.to_dict(),
        fiber_length_m=np.asarray(vm.fiber_length(x_true[sel])))


#: The controller-model error of the ``improved_motor_coulomb`` variant: the end observer's
#: motor Coulomb friction this much too high (the plant unchanged).
MOTOR_COULOMB_ERROR = 0.10


def _motor_coulomb_off(setup: ExperimentSetup) -> ContractionResult:
    """The improved render with the model's motor Coulomb friction off by
    :data:`MOTOR_COULOMB_ERROR`: how much the end observer relies on the motor model."""
    from dataclasses import replace

    model = setup.identified_model("improved")
    off = replace(model, motor_coulomb=(1.0 + MOTOR_COULOMB_ERROR) * model.motor_coulomb)
    return run_contraction(setup, "improved", model=off)


def _notes(runs):
    d = runs.get("improved")
    if d is None:
        return []
    s_f, sigma = d["force_scale"], d["time_scale"]
    name, mech = d["muscle"]["muscle"], d["mechanism"]
    speed = (f"the motion played {sigma:.3g}× slower: the motor's cable speed cannot follow "
             f"the {d['profile']['duration_s']:.3g} s motion, and the muscle's v_max is scaled "
             "alike, so the forces are unchanged" if sigma > 1.0 + 1e-9 else
             "the motion played at its own speed (the motor's cable speed follows it)")
    notes = [
        f"{name} on its mechanism (k = {mech['k']:g} N/m, a = {mech['a']:g} m, "
        f"b = {mech['b']:g} m, c = {mech['c']:g} m): force scaled by {s_f:.3g} so its peak "
        f"Hill force in the motion ({d['peak_reference_n'] / s_f:.3g} N) renders at the "
        f"actuator's {RATED_FORCE:g} N rated force; {speed}."]
    told, eq18 = runs.get("improved_reference_length"), runs.get("improved_eq18_only")
    off = runs.get("improved_motor_coulomb")
    if told is not None and eq18 is not None and off is not None:
        notes.append(
            "The virtual muscle renders the Hill force at its measured length and velocity: "
            "length by Eq. 18 from encoder and spring sensor, with an end observer that reads "
            "the tension from the motor current (Eq. 17, 23) while the pulley sticks. Told the "
            f"planned length instead (the paper's Fig. 7a): {told['rmse_n']:.3g} N; Eq. 18 "
            f"alone: {eq18['rmse_n']:.3g} N. The observer needs the motor's constants to "
            "about 2 % (the end observer's sensitivity study); with its Coulomb friction "
            f"{100 * MOTOR_COULOMB_ERROR:g} % high it gives {off['rmse_n']:.3g} N.")
    ref = d["reference"]
    notes.append(
        f"Reference force: {ref['definition']} (force–velocity included; force scale "
        f"{ref['force_scale']:.3g}, the {ref['profile_duration_s']:.3g} s motion played in "
        f"{ref['motion_duration_s']:.3g} s); measured by the {d['metric_source']}. Its "
        f"force–velocity part is {d['reference_force_velocity_rms_n']:.3g} N RMS; against "
        f"the reference without it (v = 0) the improved render is "
        f"{d['rmse_vs_isometric_reference_n']:.3g} N.")
    notes.append(
        f"The paper's {PAPER['rmse_n']:g} N (§5.4) is not like-for-like, so no ratio to it "
        "is given: the paper's reference left force–velocity out, its force scale is not "
        f"stated and its motion took {PAPER_REFERENCE['motion_duration_s']:g} s at full "
        f"speed (here {ref['motion_duration_s']:.3g} s, at {ref['force_scale']:.3g}·F0).")
    return notes


EXPERIMENT = Experiment(
    name="contraction",
    title="Active contraction: OpenSim activation in, muscle-like force out",
    runner=run_contraction, result=ContractionResult, virtual_muscle=True, activation=True,
    paper=PaperRef(
        "§5.4", figure="Fig. 14–15",
        summary=(
            "OpenSim gave the biceps' activation for the elbow moving 0° → 90° → 0° in "
            "4 s (Fig. 14); the Hill model turned it into the force command, and the "
            "rig's measured force–displacement points matched the Hill resultant with an "
            "RMS error of 3.3483 N (Fig. 15). Force–velocity was left out.")),
    metrics=(
        Metric("rmse_n", "N", "RMS of the tension sensor against the reference "
               "force_scale·(a·f_l·f_v + f_PE)·F0 (force–velocity included) at the actuator's "
               "true length and velocity, the motion played time_scale× slower than the "
               "profile, after the preroll; not like-for-like with the paper's 3.3483 N "
               "(no force–velocity, full speed, its own force scale)",
               label="RMSE vs the Hill reference"),
        Metric("max_error_n", "N", "largest |tension sensor − that reference|",
               label="Max error vs the Hill reference"),
        Metric("rmse_true_tension_n", "N", "the RMS error of the true cable tension",
               label="RMSE of the true cable tension"),
        Metric("estimate_rmse_n", "N", "RMS of the controller's force estimate against the "
               "true tension",
               label="RMSE of the force estimate"),
        Metric("length_estimate_rmse_m", "m", "RMS of the controller's length estimate",
               label="RMSE of the length estimate"),
        Metric("velocity_estimate_rmse_m_s", "m/s", "RMS of the controller's velocity "
               "estimate",
               label="RMSE of the velocity estimate"),
        Metric("peak_reference_n", "N", "the largest Hill force rendered", better="none",
               label="Peak Hill force rendered"),
        Metric("reference_force_velocity_rms_n", "N", "RMS of the reference's force–velocity "
               "part: the reference minus the same at v = 0 (how far a reference without "
               "force–velocity, as the paper's, lies from this one)", better="none",
               label="Force–velocity part of the reference (RMS)"),
        Metric("rmse_vs_isometric_reference_n", "N", "RMS of the tension sensor against the "
               "reference at v = 0 (force–velocity left out, as in the paper's §5.4; the "
               "render still includes it): how far the rendered force is from a reference "
               "it does not aim at, not a quality", better="none",
               label="RMSE vs the v = 0 reference"),
        Metric("force_scale", "", "the muscle's force scale s_F", better="none",
               label="Force scale s_F"),
        Metric("time_scale", "", "how many times slower the motion is played", better="none",
               label="Motion played slower by"),
    ),
    rows=(Row("rmse_n", PAPER["rmse_n"]), Row("max_error_n")),
    variants=(
        Variant("improved_reference_length", "RMSE, told the planned length (Fig. 7a)",
                "improved", lambda setup: run_contraction(setup, "improved",
                                                          length_source="reference")),
        Variant("improved_eq18_only", "RMSE, Eq. 18 only (no end observer)", "improved",
                lambda setup: run_contraction(setup, "improved", end_observer=False)),
        Variant("improved_motor_coulomb",
                f"RMSE, the model's motor Coulomb friction {100 * MOTOR_COULOMB_ERROR:g} % "
                "high", "improved", _motor_coulomb_off, row=False),
    ),
    notes=_notes)
