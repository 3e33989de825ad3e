"""Ensembles: an experiment's metrics as a distribution over plausible plants (issue 13).

A headline number measured on one plant says how the controller does on that plant. The
hardware a user builds is one draw within the datasheet tolerances of the profile
(:class:`~nseca.hardware.profile.ToleranceParams`: k_t and R ±10 %, J ±10 %, motor
friction ±30 %, η ±5 %, spring rate ±5 %, cable ±20 %, KSF50 gain and zero), so
:func:`run_ensemble` runs the experiment on ``n`` plants drawn from those tolerances
(:meth:`HardwareProfile.drawn <nseca.hardware.HardwareProfile.drawn>`) and on the nominal
plant, and reports each metric's

* ``nominal`` — its value on the nominal plant (``plant_seed`` None: the plant the
  controller's nominal values describe),
* ``median`` and ``p95`` — over the ``n`` drawn plants, ``p95`` the nearest-rank 95th
  percentile of how *bad* the metric is (:attr:`Metric.better
  <nseca.sim.experiments.spec.Metric.better>`): the ⌈0.95·n⌉-th smallest value of a
  "lower is better" metric, the ⌈0.95·n⌉-th largest of a "higher is better" one, the
  ⌈0.95·n⌉-th smallest |value| of a signed error ("zero": the statistics of |value|,
  marked ``"abs": true``). No interpolation, so a p95 is a value some plant produced; of
  64 plants, 3 are worse than it.
* ``worst`` — the worst of the ``n`` drawn plants in that sense. A value that is not a
  quality (``better="none"``: a physical bound, a scale, a fitted parameter) has no
  worst: its ``p95`` is the upper 95th percentile and ``min`` and ``max`` give its range.

A metric that could not be measured on a plant (NaN: a step that never settles) counts as
the worst possible value (``unmeasured``: how many), so a p95 is never flattered by
dropping the plants where the controller failed; a statistic that is not finite prints as
null.

Each drawn plant is a fresh :class:`~nseca.sim.experiments.setup.ExperimentSetup` with its
own ``plant_seed`` and sensor-noise seed; a controller that uses identified values gets
them from its own identification run *on that plant* (the friction staircase and, for
``improved``, the rig protocol: :meth:`ExperimentSetup.identified_model
<nseca.sim.experiments.setup.ExperimentSetup.identified_model>`), never the drawn values.
The plants' seeds come from ``np.random.SeedSequence(seed)`` (:func:`nseca.sim.batch
.variant_seeds`), so the numbers depend only on (seed, n, setup), not on the number of
workers nor on where they run: local processes or a Dask cluster (``scheduler``,
:func:`nseca.sim.batch.run_batch`). All experiments of one plant run in one task, so its
identification is computed once.

Besides the registry's controlled experiments (friction, step, sine, bode, contraction,
isometric, quick-release; not the controller-independent limits and passive runs),
``identification`` is an ensemble experiment of its own: the friction identification
the controller is built on (its fits' residuals): the staircase for ``paper``, the
sliding ramps (and the pulley damping they separate) for ``improved``. A plant runs only
the protocols its controllers need — an ``improved`` ensemble never runs the paper's
ten staircases.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from nseca.errors import ParameterError
from nseca.sim.batch import run_batch, variant_seeds
from nseca.sim.experiments.registry import REGISTRY
from nseca.sim.experiments.setup import ExperimentSetup, check_controller
from nseca.sim.experiments.spec import Metric

#: The friction identification as an ensemble experiment (module docstring): its metrics
#: for each controller — the fits of the part that controller's model is built from (the
#: ``paper`` controller's staircase, the ``improved`` controller's sliding ramps).
IDENTIFICATION_METRICS: dict[str, tuple[Metric, ...]] = {
    "paper": (
        Metric("loading_rmse_n", "N", "RMS residual of the Eq. 20 loading-branch fit to "
               "the staircase (tension sensor)"),
        Metric("unloading_rmse_n", "N", "RMS residual of the unloading-branch fit"),
    ),
    "improved": (
        Metric("sliding_loading_rmse_n", "N", "RMS residual of the sliding-ramp loading "
               "fit"),
        Metric("sliding_unloading_rmse_n", "N", "RMS residual of the sliding-ramp "
               "unloading fit"),
        Metric("pulley_damping_n_s_m", "N·s/m", "the pulley damping the two ramp rates "
               "separate", better="none"),
    ),
}
#: Experiments an ensemble runs: the registry's controlled ones and ``identification``.
ENSEMBLE_EXPERIMENTS: tuple[str, ...] = (
    "identification", *(e.name for e in REGISTRY if e.controlled))
#: Keys of a result's ``to_dict()`` that are the plant's physical bounds (reported per
#: experiment under ``bound``: they vary with the drawn plant too).
BOUND_KEYS: dict[str, tuple[Metric, ...]] = {
    "step": (Metric("min_step_time_s", "s", "the plant's minimum step time (its physical "
                    "bound)", better="none"),),
    "sine": (Metric("tension_rate_bound_n_s", "N/s", "the plant's tension-rate bound",
                    better="none"),),
}
#: The nearest-rank percentile of ``p95``.
PERCENTILE = 95.0


def check_experiments(names: str | Sequence[str]) -> tuple[str, ...]:
    """The experiment names as a tuple, each checked (ParameterError naming the choices)."""
    out = (names,) if isinstance(names, str) else tuple(names)
    if not out:
        raise ParameterError("experiments", names, "at least one experiment name")
    for n in out:
        if n not in ENSEMBLE_EXPERIMENTS:
            raise ParameterError("experiment", n, f"one of {', '.join(ENSEMBLE_EXPERIMENTS)}")
    return out


def metrics_of(name: str, controller: str = "improved") -> tuple[Metric, ...]:
    """The declared metrics of ensemble experiment ``name`` for ``controller``."""
    if name == "identification":
        return IDENTIFICATION_METRICS[check_controller(controller)]
    return REGISTRY[name].metrics


@dataclass(frozen=True)
class Plan:
    """What every member of an ensemble runs: the experiments, the controller (or several:
    a tuple, each run on the same plant, which is identified once), the base setup (its
    ``plant_seed`` is replaced per member) and the experiments' options."""

    experiments: tuple[str, ...]
    controller: str | tuple[str, ...]
    setup: ExperimentSetup
    options: tuple[tuple[str, Any], ...] = ()

    @property
    def controllers(self) -> tuple[str, ...]:
        c = self.controller
        return (c,) if isinstance(c, str) else tuple(c)


def member_setup(base: ExperimentSetup, plant_seed: int | None) -> ExperimentSetup:
    """The setup of one member: the base with ``plant_seed`` (None: the nominal plant, the
    base's noise seed) and, for a drawn plant, a sensor-noise seed of its own."""
    if plant_seed is None:
        return replace(base, plant_seed=None)
    return replace(base, plant_seed=int(plant_seed), seed=int(plant_seed) % (2**32))


def _number(v: Any) -> float:
    """A metric's value as a float (a flag as 0/1); NaN for anything else (None, text)."""
    return float(v) if isinstance(v, (int, float, np.bool_, np.integer, np.floating)) \
        else math.nan


def _identification_member(setup: ExperimentSetup, controller: str) -> dict[str, Any]:
    """The ``identification`` experiment of one plant for ``controller``: the part of the
    friction identification its model uses (:data:`IDENTIFICATION_METRICS`)."""
    from nseca.sim.experiments.identification import IDENTIFICATIONS

    if controller == "paper":
        ident = IDENTIFICATIONS.get(setup)
        values = {"loading_rmse_n": ident.loading.rmse_n,
                  "unloading_rmse_n": ident.unloading.rmse_n}
    else:
        part = IDENTIFICATIONS.sliding(setup)
        values = {"sliding_loading_rmse_n": part.sliding_loading.rmse_n,
                  "sliding_unloading_rmse_n": part.sliding_unloading.rmse_n,
                  "pulley_damping_n_s_m": part.pulley_damping}
    return {"metrics": {k: float(v) for k, v in values.items()}, "bound": {},
            "fault": "ok"}


def _fault(d: Mapping[str, Any]) -> str:
    """The first safety fault of a result's ``to_dict()`` (``"fault"``: one run's
    summary; ``"faults"``: one per run), or ``"ok"``."""
    runs = [d["fault"]] if isinstance(d.get("fault"), Mapping) else list(d.get("faults") or ())
    for f in runs:
        if isinstance(f, Mapping) and str(f.get("fault", "ok")) != "ok":
            return str(f["fault"])
    return "ok"


def run_member(plan: Plan, plant_seed: int | None) -> dict[str, Any]:
    """Every experiment of ``plan`` on the plant ``plant_seed``: experiment →
    ``{"metrics": {name: float}, "bound": {name: float}, "fault": str}`` — for a plan of
    several controllers, controller → that dict (the plant identified once for all)."""
    setup = member_setup(plan.setup, plant_seed)
    options = dict(plan.options)
    runs: dict[str, dict[str, dict[str, Any]]] = {}
    try:
        for controller in plan.controllers:
            out: dict[str, dict[str, Any]] = {}
            for name in plan.experiments:
                if name == "identification":
                    out[name] = _identification_member(setup, controller)
                    continue
                entry = REGISTRY[name]
                result = entry.run(setup, controller, **options.get(name, {}))
                d = result.to_dict()
                metrics = getattr(result, "metrics", d)
                out[name] = {"metrics": {m.name: _number(metrics.get(m.name, d.get(m.name)))
                                         for m in entry.metrics},
                             "bound": {b.name: _number(d.get(b.name))
                                       for b in BOUND_KEYS.get(name, ())},
                             "fault": _fault(d)}
            runs[controller] = out
    finally:
        # a drawn plant is used once: a worker running many keeps none of their logs
        if plant_seed is not None:
            setup.forget_identifications()
    return runs if not isinstance(plan.controller, str) else runs[plan.controller]


def _task(variant: tuple[Plan, int | None], _seed: int) -> dict[str, dict[str, Any]]:
    """run_batch's task (top level: picklable): the plant seed is the variant's own."""
    plan, plant_seed = variant
    try:
        return run_member(plan, plant_seed)
    except Exception as exc:  # name the plant (the batch's own seed is not its seed)
        plant = "the nominal plant" if plant_seed is None else f"plant_seed {plant_seed}"
        raise RuntimeError(f"{plant}: {type(exc).__name__}: {exc}") from exc


def _rank(n: int) -> int:
    """0-based index of the nearest-rank :data:`PERCENTILE` in a sorted sample of ``n``."""
    return max(0, math.ceil(PERCENTILE / 100 * n) - 1)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def summarize(values: Sequence[float], nominal: float, better: str = "lower"
              ) -> dict[str, Any]:
    """``{"nominal", "median", "p95", "worst", "unmeasured"}`` of one metric over the drawn
    plants (module docstring; NaN counts as the worst value; non-finite statistics are
    None)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ParameterError("values", values, "at least one plant's value",
                             owner="summarize")
    bad = np.isnan(x)
    out: dict[str, Any] = {"nominal": _finite(nominal), "unmeasured": int(bad.sum())}
    if better == "zero":
        x = np.abs(x)
        out["nominal"] = _finite(abs(nominal))
        out["abs"] = True
    if better == "higher":
        s = np.sort(np.where(bad, -math.inf, x))[::-1]  # best first
    else:
        s = np.sort(np.where(bad, math.inf, x))  # best first
    # with an unmeasured plant the upper middle (no mean with an infinite value)
    out["median"] = _finite(float(np.median(s)) if not np.any(np.isinf(s))
                            else float(s[s.size // 2]))
    out["p95"] = _finite(float(s[_rank(s.size)]))
    out["worst"] = _finite(float(s[-1]))
    if better == "none":  # a value, not a quality: its range, no worst
        out.update(min=_finite(float(s[0])), max=out["worst"], worst=None)
    return out


@dataclass(frozen=True)
class EnsembleResult:
    """One experiment over an ensemble of plants (module docstring)."""

    experiment: str
    controller: str
    n: int
    seed: int
    plant_seeds: tuple[int, ...]
    metrics: tuple[Metric, ...]
    nominal: dict[str, Any]
    members: tuple[dict[str, Any], ...] = field(repr=False)

    def values(self, metric: str) -> np.ndarray:
        """The metric on each drawn plant, in plant order."""
        return np.array([m["metrics"][metric] for m in self.members], dtype=float)

    def summary(self, metric: str | Metric) -> dict[str, Any]:
        """:func:`summarize` of ``metric`` (a name or one of :attr:`metrics`)."""
        m = metric if isinstance(metric, Metric) else next(
            x for x in self.metrics if x.name == metric)
        return summarize(self.values(m.name), self.nominal["metrics"][m.name], m.better)

    @property
    def faults(self) -> dict[str, Any]:
        """Drawn plants whose run ended in a safety fault: count and plant seeds."""
        hit = [s for s, m in zip(self.plant_seeds, self.members, strict=True)
               if m["fault"] != "ok"]
        return {"count": len(hit), "plant_seeds": hit}

    def to_dict(self, members: bool = False) -> dict[str, Any]:
        d: dict[str, Any] = {
            "experiment": self.experiment, "controller": self.controller, "n": self.n,
            "seed": self.seed,
            "metrics": {m.name: {**self.summary(m), "unit": m.unit, "better": m.better}
                        for m in self.metrics},
            "bound": {b.name: {**summarize([m["bound"][b.name] for m in self.members],
                                           self.nominal["bound"][b.name], "none"),
                               "unit": b.unit}
                      for b in BOUND_KEYS.get(self.experiment, ())},
            "faults": self.faults,
            "percentile": f"nearest rank {PERCENTILE:g} % over the n drawn plants",
        }
        if members:
            d["plants"] = [{"plant_seed": s, **m}
                           for s, m in zip(self.plant_seeds, self.members, strict=True)]
        return d


def run_ensemble(experiments: str | Sequence[str], *, n: int, controller: str = "improved",
                 seed: int = 0, setup: ExperimentSetup | None = None,
                 options: Mapping[str, Mapping[str, Any]] | None = None,
                 scheduler: Any = None, workers: int | None = 2, progress: bool = True
                 ) -> EnsembleResult | dict[str, EnsembleResult]:
    """Run ``experiments`` (a name or several, :data:`ENSEMBLE_EXPERIMENTS`) for
    ``controller`` on the nominal plant and on ``n`` plants drawn from the profile's
    tolerances (module docstring). ``options``: per experiment, keyword options of its
    runner. ``scheduler``: a Dask scheduler address (or ``distributed.Client``); None runs
    ``workers`` local processes. Returns one :class:`EnsembleResult`, or a dict name →
    result when a sequence was given."""
    check_controller(controller)
    out = run_ensembles(experiments, n=n, controllers=(controller,), seed=seed,
                        setup=setup, options=options, scheduler=scheduler,
                        workers=workers, progress=progress)[controller]
    return out[next(iter(out))] if isinstance(experiments, str) else out


def run_ensembles(experiments: str | Sequence[str], *, n: int, controllers: Sequence[str],
                  seed: int = 0, setup: ExperimentSetup | None = None,
                  options: Mapping[str, Mapping[str, Any]] | None = None,
                  scheduler: Any = None, workers: int | None = 2, progress: bool = True
                  ) -> dict[str, dict[str, EnsembleResult]]:
    """:func:`run_ensemble` for several controllers on the same plants: one task per plant
    runs every controller's experiments, so each plant is identified once (its friction
    and rig identifications serve both controllers). Returns controller → experiment →
    :class:`EnsembleResult` — the same numbers as one :func:`run_ensemble` per
    controller (every run is seeded by its plant)."""
    names = check_experiments(experiments)
    ctrls = tuple(controllers)
    if not ctrls or len(set(ctrls)) != len(ctrls):
        raise ParameterError("controllers", list(ctrls), "one or more distinct controllers")
    for c in ctrls:
        check_controller(c)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError("n", n, "an integer ≥ 1 (the number of drawn plants)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError("seed", seed, "an integer ≥ 0")
    base = (ExperimentSetup() if setup is None else setup).check()
    opts = dict(options or {})
    for k in opts:
        check_experiments(k)
    plan = Plan(names, ctrls, base, tuple((k, dict(v)) for k, v in opts.items()))
    seeds = variant_seeds(int(seed), int(n))
    variants: list[tuple[Plan, int | None]] = [(plan, None), *((plan, s) for s in seeds)]
    rows = run_batch(_task, variants, workers=workers, seed=int(seed), progress=progress,
                     desc=f"ensemble {'+'.join(names)} ({', '.join(ctrls)})",
                     **({"scheduler": scheduler} if scheduler is not None else {}))
    return {c: {name: EnsembleResult(experiment=name, controller=c, n=int(n),
                                     seed=int(seed), plant_seeds=tuple(seeds),
                                     metrics=metrics_of(name, c), nominal=rows[0][c][name],
                                     members=tuple(r[c][name] for r in rows[1:]))
                for name in names}
            for c in ctrls}
