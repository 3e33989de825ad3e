"""Experiment ``step`` (paper §5.2, Fig. 11): force step at a fixed cable end.

Preload 0.6 N; 20 N commanded at 0.17 s; the tension sensor (BSLS-1) records the
response. Metrics (:func:`nseca.sim.experiments.metrics.step_metrics`, measured from the
command): rise time, time to target, settling time (2 % band), overshoot, steady-state
error — each also as a ratio to the physical bound (minimum step time of the hardware
profile, :func:`nseca.actuator.limits.min_step_time` with the true plant's friction).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator.limits import min_step_time
from nseca.control.force import fault_summary
from nseca.control.model import ControllerModel
from nseca.sim.engine import simulate
from nseca.sim.experiments.metrics import smooth, step_metrics
from nseca.sim.experiments.setup import ExperimentSetup, check_controller, command_series
from nseca.sim.runlog import RunLog

F0, F1, T_CMD, DURATION = 0.6, 20.0, 0.17, 2.5
PAPER = {"time_to_target_s": 0.82 - 0.17, "settling_time_s": 0.7, "overshoot_n": 0.166}


@dataclass(frozen=True)
class StepResult:
    """Result of the ``step`` experiment."""

    controller: str
    metrics: dict[str, float]
    min_step_time_s: float
    log: RunLog = field(repr=False)
    fault: dict[str, Any] = field(default_factory=dict)

    @property
    def logs(self) -> tuple[RunLog, ...]:
        return (self.log,)

    def to_dict(self) -> dict[str, Any]:
        m = self.metrics
        return {"experiment": "step", "controller": self.controller, **m,
                "min_step_time_s": self.min_step_time_s,
                "settling_ratio_to_bound": m["settling_time_s"] / self.min_step_time_s,
                "time_to_target_ratio_to_bound": m["time_to_target_s"] / self.min_step_time_s,
                "overshoot_pct_of_step": 100 * m["overshoot_n"] / (F1 - F0),
                "f0_n": F0, "f1_n": F1, "t_command_s": T_CMD, "fault": self.fault,
                "paper": PAPER, "metric_source": "tension sensor (BSLS-1), not in the loop"}


def run_step(setup: ExperimentSetup | None = None, controller: str = "paper", *,
             model: ControllerModel | None = None, f0: float = F0, f1: float = F1,
             t_cmd: float = T_CMD, duration: float = DURATION, seed: int | None = None,
             **controller_options: Any) -> StepResult:
    """The ``step`` experiment (module docstring)."""
    setup = ExperimentSetup() if setup is None else setup
    check_controller(controller)
    _t, f = command_series(duration, setup.dt, t_cmd, f0, f1)
    ctl = setup.controller(controller, f, model=model, **controller_options)
    log = simulate(setup.plant(), ctl, duration, initial_tension=f0,
                   seed=int(setup.seed if seed is None else seed),
                   meta={"experiment": "step", "config": controller})
    m = step_metrics(log.t, smooth(log["meas_tension"]), t_cmd, f0, f1)
    bound = min_step_time(setup.profile, setup.mechanism, f0, f1,
                          friction=setup.true_friction,
                          coulomb=setup.profile.pulley.coulomb_friction).min_step_time
    return StepResult(controller=controller, metrics=m, min_step_time_s=bound, log=log,
                      fault=fault_summary(log))


def command(log: RunLog) -> np.ndarray:
    """The raw command of a step log (the shaped reference is ``ctrl_force_ref``)."""
    return np.where(log.t >= T_CMD - 1e-12, F1, F0)
