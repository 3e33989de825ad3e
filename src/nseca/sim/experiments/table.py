"""The paper's numbers beside the ``paper`` and ``improved`` controllers on the same
imperfect plant, each as a ratio to its physical bound where physics gives one (times:
the minimum step time of the hardware profile). Errors have no physical bound but 0, and
the bandwidth is measured with amplitudes kept under the slew-rate bound (ratio None);
the ``limits`` rows give the bounds themselves (and the paper's step time beside the
minimum one).

Which rows an experiment has, with the paper's value and the bound of each, is declared by
the experiment itself (its :class:`~nseca.sim.experiments.spec.Row` s in the registry);
this module computes and formats them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from nseca.sim.experiments.limits import EXPERIMENT as LIMITS
from nseca.sim.experiments.limits import run_limits
from nseca.sim.experiments.registry import REGISTRY
from nseca.sim.experiments.setup import CONTROLLERS, ExperimentSetup
from nseca.sim.experiments.spec import Experiment, Variant


@dataclass(frozen=True)
class TableRow:
    """One metric: the paper's reported value (``paper``; ``paper_reported`` in
    :meth:`to_dict`), both controllers' values (keys ``"paper"``, ``"improved"``), the
    bound and the ratios."""

    experiment: str
    metric: str
    unit: str
    paper: float | None
    values: dict[str, float | None]
    bound: float | None = None
    bound_name: str = ""

    def ratio(self, controller: str) -> float | None:
        v = self.values.get(controller)
        if v is None or self.bound is None or not math.isfinite(v) or self.bound == 0:
            return None
        return float(v / self.bound)

    def to_dict(self) -> dict[str, Any]:
        d = {"experiment": self.experiment, "metric": self.metric, "unit": self.unit,
             "paper_reported": self.paper, "bound": self.bound, "bound_name": self.bound_name}
        for c in CONTROLLERS:
            d[c] = self.values.get(c)
            d[f"{c}_ratio_to_bound"] = self.ratio(c)
        return d


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float) and not math.isfinite(v):
        return "nan"
    return f"{v:.4g}"


@dataclass(frozen=True)
class ComparisonTable:
    """Rows of :class:`TableRow`; :meth:`format` gives the text the CLI prints."""

    rows: tuple[TableRow, ...]
    notes: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        return {"rows": [r.to_dict() for r in self.rows], "notes": list(self.notes)}

    def format(self) -> str:
        head = ["experiment", "metric", "unit", "paper", "paper-ctl", "ratio", "improved",
                "ratio", "bound"]
        lines = [head]
        for r in self.rows:
            lines.append([r.experiment, r.metric, r.unit, _fmt(r.paper),
                          _fmt(r.values.get("paper")), _fmt(r.ratio("paper")),
                          _fmt(r.values.get("improved")), _fmt(r.ratio("improved")),
                          f"{_fmt(r.bound)} {r.bound_name}".strip()])
        width = [max(len(x[j]) for x in lines) for j in range(len(head))]
        out = ["  ".join(c.ljust(w) for c, w in zip(row, width, strict=True)) for row in lines]
        out.insert(1, "  ".join("-" * w for w in width))
        return "\n".join(out + [f"note: {n}" for n in self.notes])


def _entry(experiment: Experiment | str) -> Experiment:
    return experiment if isinstance(experiment, Experiment) else REGISTRY[experiment]


def rows_for(experiment: Experiment | str, results: Mapping[str, Any],
             setup: ExperimentSetup | None, limits: Any) -> list[TableRow]:
    """Table rows of one experiment (its declared :class:`~.spec.Row` s) from
    ``{controller: result}`` (a controller may be missing) and the ``limits`` result."""
    entry = _entry(experiment)
    docs = {c: r.to_dict() for c, r in results.items() if r is not None}

    def val(c: str, key: str) -> float | None:
        v = docs[c].get(key) if c in docs else None
        return None if v is None else float(v)

    rows = []
    for row in entry.rows:
        values = {c: val(c, row.metric) for c in CONTROLLERS} if row.controllers else {}
        bound = None if row.bound is None else float(row.bound.of(limits))
        rows.append(TableRow(entry.name, row.metric, entry.metric(row.metric).unit, row.paper,
                             values, bound, "" if row.bound is None else row.bound.name))
    return rows


def variant_row(experiment: Experiment | str, variant: Variant, result: Any) -> TableRow:
    """The table row of a :class:`~.spec.Variant`'s run: its first kept metric."""
    entry = _entry(experiment)
    metric = variant.keep[0]
    return TableRow(entry.name, variant.label, entry.metric(metric).unit, None,
                    {variant.controller: result.metrics[metric]})


def notes_for(experiments: Iterable[tuple[Experiment, Mapping[str, Mapping[str, Any]]]]
              ) -> tuple[str, ...]:
    """The notes of ``(experiment, runs)`` pairs (:data:`~.spec.Notes`), each once."""
    out: dict[str, None] = {}
    for entry, runs in experiments:
        out.update(dict.fromkeys(entry.notes(runs)))
    return tuple(out)


#: The experiments of ``nseca experiment table``: the force experiments, paper order.
TABLE_EXPERIMENTS = tuple(e.name for e in REGISTRY if not e.virtual_muscle)


def comparison_table(setup: ExperimentSetup | None = None,
                     experiments: Iterable[Experiment | str] = TABLE_EXPERIMENTS
                     ) -> ComparisonTable:
    """Run the experiments for both controllers (once where one run serves both) and
    tabulate (module docstring), with the experiments' notes."""
    setup = ExperimentSetup() if setup is None else setup
    lim = run_limits(setup)
    rows: list[TableRow] = []
    runs = []
    for entry in map(_entry, experiments):
        if entry.controlled:
            res = {c: entry.run(setup, c) for c in CONTROLLERS}
            docs = {c: r.to_dict() for c, r in res.items()}
        else:
            r = lim if entry is LIMITS else entry.run(setup)
            res = {c: r for c in CONTROLLERS}
            docs = {entry.name: r.to_dict()}
        rows += rows_for(entry, res, setup, lim)
        runs.append((entry, docs))
    return ComparisonTable(rows=tuple(rows), notes=notes_for(runs))
