"""The ``ensemble`` stage of ``nseca reproduce`` (issue 13): every headline metric of the
step, sine, contraction and isometric experiments for both controllers on the nominal
plant and over plants drawn from the profile's tolerances.

One :func:`~nseca.sim.ensemble.run_ensembles` call runs the four experiments for both
controllers on the nominal plant and on ``n`` drawn plants (one task per plant, so its
identification serves all four experiments and both controllers), on the report's setup
(its profile, design, muscle and activation). The stage writes ``ensemble.json`` (both
controllers' results with every plant: ``{"n", "seed", "experiments", "controllers":
{CONTROLLER: {EXPERIMENT: EnsembleResult.to_dict(members=True)}}}``) and one strip plot
per experiment (:mod:`nseca.report.fig_ensemble`). Its metrics carry, per headline
metric (the experiment's table rows) and controller, the nominal value and the p95,
which the front table shows (:func:`nseca.report.stages.paper_table`), and the issue-13
goals (:data:`nseca.sim.goals.GOALS`) with whether the improved controller's p95 meets
them. """

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from nseca.io.atomic import atomic_write
from nseca.io.jsonout import to_jsonable
from nseca.report.pipeline import StageOutput
from nseca.sim.experiments.registry import REGISTRY
from nseca.sim.experiments.setup import CONTROLLERS
from nseca.sim.goals import GOALS

TITLE = "Ensemble: headline metrics over plants drawn from the tolerances"
PAPER_REF = "§5.2–5.4 over drawn plants (issue 13)"
#: The experiments of the stage, in the report's order.
EXPERIMENTS: tuple[str, ...] = ("step", "sine", "contraction", "isometric")
#: The statistics the stage's metrics (and so the report) keep per metric.
KEPT = ("nominal", "p95", "worst", "unmeasured")
#: Default number of drawn plants of ``nseca reproduce`` (the acceptance of issue 13
#: uses 64).
DEFAULT_N = 16


def headline_metrics(experiment: str) -> tuple[str, ...]:
    """The headline metrics of ``experiment``: the metrics of its table rows that show a
    controller's value."""
    return tuple(r.metric for r in REGISTRY[experiment].rows if r.controllers)


def _headline(docs: dict[str, dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """experiment → metric → controller → the kept statistics (plus ``abs``)."""
    out: dict[str, Any] = {}
    for name in EXPERIMENTS:
        out[name] = {}
        for metric in headline_metrics(name):
            out[name][metric] = {}
            for c, d in docs.items():
                s = d[name]["metrics"][metric]
                out[name][metric][c] = {**{k: s[k] for k in KEPT},
                                        "abs": bool(s.get("abs", False))}
    return out


def _goals(headline: dict[str, Any]) -> dict[str, Any]:
    """``"experiment.metric"`` → the goal, its controller's statistic and whether it is
    met (None: not measured)."""
    out = {}
    for (exp, metric), g in GOALS.items():
        if exp not in headline or metric not in headline[exp]:
            continue
        stats = headline[exp][metric].get(g.controller, {})
        value = stats.get(g.statistic)
        out[f"{exp}.{metric}"] = {"goal": g.limit, "unit": g.unit,
                                  "controller": g.controller, "statistic": g.statistic,
                                  "value": value,
                                  "met": g.met(value, stats.get("unmeasured") or 0)}
    return out


def _fmt(v: float | None) -> str:
    return "—" if v is None else f"{v:.3g}"


def run_stage(setup: Any, out: Path, *, n: int, seed: int, workers: int = 2,
              progress: bool = True) -> StageOutput:
    """Run the ensembles (module docstring) on ``setup`` and write their files into
    ``out``; the stage's output."""
    from nseca.report.fig_ensemble import plot_ensemble
    from nseca.sim.ensemble import PERCENTILE, run_ensembles

    runs = run_ensembles(EXPERIMENTS, n=n, controllers=CONTROLLERS, seed=seed, setup=setup,
                         workers=workers, progress=progress)
    docs: dict[str, dict[str, dict[str, Any]]] = {
        c: {name: to_jsonable(r.to_dict(members=True)) for name, r in runs[c].items()}
        for c in CONTROLLERS}
    path = Path(out) / "ensemble.json"
    with atomic_write(path) as fh:
        json.dump({"n": n, "seed": seed, "experiments": list(EXPERIMENTS),
                   "controllers": docs}, fh, indent=1, allow_nan=False)
    figs = [plot_ensemble(name, {c: docs[c][name] for c in CONTROLLERS},
                          headline_metrics(name), Path(out) / "figures")
            for name in EXPERIMENTS]
    headline = _headline(docs)
    goals = _goals(headline)
    faults = {c: {name: docs[c][name]["faults"]["count"] for name in EXPERIMENTS}
              for c in CONTROLLERS}
    met = [k for k, g in goals.items() if g["met"]]
    notes = [
        f"{n} plants drawn from the profile's tolerances (seed {seed}) and the nominal plant "
        "(the profile itself), for both controllers; every drawn plant runs its own "
        "identification (docs/ensembles.md). The report's other stages run on one plant "
        f"(plant seed {setup.plant_seed}), which is not one of these. p95: the nearest-rank "
        f"{PERCENTILE:g}th percentile over the {n} drawn plants in the metric's bad "
        "direction (an unmeasured plant counts as the worst); |x|: a signed metric's "
        "magnitude. Issue 13's acceptance uses 64 plants (nseca reproduce --ensemble 64).",
        f"Goals of issue 13 for the improved controller's p95: {len(met)} of {len(goals)} "
        "met — " + "; ".join(
            f"{k} {_fmt(g['value'])} {'≤' if g['met'] else ('>' if g['met'] is False else '?')}"
            f" {g['goal']:g}" for k, g in goals.items()) + ".",
        "Safety faults (drawn plants): " + "; ".join(
            f"{c}: " + ", ".join(f"{name} {k}" for name, k in f.items())
            for c, f in faults.items()) + ".",
    ]
    metrics = {"n": n, "seed": seed, "experiments": list(EXPERIMENTS), "file": str(path),
               "headline": headline, "goals": goals, "faults": faults}
    return StageOutput(metrics, figs, notes)
