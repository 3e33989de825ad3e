"""Experiment ``sine`` (paper §5.2, Fig. 12): sinusoidal force tracking at a fixed end.

The paper gives amplitude 22 N, period 4 s and a 2.5 N preload but no offset; a cable
cannot push, so the command is read as (docs/conventions.md, "Reading: sine offset")

    F(t) = 2.5 N + 22 N·(1 − cos(2πt/4 s))/2     (2.5 N to 24.5 N).

Three periods from a static 2.5 N preload; metrics over the last two (after the first
period's transient), all on the raw tension-sensor record (the paper's Fig. 12 is a raw
record), :func:`nseca.sim.experiments.metrics.tracking_metrics`:

* ``peak_error_n``, ``rms_error_n`` — largest and RMS |tension sensor − command|;
  ``peak_error_smoothed_n`` beside them: the peak after an 11-sample (±5 ms) centred
  moving average, to show how much of the raw peak is the BSLS-1's noise;
* ``phase_lag_s`` — the lag of the tension's fundamental behind the command's (least-
  squares fit of c0 + a·cos ωt + b·sin ωt to each over the two whole periods, positive:
  the tension lags), and ``fundamental_gain`` (amplitude ratio);
* ``rising_half_lag_s``, ``falling_half_lag_s`` — when the tension crosses the command's
  mid value (13.5 N) minus when the command does, on the rising and on the falling half:
  a friction hysteresis (the pulley's loss resisting the loading, helping the unloading)
  makes the rising lag the larger; the fundamental's lag (and a cross-correlation)
  averages the two, so it hides the hysteresis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator.limits import max_tension_rate
from nseca.control.force import fault_summary
from nseca.control.model import ControllerModel
from nseca.sim.experiments.metrics import SMOOTH_SAMPLES, tracking_metrics
from nseca.sim.experiments.setup import ExperimentSetup, check_controller
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row
from nseca.sim.runlog import RunLog

PRELOAD, AMPLITUDE, PERIOD, PERIODS = 2.5, 22.0, 4.0, 3
#: The command as read (module docstring), and why.
COMMAND = f"F(t) = {PRELOAD:g} N + {AMPLITUDE:g} N·(1 − cos(2πt/{PERIOD:g} s))/2"
READING = (f"{COMMAND} ({PRELOAD:g} N to {PRELOAD + AMPLITUDE:g} N): the paper gives no offset "
           "and a cable cannot push (docs/conventions.md: sine offset)")
PAPER = {"peak_error_n": 1.5}


def sine_command(t: np.ndarray, preload: float = PRELOAD, amplitude: float = AMPLITUDE,
                 period: float = PERIOD) -> np.ndarray:
    """F(t) [N] (module docstring)."""
    return preload + amplitude * (1.0 - np.cos(2 * np.pi * np.asarray(t) / period)) / 2.0


@dataclass(frozen=True)
class SineResult:
    """Result of the ``sine`` experiment."""

    controller: str
    metrics: dict[str, float]
    whole_run: dict[str, float]
    max_command_rate_n_s: float
    tension_rate_bound_n_s: float
    log: RunLog = field(repr=False)
    fault: dict[str, Any] = field(default_factory=dict)

    @property
    def logs(self) -> tuple[RunLog, ...]:
        return (self.log,)

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": "sine", "controller": self.controller, **self.metrics,
                "whole_run": self.whole_run, "command": READING,
                "max_command_rate_n_s": self.max_command_rate_n_s,
                "tension_rate_bound_n_s": self.tension_rate_bound_n_s,
                # the paper's 1.5 N is an upper bound ("within 1.5 N") read off a raw
                # record of the same command (as read): the raw peak over that bound
                "peak_error_ratio_to_paper_bound": (self.metrics["peak_error_n"]
                                                    / PAPER["peak_error_n"]),
                "fault": self.fault, "paper": PAPER,
                "metric_source": "tension sensor (BSLS-1), not in the loop"}


def run_sine(setup: ExperimentSetup | None = None, controller: str = "paper", *,
             model: ControllerModel | None = None, periods: int = PERIODS,
             seed: int | None = None, **controller_options: Any) -> SineResult:
    """The ``sine`` experiment (module docstring)."""
    setup = ExperimentSetup() if setup is None else setup
    check_controller(controller)
    duration = periods * PERIOD
    t = np.arange(round(duration / setup.dt) + 1) * setup.dt
    f = sine_command(t)
    ctl = setup.controller(controller, f, model=model, **controller_options)
    log = setup.run(setup.plant(), ctl, duration, initial_tension=PRELOAD,
                    seed=int(setup.seed if seed is None else seed),
                    meta={"experiment": "sine", "config": controller, "command": READING})
    y = np.asarray(log["meas_tension"])  # raw: tracking_metrics smooths only beside
    m = tracking_metrics(log.t, f, y, t_from=PERIOD, period=PERIOD)
    whole = tracking_metrics(log.t, f, y, t_from=0.0, period=PERIOD)
    rate = float(AMPLITUDE * np.pi / PERIOD)
    prof, mech, fric, rod = setup.bound_inputs()
    bound = max_tension_rate(prof, mech, PRELOAD + AMPLITUDE / 2, fric, rod)
    return SineResult(controller=controller, metrics=m, whole_run=whole,
                      max_command_rate_n_s=rate, tension_rate_bound_n_s=bound, log=log,
                      fault=fault_summary(log))


def _notes(runs):
    notes = [f"sine command read as {COMMAND} (docs/conventions.md: sine offset); errors on "
             "the raw tension-sensor record (peak_error_smoothed_n: after an "
             f"{SMOOTH_SAMPLES}-sample moving average, beside it)"]
    for ctl in ("paper", "improved"):
        d = runs.get(ctl)
        if d is None:
            continue
        notes.append(
            f"sine, {ctl}: the tension lags {1e3 * d['rising_half_lag_s']:.3g} ms at the "
            f"mid value while it rises and {1e3 * d['falling_half_lag_s']:.3g} ms while it "
            f"falls; its fundamental lags {1e3 * d['phase_lag_s']:.3g} ms (the two halves' "
            "average: a hysteresis does not show in it)")
    return notes


EXPERIMENT = Experiment(
    name="sine", title="Sinusoidal force tracking", runner=run_sine, result=SineResult,
    paper=PaperRef(
        "§5.2", figure="Fig. 12",
        summary=(
            "A sine command of amplitude 22 N and period 4 s, after a 2.5 N preset, was "
            "followed with an error peaking within 1.5 N (Fig. 12); the paper puts the "
            "phase lag down to the PID position inner loop and suggests feed-forward.")),
    metrics=(
        Metric("peak_error_n", "N", "largest |tension sensor − command| after the first "
               "period, raw record",
               label="Peak error"),
        Metric("rms_error_n", "N", "RMS of tension sensor − command after the first period, "
               "raw record",
               label="RMS error"),
        Metric("peak_error_smoothed_n", "N", f"peak_error_n after a {SMOOTH_SAMPLES}-sample "
               "centred moving average of the tension sensor (beside the raw one: the "
               "sensor noise's share)",
               label="Peak error, smoothed"),
        Metric("phase_lag_s", "s", "lag of the tension's fundamental behind the command's "
               "(least-squares sine fit at the command's frequency over the last two whole "
               "periods; positive: the tension lags)", better="zero",
               label="Lag of the fundamental"),
        Metric("fundamental_gain", "", "amplitude of the tension's fundamental over the "
               "command's (same fit)", better="none",
               label="Gain of the fundamental"),
        Metric("rising_half_lag_s", "s", "time the tension crosses the command's mid value "
               "on the rising half minus the command's, mean over the last two periods",
               better="zero",
               label="Lag at mid value, rising half"),
        Metric("falling_half_lag_s", "s", "the same on the falling half (rising minus "
               "falling: the friction hysteresis)", better="zero",
               label="Lag at mid value, falling half"),
    ),
    rows=(Row("peak_error_n", PAPER["peak_error_n"]), Row("rms_error_n"), Row("phase_lag_s"),
          Row("rising_half_lag_s"), Row("falling_half_lag_s")),
    notes=_notes)
