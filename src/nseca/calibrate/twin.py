"""The twin's metrics as calibration sees them (docs/twin.md): the paper controller's
friction, step and sine results (Fig. 9–12) of one setup, at reduced cost.

:func:`evaluate` runs what the requested metrics need and nothing else, with the same
protocols as the experiments (:mod:`nseca.sim.experiments.friction`, ``step``, ``sine``)
but ``repeats`` staircases instead of ten (the runs are seeded: one repeat differs from
the ten-repeat trimmed mean by the tension sensor's noise over 300 samples, ≈ 2 mN).
The compensation is the one the ``paper`` controller uses: Eq. 20 fitted to the
uncompensated staircase, inverted by Eq. 21.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nseca.errors import ConvergenceError, ParameterError
from nseca.identify.friction import fit_friction
from nseca.mechanism import PulleyFriction
from nseca.sim.experiments.identification import (
    LEVELS,
    measurable,
    run_staircase,
    uncompensated,
)

#: Metrics a target may name: experiment.metric, with unit and meaning.
METRICS: dict[str, str] = {
    "friction.max_error_before_n": "N: largest |tension − command| of the uncompensated "
                                   "loading staircase (Fig. 9)",
    "friction.max_error_after_n": "N: the same with Eq. 21 compensation (Fig. 9)",
    "friction.k1_rms_to_eq20": "1: RMS of the measured loading loss k1 = (T − F)/T minus "
                               "the paper's Eq. 20 at the measured T (Fig. 10)",
    "step.first_reach_s": "s: command → first tension ≥ 20 N (Fig. 11)",
    "step.settling_time_s": "s: command → inside the 2 % band for good (Fig. 11)",
    "step.overshoot_n": "N: raw tension above the command (Fig. 11)",
    "sine.peak_error_n": "N: peak error of the 4 s sine after its first period (Fig. 12)",
}


def k1_rms_to_eq20(levels: Any, loading: Any) -> float:
    """Fig. 10: the RMS of the measured loading loss k1 = (T − F)/T (Eq. 19; F the
    spring-side command, T the tension sensor) minus the paper's Eq. 20 at the measured
    T, over the staircase levels with a positive T (NaN if none)."""
    lv = np.asarray(levels, dtype=float)
    t = np.asarray(loading, dtype=float)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(t) & (t > 0)
    if not np.any(ok):
        return math.nan
    k1 = (t[ok] - lv[ok]) / t[ok]
    ref = np.asarray(PulleyFriction.paper().k1(t[ok]), dtype=float)
    return float(np.sqrt(np.mean((k1 - ref) ** 2)))


def evaluate(setup: Any, names: tuple[str, ...] | list[str], repeats: int = 1
             ) -> dict[str, float]:
    """The metrics ``names`` (keys of :data:`METRICS`) of the ``paper`` controller on
    ``setup`` (an :class:`~nseca.sim.experiments.setup.ExperimentSetup`)."""
    from nseca.sim.experiments.sine import run_sine
    from nseca.sim.experiments.step import step_response

    need = {n.split(".")[0] for n in names}
    model = setup.nominal_model()
    data = run_staircase(setup, uncompensated(setup, model), repeats, keep_logs=0)
    lv = np.array(LEVELS)
    ok = measurable(data.loading)
    try:
        mdl = model.with_friction(fit_friction(lv[ok], data.loading[ok]).friction)
    except (ParameterError, ConvergenceError):
        # too few levels to fit, or a fit Eq. 21 cannot invert (a trial the safety
        # supervisor stopped, a spring the motor cannot load): the paper controller runs
        # without compensation, and the metrics say how far that is from the targets
        mdl = model
    out: dict[str, float] = {}
    if "friction" in need:
        after = run_staircase(setup, lambda f: setup.controller("paper", f, model=mdl),
                              repeats, keep_logs=0)
        out["friction.max_error_before_n"] = float(np.nanmax(np.abs(data.loading - lv)))
        out["friction.max_error_after_n"] = float(np.nanmax(np.abs(after.loading - lv)))
        out["friction.k1_rms_to_eq20"] = k1_rms_to_eq20(lv, data.loading)
    if "step" in need:
        _log, m = step_response(setup, "paper", model=mdl)
        for key in ("first_reach_s", "settling_time_s", "overshoot_n"):
            out[f"step.{key}"] = float(m.get(key, math.nan))
    if "sine" in need:
        out["sine.peak_error_n"] = float(run_sine(setup, "paper", model=mdl)
                                         .metrics["peak_error_n"])
    return {n: out[n] for n in names}
