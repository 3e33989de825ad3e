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
  tendon for a pennated muscle) → ``rmse_vs_muscle_n``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator.loads import ExternalForce
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.design.target import passive_force
from nseca.sim.engine import simulate
from nseca.sim.experiments.setup import ExperimentSetup
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row
from nseca.sim.runlog import RunLog

HOLD, WINDOW, F_MAX, N_STEPS = 0.6, 0.2, 60.0, 12


@dataclass(frozen=True)
class PassiveResult:
    """Result of the ``passive`` experiment."""

    applied_n: np.ndarray
    extension_m: np.ndarray
    measured_n: np.ndarray
    mechanism_n: np.ndarray
    muscle_n: np.ndarray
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

    @property
    def metrics(self) -> dict[str, float]:
        return {"rmse_vs_mechanism_n": self.rmse_vs_mechanism_n,
                "rmse_vs_muscle_n": self.rmse_vs_muscle_n, "force_scale": self.force_scale}

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": "passive", **self.metrics, "muscle": self.muscle,
                "mechanism": self.mechanism,
                "design_rmse_mechanism_vs_muscle_n": self.design_rmse_n,
                "applied_n": self.applied_n, "extension_m": self.extension_m,
                "measured_n": self.measured_n, "mechanism_n": self.mechanism_n,
                "muscle_n": self.muscle_n,
                "note": "motor held by its position loop; forces applied at the cable end"}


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
    grid = np.linspace(0.0, float(dl.max()), 200)
    design_rmse = float(np.sqrt(np.mean((np.asarray(mech.tension_from_extension(grid))
                                         - passive_force(muscle, grid, "fiber", s)) ** 2)))
    return PassiveResult(
        applied_n=forces, extension_m=ext_a, measured_n=ten_a, mechanism_n=f_mech,
        muscle_n=f_mus,
        rmse_vs_mechanism_n=float(np.sqrt(np.mean((ten_a - f_mech) ** 2))),
        rmse_vs_muscle_n=float(np.sqrt(np.mean((ten_a - f_mus) ** 2))),
        design_rmse_n=design_rmse, log=log, muscle=setup.muscle_name, force_scale=float(s),
        mechanism=mech.to_dict())


EXPERIMENT = Experiment(
    name="passive", title="Passive elasticity, motor held", runner=run_passive,
    result=PassiveResult, controlled=False,  # the motor is held: no force controller
    paper=PaperRef("§5.3", figure="Fig. 13"),
    metrics=(
        Metric("rmse_vs_mechanism_n", "N", "RMS of the tension sensor against the designed "
               "mechanism's frictionless curve at the measured displacement"),
        Metric("rmse_vs_muscle_n", "N", "RMS of the tension sensor against the muscle's "
               "passive curve (times the design's force scale S) at the measured displacement"),
        Metric("force_scale", "", "the design's force scale S of the muscle's curve"),
    ),
    rows=(Row("rmse_vs_mechanism_n"), Row("rmse_vs_muscle_n")),
    notes=lambda runs: ["passive: motor held, controller-independent"])
