"""Experiment ``passive`` (paper §5.3, Fig. 13): passive elasticity with the motor held.

The motor's position loop holds θ_m at its taut, unloaded value (the driver stays on);
an external force is applied to the cable end in steps (0 → ``f_max``, loading, each held
``hold`` s, end mass 50 g with a damper so each step settles). Measured per step, from
sensors only: the passive displacement Δl_mt = Δl(ξ) + r·θ_m/k_gear (Eq. 14 from the KSF50
reading through the designed mechanism, Eq. 18 for the motor's part) and the tension
sensor. Compared with

* the designed mechanism's frictionless curve F_c(Δl) (Eq. 9–14) → ``rmse_vs_mechanism_n``
  (the pulley friction and the sensor errors show here, as in the paper's Fig. 13), and
* the muscle's passive curve S·F0·f_PE((l_opt + Δl)/l_opt) (Thelen; docs/conventions.md,
  "Erratum: Eq. 8"; rest length l_opt as in the paper's Fig. 13; S the design's force scale,
  :attr:`ExperimentSetup.force_scale`, 1 unless the design was force-scaled; along the
  tendon for a pennated muscle) → ``rmse_vs_muscle_n``, and
* the paper's friction model on the mechanism: the loading end tension Eq. 21 gives for
  the frictionless curve's spring-side tension, F_c1 = F_c/(1 − k1(F_c1)) with the paper's
  fit (u, v, w of Fig. 10, :meth:`PulleyFriction.paper`) → ``rmse_vs_eq21_n``: how much of
  the distance to the mechanism the paper's friction model explains.

**Identified range.** The pulley friction law (the plant's, the paper's Eq. 20 fit, and
every fit nseca identifies) was identified on the friction staircase, spring-side
tensions :data:`IDENTIFIED_RANGE_N` = 2–26 N (:data:`nseca.sim.experiments.identification
.LEVELS`, the paper's §5.2 protocol); the staircase here runs to ``f_max`` = 60 N, so
its upper points use the law beyond the range it was identified on — the plant's friction
as well as Eq. 21's. Each point is flagged (``within_identified``: its spring-side
tension F_c(Δl) at most 26 N; the unloaded 0 N point counts as within, since it carries
no friction force whatever k1 is) and the mechanism and Eq. 21 errors are split
(``*_within_n``, ``*_beyond_n``; NaN where a side has no point).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator.loads import ExternalForce
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.design.target import passive_force
from nseca.mechanism import PulleyFriction
from nseca.sim.engine import simulate
from nseca.sim.experiments.identification import LEVELS
from nseca.sim.experiments.setup import ExperimentSetup
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row
from nseca.sim.runlog import RunLog

HOLD, WINDOW, F_MAX, N_STEPS = 0.6, 0.2, 60.0, 12
#: the spring-side tensions the friction law was identified on [N] (module docstring)
IDENTIFIED_RANGE_N = (min(LEVELS), max(LEVELS))


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e**2))) if e.size else math.nan


@dataclass(frozen=True)
class PassiveResult:
    """Result of the ``passive`` experiment."""

    applied_n: np.ndarray
    extension_m: np.ndarray
    measured_n: np.ndarray
    mechanism_n: np.ndarray
    muscle_n: np.ndarray
    #: Eq. 21's loading end tension for the mechanism's spring-side tension (paper fit)
    eq21_n: np.ndarray
    #: per point: its spring-side tension within the identified range
    within_identified: np.ndarray
    rmse_vs_mechanism_n: float
    rmse_vs_muscle_n: float
    design_rmse_n: float
    log: RunLog = field(repr=False)
    muscle: str = ""
    mechanism: dict[str, float] = field(default_factory=dict)
    #: the design's force scale S of the muscle curve
    force_scale: float = 1.0

    @property
    def logs(self) -> tuple[RunLog, ...]:
        return (self.log,)

    def _split(self, ref: np.ndarray) -> tuple[float, float]:
        e = self.measured_n - ref
        return _rms(e[self.within_identified]), _rms(e[~self.within_identified])

    @property
    def metrics(self) -> dict[str, float]:
        mw, mb = self._split(self.mechanism_n)
        ew, eb = self._split(self.eq21_n)
        return {"rmse_vs_mechanism_n": self.rmse_vs_mechanism_n,
                "rmse_vs_mechanism_within_n": mw, "rmse_vs_mechanism_beyond_n": mb,
                "rmse_vs_eq21_n": _rms(self.measured_n - self.eq21_n),
                "rmse_vs_eq21_within_n": ew, "rmse_vs_eq21_beyond_n": eb,
                "rmse_vs_muscle_n": self.rmse_vs_muscle_n, "force_scale": self.force_scale}

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": "passive", **self.metrics, "muscle": self.muscle,
                "mechanism": self.mechanism,
                "design_rmse_mechanism_vs_muscle_n": self.design_rmse_n,
                "applied_n": self.applied_n, "extension_m": self.extension_m,
                "measured_n": self.measured_n, "mechanism_n": self.mechanism_n,
                "muscle_n": self.muscle_n, "eq21_n": self.eq21_n,
                "within_identified": self.within_identified,
                "identified_range_n": list(IDENTIFIED_RANGE_N),
                "beyond_identified_applied_n": self.applied_n[~self.within_identified],
                "note": "motor held by its position loop; forces applied at the cable end; "
                        f"the friction law was identified on spring-side tensions "
                        f"{IDENTIFIED_RANGE_N[0]:g}–{IDENTIFIED_RANGE_N[1]:g} N, points "
                        "beyond (within_identified false) extrapolate it"}


def run_passive(setup: ExperimentSetup | None = None, *, f_max: float = F_MAX,
                n_steps: int = N_STEPS, hold: float = HOLD, seed: int | None = None
                ) -> PassiveResult:
    """The ``passive`` experiment (module docstring)."""
    setup = ExperimentSetup() if setup is None else setup
    forces = np.linspace(0.0, f_max, n_steps + 1)
    duration = hold * forces.size
    tk = np.concatenate([[0.0], np.repeat(np.arange(1, forces.size) * hold, 2)])
    fk = np.concatenate([np.repeat(forces[:-1], 2), [forces[-1]]])
    # smooth the edges over 20 ms so the end mass does not ring
    ramp = 0.02
    tk = tk + np.concatenate([[0.0], np.tile([0.0, ramp], forces.size - 1)])
    tk = np.append(tk, duration + 1.0)
    fk = np.append(fk, forces[-1])
    load = ExternalForce(force=(tk, fk), mass=0.05, damping=20.0)
    plant = setup.plant(load)
    pr = setup.profile
    kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant, 30.0)
    theta0 = float(plant.initial_state(0.0)[0])
    ctl = MotorPositionController(kp, ki, kd, dt=setup.dt, current_limit=pr.driver.current_limit,
                                  reference=theta0)
    log = simulate(plant, ctl, duration, initial_tension=0.0,
                   seed=int(setup.seed if seed is None else seed),
                   meta={"experiment": "passive"})
    t = log.t
    mech = setup.mechanism
    defl = np.clip(np.asarray(log["meas_spring_deflection"]), 0.0, mech.b)
    ext = (np.asarray(mech.extension(mech.b - defl))
           + pr.wheel.radius * (np.asarray(log["meas_motor_angle"]) - theta0)
           / pr.reducer.ratio)
    ten = np.asarray(log["meas_tension"])
    ext_m, ten_m = [], []
    for j in range(forces.size):
        sel = (t >= (j + 1) * hold - WINDOW - 1e-9) & (t < (j + 1) * hold - 1e-9)
        ext_m.append(np.nanmean(ext[sel]))
        ten_m.append(np.nanmean(ten[sel]))
    ext_a, ten_a = np.array(ext_m), np.array(ten_m)
    dl = np.clip(ext_a, 0.0, mech.stroke)
    f_mech = np.asarray(mech.tension_from_extension(dl), dtype=float)
    muscle = setup.muscle_model
    s = setup.force_scale  # the design's S: the mechanism matches S·F_PE
    f_mus = np.asarray(passive_force(muscle, dl, "fiber", s), dtype=float)
    f_eq21 = np.asarray(PulleyFriction.paper().compensate(np.maximum(f_mech, 0.0)),
                        dtype=float)
    within = (f_mech <= IDENTIFIED_RANGE_N[1]) | (forces == 0.0)
    grid = np.linspace(0.0, float(dl.max()), 200)
    design_rmse = float(np.sqrt(np.mean((np.asarray(mech.tension_from_extension(grid))
                                         - passive_force(muscle, grid, "fiber", s)) ** 2)))
    return PassiveResult(
        applied_n=forces, extension_m=ext_a, measured_n=ten_a, mechanism_n=f_mech,
        muscle_n=f_mus, eq21_n=f_eq21, within_identified=within,
        rmse_vs_mechanism_n=float(np.sqrt(np.mean((ten_a - f_mech) ** 2))),
        rmse_vs_muscle_n=float(np.sqrt(np.mean((ten_a - f_mus) ** 2))),
        design_rmse_n=design_rmse, log=log, muscle=setup.muscle_name, force_scale=float(s),
        mechanism=mech.to_dict())


def _notes(runs):
    notes = ["passive: motor held, controller-independent"]
    d = runs.get("passive")
    if d is None:
        return notes
    lo, hi = IDENTIFIED_RANGE_N
    beyond = [float(x) for x in d["beyond_identified_applied_n"]]
    if not beyond:
        notes.append(f"passive: every point lies within the friction law's identified range "
                     f"(spring side {lo:g}–{hi:g} N); against the frictionless mechanism "
                     f"{d['rmse_vs_mechanism_n']:.3g} N, against the paper's Eq. 21 curve "
                     f"{d['rmse_vs_eq21_n']:.3g} N")
        return notes
    notes.append(
        f"passive: the friction law was identified on spring-side tensions {lo:g}–{hi:g} N; "
        f"the points at {', '.join(f'{x:g}' for x in beyond)} N extrapolate it. Against the "
        f"frictionless mechanism {d['rmse_vs_mechanism_within_n']:.3g} N within the range, "
        f"{d['rmse_vs_mechanism_beyond_n']:.3g} N beyond; against the paper's Eq. 21 curve "
        f"{d['rmse_vs_eq21_within_n']:.3g} N within, {d['rmse_vs_eq21_beyond_n']:.3g} N "
        "beyond")
    return notes


EXPERIMENT = Experiment(
    name="passive", title="Passive elasticity, motor held", runner=run_passive,
    result=PassiveResult, controlled=False,  # the motor is held: no force controller
    paper=PaperRef(
        "§5.3", figure="Fig. 13",
        summary=(
            "With the motor held, loads stretched the cable and its tension was plotted "
            "against the displacement: the points follow the mechanism's theoretical "
            "curve and the biceps' passive curve, the differences put down to friction "
            "compensation, machining and measurement error (Fig. 13); no number is "
            "given.")),
    metrics=(
        Metric("rmse_vs_mechanism_n", "N", "RMS of the tension sensor against the designed "
               "mechanism's frictionless curve at the measured displacement, all points",
               label="RMSE vs the designed mechanism"),
        Metric("rmse_vs_mechanism_within_n", "N", "the same over the points whose spring-side "
               f"tension lies within the friction law's identified range (≤ "
               f"{IDENTIFIED_RANGE_N[1]:g} N)",
               label="RMSE vs the mechanism, identified range"),
        Metric("rmse_vs_mechanism_beyond_n", "N", "the same over the points beyond it (the "
               "friction law extrapolated; NaN if none)",
               label="RMSE vs the mechanism, beyond that range"),
        Metric("rmse_vs_eq21_n", "N", "RMS of the tension sensor against the mechanism's "
               "curve through the paper's Eq. 21 (loading, the paper's fit), all points",
               label="RMSE vs the Eq. 21 curve"),
        Metric("rmse_vs_eq21_within_n", "N", "the same within the identified range",
               label="RMSE vs the Eq. 21 curve, identified range"),
        Metric("rmse_vs_eq21_beyond_n", "N", "the same beyond it (Eq. 21 extrapolated)",
               label="RMSE vs the Eq. 21 curve, beyond that range"),
        Metric("rmse_vs_muscle_n", "N", "RMS of the tension sensor against the muscle's "
               "passive curve (times the design's force scale S) at the measured displacement",
               label="RMSE vs the muscle's passive curve"),
        Metric("force_scale", "", "the design's force scale S of the muscle's curve",
               better="none",
               label="Force scale S"),
    ),
    rows=(Row("rmse_vs_mechanism_n"), Row("rmse_vs_mechanism_within_n"),
          Row("rmse_vs_mechanism_beyond_n"), Row("rmse_vs_eq21_within_n"),
          Row("rmse_vs_eq21_beyond_n"), Row("rmse_vs_muscle_n")),
    notes=_notes)
