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
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.control.force import ForceController
from nseca.control.model import ControllerModel
from nseca.control.reference import build_table, isometric_length_reference
from nseca.identify.friction import (
    FrictionFit,
    fit_friction,
    fit_unloading_friction,
    trimmed_mean,
)
from nseca.mechanism import PulleyFriction
from nseca.sim.engine import simulate
from nseca.sim.experiments.setup import PAPER_GAINS, ExperimentSetup, check_controller
from nseca.sim.runlog import RunLog

LEVELS = tuple(float(x) for x in range(2, 27, 2))
REPEATS = 10
HOLD = 1.2
WINDOW = 0.3
PRELOAD = 0.6
T_START = 0.5
RAMP_RATE = 20.0  # N/s: near the operating sliding speeds (the pulley damping adds a
#: speed-dependent part that a slow ramp would miss)

#: Paper numbers (docs/conventions.md, "Paper numbers").
PAPER = {"u": -0.4077, "v": -0.603, "w": 0.247, "max_error_before_n": 4.4629,
         "max_error_before_pct": 17.19, "max_error_after_n": 0.5}


def staircase(levels: tuple[float, ...] = LEVELS, hold: float = HOLD, dt: float = 1e-3,
              preload: float = PRELOAD, t_start: float = T_START
              ) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float, str]]]:
    """Command per tick for the up-and-down staircase; returns (t, F, windows) with
    windows = (t_begin, t_end, branch) of each level's measurement, up then down."""
    seq = [(f, "loading") for f in levels] + [(f, "unloading") for f in levels[-2::-1]]
    n = round((t_start + hold * len(seq)) / dt) + 1
    t = np.arange(n) * dt
    f = np.full(n, preload)
    windows = []
    for j, (level, branch) in enumerate(seq):
        t0 = t_start + j * hold
        f[t >= t0 - 1e-12] = level
        windows.append((t0 + hold - WINDOW, t0 + hold, branch))
    return t, f, windows


def _measure(log: RunLog, windows: list[tuple[float, float, str]], column: str) -> np.ndarray:
    t = log.t
    x = np.asarray(log[column])
    return np.array([np.nanmean(x[(t >= a - 1e-9) & (t < b - 1e-9)]) for a, b, _ in windows])


@dataclass(frozen=True)
class StaircaseData:
    """Trimmed-mean tension-sensor readings per level and branch [N]."""

    levels: tuple[float, ...]
    loading: np.ndarray
    unloading: np.ndarray  # levels[:-1], approached from above
    repeats: np.ndarray = field(repr=False)
    logs: tuple[RunLog, ...] = field(repr=False, default=())

    def to_dict(self) -> dict[str, Any]:
        return {"levels_n": list(self.levels), "loading_measured_n": self.loading,
                "unloading_measured_n": self.unloading}


def run_staircase(setup: ExperimentSetup, make_controller: Any, repeats: int = REPEATS,
                  keep_logs: int = 1) -> StaircaseData:
    """Run the staircase ``repeats`` times (seeds setup.seed + j) with the controller
    ``make_controller(force_per_tick)``; trimmed mean per level."""
    t, f, windows = staircase(dt=setup.dt)
    plant = setup.plant()
    reps = []
    logs = []
    for j in range(repeats):
        ctl = make_controller(f)
        log = simulate(plant, ctl, float(t[-1]), initial_tension=PRELOAD,
                       seed=int(setup.seed) + j)
        reps.append(_measure(log, windows, "meas_tension"))
        if j < keep_logs:
            logs.append(log)
    reps_a = np.array(reps)
    tm = trimmed_mean(reps_a, axis=0) if repeats >= 3 else reps_a.mean(axis=0)
    n_up = len(LEVELS)
    unloading = tm[n_up:][::-1]  # levels 2 .. 24 approached from above
    return StaircaseData(levels=LEVELS, loading=tm[:n_up], unloading=unloading,
                         repeats=reps_a, logs=tuple(logs))


def run_sliding_ramp(setup: ExperimentSetup, model: ControllerModel, repeats: int = 3,
                     rate: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangle of the spring-side tension (1 N → top → 1 N at ``rate`` N/s) with the
    uncompensated ``paper`` loop; per level of LEVELS, the trimmed mean (over repeats) of
    the tension sensor while the pulley slides: (levels, loading T, unloading T) [N]."""
    rate = RAMP_RATE if rate is None else rate
    dt = setup.dt
    top = LEVELS[-1] + 1.0 + 0.2 * rate  # the loop lags the ramp by ≈ rate·0.1 s
    t_up = (top - 1.0) / rate
    n = round((T_START + 2 * t_up) / dt) + 1
    t = np.arange(n) * dt
    tau = np.clip(t - T_START, 0.0, None)
    f = np.where(tau <= t_up, 1.0 + rate * tau, top - rate * (tau - t_up))
    f = np.clip(f, 1.0, top)
    table = build_table(model, f, isometric_length_reference(n), dt, feedforward=False)
    plant = setup.plant()
    up, down = [], []
    for j in range(repeats):
        ctl = ForceController(model, table, PAPER_GAINS, dt=dt, observer=False,
                              safety=setup.safety(), name="paper-uncompensated")
        log = simulate(plant, ctl, float(t[-1]), initial_tension=1.0,
                       seed=int(setup.seed) + 100 + j)
        est = np.asarray(log["ctrl_force_est"])
        ten = np.asarray(log["meas_tension"])
        rising = (tau > 0.0) & (tau <= t_up)
        falling = tau > t_up + 4.0 / rate  # past the stick band after the reversal
        u_j, d_j = [], []
        for level in LEVELS:
            near = np.abs(est - level) < 0.25
            u_j.append(np.nanmean(ten[near & rising]))
            sel = near & falling
            d_j.append(np.nanmean(ten[sel]) if np.any(sel) else np.nan)
        up.append(u_j)
        down.append(d_j)
    up_a, down_a = np.array(up), np.array(down)
    agg = (lambda a: trimmed_mean(a, axis=0)) if repeats >= 3 else (lambda a: a.mean(axis=0))
    return np.array(LEVELS), agg(up_a), agg(down_a)


@dataclass(frozen=True)
class Identification:
    """The friction identified on a setup's plant (step 1–2 of the module docstring):
    the paper's staircase fits (``loading``, ``unloading``: each level held, so they
    include the pulley's creep during the hold) and the sliding-branch fits of a
    20 N/s ramp (``sliding_loading``, ``sliding_unloading``: what the ``improved`` controller's
    stick-band observer needs; creep is tracked by its cable-stretch propagation)."""

    loading: FrictionFit
    unloading: FrictionFit
    sliding_loading: FrictionFit
    sliding_unloading: FrictionFit
    before: StaircaseData

    @staticmethod
    def _safe(fit: FrictionFit) -> PulleyFriction | None:
        try:
            return fit.friction
        except Exception:  # an unphysical fit: fall back (mirror image / none)
            return None

    def model_friction(self, controller: str) -> tuple[PulleyFriction | None,
                                                       PulleyFriction | None]:
        """(loading, unloading) friction a controller uses: ``paper`` — the staircase
        loading fit (Eq. 21 as in the paper); ``improved`` — both sliding branches."""
        if controller == "paper":
            return self.loading.friction, None
        return self._safe(self.sliding_loading), self._safe(self.sliding_unloading)

    def to_dict(self) -> dict[str, Any]:
        return {"loading": self.loading.to_dict(), "unloading": self.unloading.to_dict(),
                "sliding_loading": self.sliding_loading.to_dict(),
                "sliding_unloading": self.sliding_unloading.to_dict()}


_CACHE: dict[str, Identification] = {}


def identify_on_plant(setup: ExperimentSetup, repeats: int = REPEATS) -> Identification:
    """Identify (u, v, w) on the setup's plant (cached per setup)."""
    key = f"{setup.key}:{repeats}"
    if key in _CACHE:
        return _CACHE[key]
    model = setup.nominal_model()

    def make(force: np.ndarray) -> ForceController:
        table = build_table(model, force, isometric_length_reference(force.size), setup.dt,
                            feedforward=False)
        return ForceController(model, table, PAPER_GAINS, dt=setup.dt, observer=False,
                               safety=setup.safety(), name="paper-uncompensated")

    data = run_staircase(setup, make, repeats)
    lv = np.array(LEVELS)
    lv_r, up, down = run_sliding_ramp(setup, model)
    ok = np.isfinite(down)
    ident = Identification(loading=fit_friction(lv, data.loading),
                           unloading=fit_unloading_friction(lv[:-1], data.unloading),
                           sliding_loading=fit_friction(lv_r, up),
                           sliding_unloading=fit_unloading_friction(lv_r[ok], down[ok]),
                           before=data)
    _CACHE[key] = ident
    return ident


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
    mdl = (setup.nominal_model().with_friction(*ident.model_friction(controller))
           if model is None else model)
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
