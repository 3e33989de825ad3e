"""Experiment ``step`` (paper §5.2, Fig. 11): force step at a fixed cable end.

Preload 0.6 N; 20 N commanded at 0.17 s; the tension sensor (BSLS-1) records the
response. Metrics (:func:`nseca.sim.experiments.metrics.step_metrics`, measured from the
command, on the raw tension-sensor record — no smoothing, like the paper's Fig. 11): rise
time, time to target (first entry into the 2 % band), first reach (first sample at or past
the command: the paper's "reaches 20 N", 0.65 s), settling time (2 % band), overshoot,
steady-state error; the times also as ratios to the physical bound (minimum step time of
the hardware profile, :func:`nseca.actuator.limits.min_step_time` with the true plant's
friction). Beside the raw overshoot, ``overshoot_smoothed_n`` is the overshoot of the
record smoothed by :func:`~nseca.sim.experiments.metrics.smooth` (±5 ms), without most of
the sensor noise's ≈ 3.5σ.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator.limits import min_step_time
from nseca.control.force import fault_summary
from nseca.control.model import ControllerModel
from nseca.sim.experiments.limits import MIN_STEP_TIME, paper_step_note
from nseca.sim.experiments.metrics import smooth, step_metrics
from nseca.sim.experiments.setup import ExperimentSetup, check_controller, command_series
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row
from nseca.sim.runlog import RunLog

F0, F1, T_CMD, DURATION = 0.6, 20.0, 0.17, 2.5
PAPER = {"time_to_target_s": 0.82 - 0.17, "first_reach_s": 0.82 - 0.17,
         "settling_time_s": 0.7, "overshoot_n": 0.166}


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
        return {"experiment": "step", "controller": self.controller, **self.metrics,
                "min_step_time_s": self.min_step_time_s,
                "f0_n": F0, "f1_n": F1, "t_command_s": T_CMD, "fault": self.fault,
                "paper": PAPER, "metric_source": "tension sensor (BSLS-1), not in the loop"}


def relative_metrics(m: dict[str, float], bound: float, f0: float, f1: float
                     ) -> dict[str, float]:
    """The step's metrics relative to this plant's physical bound ``bound`` [s] (its
    minimum step time) and to the step's size and command: the settling time, time to
    target and first reach over the bound, the overshoot in % of the step |f1 − f0| and
    the steady-state error in % of the command |f1| (both against the command, not the
    response's own final value)."""
    return {"settling_over_bound": m["settling_time_s"] / bound,
            "time_to_target_over_bound": m["time_to_target_s"] / bound,
            "first_reach_over_bound": m["first_reach_s"] / bound,
            "overshoot_pct_of_step": 100 * m["overshoot_n"] / abs(f1 - f0),
            "steady_state_error_pct": 100 * abs(m["steady_state_error_n"]) / abs(f1)}


def step_response(setup: ExperimentSetup, controller: str = "paper", *,
                  model: ControllerModel | None = None, f0: float = F0, f1: float = F1,
                  t_cmd: float = T_CMD, duration: float = DURATION, seed: int | None = None,
                  **controller_options: Any) -> tuple[RunLog, dict[str, float]]:
    """The step's log and its metrics (raw tension sensor; the smoothed overshoot beside),
    without the physical bound: what :func:`run_step` and the calibration run."""
    check_controller(controller)
    _t, f = command_series(duration, setup.dt, t_cmd, f0, f1)
    ctl = setup.controller(controller, f, model=model, **controller_options)
    log = setup.run(setup.plant(), ctl, duration, initial_tension=f0,
                    seed=int(setup.seed if seed is None else seed),
                    meta={"experiment": "step", "config": controller})
    raw = log["meas_tension"]
    m = step_metrics(log.t, raw, t_cmd, f0, f1)
    m["overshoot_smoothed_n"] = step_metrics(log.t, smooth(raw), t_cmd, f0, f1)["overshoot_n"]
    return log, m


def run_step(setup: ExperimentSetup | None = None, controller: str = "paper", *,
             model: ControllerModel | None = None, f0: float = F0, f1: float = F1,
             t_cmd: float = T_CMD, duration: float = DURATION, seed: int | None = None,
             **controller_options: Any) -> StepResult:
    """The ``step`` experiment (module docstring)."""
    setup = ExperimentSetup() if setup is None else setup
    log, m = step_response(setup, controller, model=model, f0=f0, f1=f1, t_cmd=t_cmd,
                           duration=duration, seed=seed, **controller_options)
    prof, mech, fric, rod = setup.bound_inputs()
    bound = min_step_time(prof, mech, f0, f1, friction=fric, coulomb=rod).min_step_time
    return StepResult(controller=controller, metrics={**m, **relative_metrics(m, bound, f0, f1)},
                      min_step_time_s=bound, log=log, fault=fault_summary(log))


def command(log: RunLog) -> np.ndarray:
    """The raw command of a step log (the shaped reference is ``ctrl_force_ref``)."""
    return np.where(log.t >= T_CMD - 1e-12, F1, F0)


def _notes(runs):
    bounds = [r["min_step_time_s"] for r in runs.values() if "min_step_time_s" in r]
    return [paper_step_note(bounds[0] if bounds else None)]


EXPERIMENT = Experiment(
    name="step", title="Force step response", runner=run_step, result=StepResult,
    paper=PaperRef(
        "§5.2", figure="Fig. 11",
        summary=(
            "From a 0.6 N preload the actuator got a 20 N command at 0.17 s and reached "
            "20 N at 0.82 s, 0.65 s after it; the settling (\"adjustment\") time was "
            "about 0.7 s and the overshoot 0.166 N (Fig. 11).")),
    metrics=(
        Metric("rise_time_s", "s", "10 % → 90 % of the step (tension sensor, raw)",
               label="Rise time 10 → 90 %"),
        Metric("time_to_target_s", "s", "from the command to the first entry into the 2 % "
               "band",
               label="Time to the 2 % band"),
        Metric("first_reach_s", "s", "from the command to the first sample at or past the "
               "command (T ≥ 20 N): the paper's \"reaches 20 N\" (0.65 s)",
               label="First reach of 20 N"),
        Metric("settling_time_s", "s", "from the command until the tension stays in the "
               "2 % band (raw record)",
               label="Settling time (2 % band)"),
        Metric("overshoot_n", "N", "the largest tension above the command (raw record, "
               "sensor noise included)",
               label="Overshoot"),
        Metric("steady_state_error_n", "N", "mean tension minus the command over the last "
               "0.3 s", better="zero",
               label="Steady-state error"),
        Metric("peak_n", "N", "the largest tension after the command", better="none",
               label="Peak tension"),
        Metric("overshoot_vs_final_pct", "%", "the overshoot over the response's own final "
               "value, in % of the step to it",
               label="Overshoot over the final value"),
        Metric("overshoot_smoothed_n", "N", "the overshoot of the record smoothed over "
               "±5 ms (most of the sensor noise removed)",
               label="Overshoot, smoothed ±5 ms"),
        Metric("settling_over_bound", "", "settling time over this plant's minimum step "
               "time (its physical bound)",
               label="Settling time ÷ min step time"),
        Metric("time_to_target_over_bound", "", "time to target over this plant's minimum "
               "step time",
               label="Time to the band ÷ min step time"),
        Metric("first_reach_over_bound", "", "first reach over this plant's minimum step "
               "time",
               label="First reach ÷ min step time"),
        Metric("overshoot_pct_of_step", "%", "the overshoot against the command, in % of "
               "the step",
               label="Overshoot, % of the step"),
        Metric("steady_state_error_pct", "%", "|steady-state error| in % of the command",
               label="Steady-state error, % of the command"),
    ),
    rows=(Row("time_to_target_s", PAPER["time_to_target_s"], MIN_STEP_TIME),
          Row("first_reach_s", PAPER["first_reach_s"], MIN_STEP_TIME),
          Row("settling_time_s", PAPER["settling_time_s"], MIN_STEP_TIME),
          Row("rise_time_s", None, MIN_STEP_TIME),
          Row("overshoot_n", PAPER["overshoot_n"]),
          Row("steady_state_error_n"),
          Row("settling_over_bound"), Row("overshoot_pct_of_step"),
          Row("steady_state_error_pct")),
    notes=_notes)
