"""Experiment ``friction`` (paper §5.2, Fig. 9–10): identify and compensate pulley friction.

Protocol, on the imperfect plant (:mod:`nseca.sim.experiments.setup`), cable end fixed:

1. **Before compensation** — the ``paper`` force loop with *no* friction model regulates
   the spring-side tension estimate F_c(ξ) to each command of 2, 4, …, 26 N, approached
   from below (a staircase up from a 0.6 N preload, each level held ``hold`` s), then
   back down (26 → 2 N, approached from above: the unloading branch). The tension sensor
   (BSLS-1) is averaged over the last ``window`` s of every level. Ten repeats (sensor
   noise seeds), combined by the trimmed mean (largest and smallest dropped).
2. **Fit** — Eq. 20 by nonlinear least squares on the loading pairs
   (:func:`nseca.identify.friction.fit_friction`): the paper's (u, v, w), which the
   ``paper`` controller uses. The ``improved`` controller's stick-band observer needs the
   branches *while the pulley slides* (the held staircase levels include the pulley's
   creep): a triangle of the spring-side tension at 20 N/s (3 repeats, trimmed mean) gives
   the sliding loading and unloading branches (:func:`run_sliding_ramp`,
   :func:`~nseca.identify.friction.fit_unloading_friction`).
3. **After compensation** — the same staircase with the chosen controller using the fit;
   errors |measured − command| on both branches.

The fit absorbs everything the controller gets wrong between ξ and the end tension: the
pulley friction, the unmodelled guide-rod Coulomb friction, the controller's 5 % spring
error and the KSF50's bow — that is why it is identified on this plant.

Steps 1–2 are :mod:`nseca.sim.experiments.identification` (computed once per setup, as
every controller of the experiments needs them); this module runs step 3 and reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.control.model import ControllerModel
from nseca.sim.experiments.identification import (
    IDENTIFICATIONS,
    LEVELS,
    REPEATS,
    Identification,
    StaircaseData,
    run_sliding_ramp,
    run_staircase,
    staircase,
)
from nseca.sim.experiments.setup import ExperimentSetup, check_controller
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row
from nseca.sim.runlog import RunLog

__all__ = ["EXPERIMENT", "LEVELS", "PAPER", "REPEATS", "FrictionResult", "Identification",
           "StaircaseData", "identify_on_plant", "run_friction", "run_sliding_ramp",
           "run_staircase", "staircase"]

#: Paper numbers (docs/conventions.md, "Paper numbers").
PAPER = {"u": -0.4077, "v": -0.603, "w": 0.247, "max_error_before_n": 4.4629,
         "max_error_before_pct": 17.19, "max_error_after_n": 0.5}


def identify_on_plant(setup: ExperimentSetup, repeats: int = REPEATS) -> Identification:
    """Identify (u, v, w) on the setup's plant, once per setup and ``repeats``
    (:data:`~nseca.sim.experiments.identification.IDENTIFICATIONS`)."""
    return IDENTIFICATIONS.get(setup, repeats)


@dataclass(frozen=True)
class FrictionResult:
    """Result of the ``friction`` experiment (module docstring)."""

    controller: str
    u: float
    v: float
    w: float
    max_error_before_n: float
    max_error_before_pct: float
    max_error_after_n: float
    max_error_after_unloading_n: float
    max_error_before_unloading_n: float
    identification: Identification = field(repr=False)
    after: StaircaseData = field(repr=False)

    @property
    def logs(self) -> tuple[RunLog, ...]:
        return self.identification.before.logs + self.after.logs

    @property
    def metrics(self) -> dict[str, float]:
        return {"u": self.u, "v": self.v, "w": self.w,
                "max_error_before_n": self.max_error_before_n,
                "max_error_before_pct": self.max_error_before_pct,
                "max_error_after_n": self.max_error_after_n,
                "max_error_before_unloading_n": self.max_error_before_unloading_n,
                "max_error_after_unloading_n": self.max_error_after_unloading_n}

    def to_dict(self) -> dict[str, Any]:
        lv = list(LEVELS)
        return {"experiment": "friction", "controller": self.controller, **self.metrics,
                "identification": self.identification.to_dict(),
                "fit_rmse_n": self.identification.loading.rmse_n,
                # why the loading fit cannot compensate (None: it does); the controller
                # then runs without it (Identification.model_friction)
                "compensation_problem": self.identification.loading.compensation_problem(),
                "levels_n": lv,
                "before": self.identification.before.to_dict(),
                "after": self.after.to_dict(), "paper": PAPER}


def run_friction(setup: ExperimentSetup | None = None, controller: str = "paper",
                 repeats: int = REPEATS, model: ControllerModel | None = None
                 ) -> FrictionResult:
    """The ``friction`` experiment (module docstring) for controller ``paper`` or
    ``improved``."""
    setup = ExperimentSetup() if setup is None else setup
    check_controller(controller)
    ident = identify_on_plant(setup, repeats)
    # the model from this identification (``setup.identified_model`` would identify
    # again with the default repeats when ``repeats`` differs, and compensate with a fit
    # other than the one reported)
    mdl = setup.model_for(controller, ident) if model is None else model
    after = run_staircase(setup, lambda f: setup.controller(controller, f, model=mdl), repeats)
    lv = np.array(LEVELS)
    before_l = np.abs(ident.before.loading - lv)
    return FrictionResult(
        controller=controller, u=ident.loading.u, v=ident.loading.v, w=ident.loading.w,
        max_error_before_n=float(before_l.max()),
        max_error_before_pct=float(100 * np.max(before_l / ident.before.loading)),
        max_error_after_n=float(np.max(np.abs(after.loading - lv))),
        max_error_after_unloading_n=float(np.max(np.abs(after.unloading - lv[:-1]))),
        max_error_before_unloading_n=float(np.max(np.abs(ident.before.unloading - lv[:-1]))),
        identification=ident, after=after)


EXPERIMENT = Experiment(
    name="friction", title="Friction identification and compensation", runner=run_friction,
    result=FrictionResult, paper=PaperRef(
        "§4.1, §5.2, Eq. 19–21", figure="Fig. 9–10",
        summary=(
            "Without compensation the cable's tension missed a staircase of commands by "
            "up to 4.4629 N (17.19 %, the mean of 10 runs, Fig. 9). The paper fitted the "
            "pulley loss with Eq. 19–20 (u = −0.4077, v = −0.603, w = 0.247, Fig. 10); "
            "with Eq. 21's compensation the error stayed within 0.5 N.")),
    metrics=(
        Metric("u", "", "Eq. 20 fit of the loading staircase: k1(F) = u·F^v + w",
               better="none",
               label="Eq. 20 fit: u"),
        Metric("v", "", "Eq. 20 exponent", better="none",
               label="Eq. 20 fit: v"),
        Metric("w", "", "Eq. 20 offset", better="none",
               label="Eq. 20 fit: w"),
        Metric("max_error_before_n", "N", "largest |tension − command| of the loading "
               "staircase without compensation",
               label="Max error before compensation"),
        Metric("max_error_before_pct", "%", "the same in % of the measured tension",
               label="Max error before compensation, % of tension"),
        Metric("max_error_after_n", "N", "largest |tension − command| of the loading "
               "staircase with the compensation",
               label="Max error after compensation"),
        Metric("max_error_before_unloading_n", "N", "the same without compensation, "
               "unloading branch",
               label="Max error before compensation, unloading"),
        Metric("max_error_after_unloading_n", "N", "the same with compensation, unloading "
               "branch",
               label="Max error after compensation, unloading"),
    ),
    rows=(Row("max_error_before_n", PAPER["max_error_before_n"]),
          Row("max_error_after_n", PAPER["max_error_after_n"]),
          Row("max_error_after_unloading_n")))
